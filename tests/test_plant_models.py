"""The plant as registered models: dvrrt, vcu, drive-motor and bench through the gates.

- each is registered (role "model") in the precisions that make sense for it;
- outputs named like a state element equal that element of the new state (the signals
  the loop passes one sample later, `scenarios.simulate.SCHEDULE`), and the schedule
  and trace columns name only outputs that exist;
- the generated C compiles with the strict flags on gcc, clang and both Cortex-M
  targets, references no libm, heap or stdio symbol, and MISRA finds nothing;
- open loop, the C equals the float reference bit for bit (every output and state
  element, every step, gcc -O2 and clang -O0; binary32 against numpy.float32 op by op);
- closed loop, the generated C of the four plant models and the supervisor in the
  scenario loop (Python controllers) reproduces the Python run's trace bit for bit.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from dynogen import registry
from dynogen.codegen import compilers as C
from dynogen.config import load_config
from dynogen.controller import ControllerRunner
from dynogen.model import input_ranges, params_in
from dynogen.ops import FLOAT64
from dynogen.plant import bench, dvrrt
from dynogen.scenarios import simulate as S
from dynogen.scenarios.definitions import build_scenario

import model_gates as G

CFG = load_config()
PLANT = ("dvrrt", "vcu", "drive-motor", "bench")
PRECISIONS = {"dvrrt": ("f64",), "vcu": ("f64", "f32"), "drive-motor": ("f64", "f32"),
              "bench": ("f64",)}


@pytest.fixture(scope="module")
def c_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("plant") / "c"
    from dynogen.codegen import generate
    # the plant models, and the supervisors the loop steps between controller and bench
    result = generate.generate(CFG, [registry.get(n) for n in PLANT + ("supervisor",)],
                               ("f64", "f32"))
    generate.write_files(result.files, out)
    return out


def test_the_plant_models_are_registered():
    for name in PLANT:
        model = registry.get(name)
        assert model.role == "model" and model.precisions == PRECISIONS[name]
    assert set(PLANT) <= set(registry.names())


def _random_inputs(model, n: int, seed: int) -> list[tuple[float, ...]]:
    """Smooth random sequences inside the inputs' ranges (levels held, ramps)."""
    ranges = input_ranges(model, model.params_from_config(CFG))
    rng = np.random.default_rng(seed)
    cols = []
    for sig in model.inputs:
        lo, hi = ranges[sig.name]
        lo, hi = (lo, hi) if math.isfinite(lo) and math.isfinite(hi) else (-1e3, 1e3)
        levels = rng.uniform(lo, hi, n // 20 + 2)
        col = np.interp(np.arange(n), np.arange(0, n + 40, 20)[:len(levels)], levels)
        cols.append(col)
    return [tuple(float(c[k]) for c in cols) for k in range(n)]


@pytest.mark.parametrize("name", PLANT)
def test_outputs_named_like_state_elements_are_the_new_state(name):
    model = registry.get(name)
    p = params_in(model.params_from_config(CFG), FLOAT64)
    state = model.initial_state(p, FLOAT64)
    names = {s.name for s in model.interface(p).state} & {s.name for s in model.outputs}
    assert names
    for row in _random_inputs(model, 300, 1):
        state, out = model.step(state, dict(zip([s.name for s in model.inputs], row)), p, FLOAT64)
        for n in names:
            assert np.float64(out[n]).tobytes() == np.float64(state[n]).tobytes(), n


def test_schedule_and_columns_name_existing_signals():
    ctrl_out = {s.name for s in registry.get("snpi-rbf").outputs}
    seen = []
    for inst, model_name, wiring in S.SCHEDULE:
        model = None if model_name == S.CONTROLLER else registry.get(model_name)
        if model is not None:
            assert set(wiring) == {s.name for s in model.inputs}, inst
        for src in list(wiring.values()):
            if not isinstance(src, str):
                continue
            ref, _, when = src.partition("@")
            producer, _, signal = ref.partition(".")
            assert when == "prev" or producer in seen, (inst, src)     # earlier in the sample
            _check_source(producer, signal, when == "prev", ctrl_out)
        seen.append(inst)
    for column, src in S.COLUMN_SOURCES.items():
        ref, _, when = src.partition("@")
        producer, _, signal = ref.partition(".")
        _check_source(producer, signal, when == "prev", ctrl_out)


def _check_source(producer, signal, previous, ctrl_out):
    if producer.startswith("ctrl_"):
        assert signal in ctrl_out and not previous
        return
    model = registry.get(S.PLANT_MODELS[producer])
    assert signal in {s.name for s in model.outputs}, (producer, signal)
    if previous:        # after reset: the producer's state element of that name
        p = model.params_from_config(CFG)
        assert signal in {s.name for s in model.interface(p).state}, (producer, signal)


@pytest.mark.parametrize("target", ["gcc", "clang", "cortex-m4f", "cortex-m7"])
def test_strict_compilers_and_the_symbol_gate(c_dir, tmp_path, target):
    for name in PLANT:
        assert G.gate_objects(registry.get(name), c_dir, target, tmp_path / name) == [], name


@pytest.mark.parametrize("name", PLANT)
def test_misra_finds_nothing(c_dir, tmp_path, name):
    model = registry.get(name)
    findings = C.run_misra(G.sources(model, c_dir, PRECISIONS[name]), tmp_path,
                           C.include_flags(c_dir))
    assert findings == [], "\n".join(map(str, findings))


def _rows(name: str, precision: str) -> list[tuple[float, ...]]:
    model = registry.get(name)
    rows = _random_inputs(model, 1500, 7)
    if name == "dvrrt":                # its input guard: bad values hold the state
        bad = [math.nan, math.inf, -math.inf, 1e6, -151.0]
        for i, v in enumerate(bad):
            rows[300 + 50 * i] = (v, rows[300 + 50 * i][1])
            rows[301 + 50 * i] = (rows[301 + 50 * i][0], v)
    if precision == "f32":
        rows = [tuple(float(np.float32(v)) for v in r) for r in rows]
    return rows


@pytest.mark.parametrize("cc,opt", [("gcc", "-O2"), ("clang", "-O0")])
@pytest.mark.parametrize("name,precision", [(n, p) for n in PLANT for p in PRECISIONS[n]])
def test_open_loop_c_equals_the_reference_bit_for_bit(c_dir, tmp_path, name, precision, cc, opt):
    model = registry.get(name)
    ffi, lib, iface = G.load(model, CFG, c_dir, precision, tmp_path, opt=opt, cc=cc)
    params = model.params_from_config(CFG)
    rows = _rows(name, precision)
    ref = G.run_python(model, iface, precision, params, rows)
    got = G.run_c(ffi, lib, model, iface, precision, params, rows)
    assert G.same_bits(ref, got, precision, G.column_names(iface)) == []


def test_dvrrt_holds_its_state_on_a_bad_torque():
    model = dvrrt.MODEL
    p = params_in(model.params_from_config(CFG), FLOAT64)
    s0 = model.initial_state(p, FLOAT64)
    s1, out = model.step(s0, {"t_dm_l": math.nan, "t_dm_r": 10.0}, p, FLOAT64)
    assert s1 == s0 and out["status"] == dvrrt.INPUT_FAULT.value
    assert all(math.isfinite(v) for v in out.values())
    s2, out = model.step(s1, {"t_dm_l": 10.0, "t_dm_r": 10.0}, p, FLOAT64)
    assert out["status"] == 0.0 and s2["sample"] == 1.0


def test_bench_parameters_are_the_exact_discretisation_per_sub_step():
    from dynogen.plant.params import plant_params
    pp = plant_params(CFG)
    p = bench.params_from_config(CFG)
    assert len(p["zoh_theta"]) == pp.substeps == 5 and len(p["zoh_rows"]) == 4 * pp.substeps
    assert all(p["zoh_rows"][4 * j:4 * j + 4] == pp.bench_rows for j in range(pp.substeps))
    assert p["omega_initial"] == CFG.driveline.gear_ratio * build_scenario("dlc", CFG).vx0 \
        / CFG.vehicle.rolling_radius


@pytest.mark.parametrize("scenario", ["dlc", "split-mu"])
def test_generated_plant_in_the_loop_reproduces_the_python_trace(c_dir, tmp_path, scenario):
    """The four plant models' and the supervisor's C (gcc -O2) in the scenario loop,
    stepped in the schedule's order, with the Python reference controllers: the trace
    equals the all-Python run's in every column, bit for bit (2 s; on split-mu from where
    the strip is reached)."""
    libs = {}

    def make_plant(inst, model, params):
        if model.name not in libs:
            libs[model.name] = G.load(model, CFG, c_dir, "f64", tmp_path / model.name)
        ffi, lib, iface = libs[model.name]
        return G.CRunner(ffi, lib, model, iface, "f64", params)

    sc = build_scenario(scenario, CFG)
    duration = 2.0 if scenario == "dlc" else 8.0
    ctrl = lambda side: ControllerRunner("snpi-rbf", CFG)           # noqa: E731
    ref = S.simulate(sc, CFG, ctrl, duration=duration)
    got = S.simulate(sc, CFG, ctrl, duration=duration, make_plant=make_plant)
    for col in S.COLUMNS:
        assert ref[col].tobytes() == got[col].tobytes(), col
