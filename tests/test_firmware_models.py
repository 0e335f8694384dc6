"""The firmware and the PIL for every registered speed controller other than the default
(tests/test_firmware_pil.py covers the default model in depth): each model's own vector
set through its own image on the three target configurations, 0 ULP against its
Python reference, its figures in pil.json and the issue's targets; the production
control loop fed from the HAL for a model with an input more than the five. Models
that are not speed controllers (the toy low-pass of tests/data, with and without a
status output, no ts) run in the PIL build only."""
from __future__ import annotations

import functools
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dynogen import registry
from dynogen.cli import main as cli_main
from dynogen.config import load_config
from dynogen.verify.pil import (LIMITS, PilError, build_image, build_plugin, default_c_dirs,
                                firmware_check, run_pil, run_qemu, symbols)
from dynogen.verify.reference import declarations
from dynogen.verify.vectors import VectorSet, generate_vectors, read_vectors

GEN_DIR = Path(os.environ.get("DYNOGEN_FW_GEN_DIR") or default_c_dirs()[1])
CONFIGS = [("cortex-m4f", "f32"), ("cortex-m7", "f64"), ("cortex-m7", "f32")]
#: every registered speed controller but the default (which test_firmware_pil.py runs)
MODELS = [m.name for m in registry.speed_controllers() if m.name != registry.DEFAULT]
#: targets of issue 5 a speed controller misses (firmware_stub/README.md, "Figures"), with
#: the most its figure may reach: snpi-rbf-ff adds to the SNPI-RBF a bench observer (an
#: exact sample model with a Kalman correction), the feedforward and the yield, about
#: 120 operations per step; measured 1114 (M4F f32), 1148 (M7 f32), 1217 (M7 f64)
#: instructions and 480 B of M7 f64 stack, bounds about 3 % above
KNOWN_MISSES = {   # with the SNPI-RBF's state-health index (measured 1155 / 1197 / 1267)
    ("snpi-rbf-ff", "cortex-m4f", "f32"): {"instructions_per_step_max": 1200},
    ("snpi-rbf-ff", "cortex-m7", "f32"): {"instructions_per_step_max": 1240},
    ("snpi-rbf-ff", "cortex-m7", "f64"): {"instructions_per_step_max": 1310,
                                          "step_stack_bytes": 560},   # measured 544
}
#: length factor of the vector sets: the closed-loop and random sequences at a third of
#: their length; every boundary, clamp and bad-value sequence is kept whole
SCALE = 0.3


@functools.lru_cache(maxsize=None)
def vectors(name: str) -> VectorSet:
    return generate_vectors(registry.get(name), scale=SCALE)


@functools.lru_cache(maxsize=None)
def params(name: str) -> dict:
    return registry.get(name).params_from_config(load_config())


@pytest.fixture(scope="module")
def pil_runs(tmp_path_factory):
    cache = {}

    def get(name, target, precision):
        key = (name, target, precision)
        if key not in cache:
            out = tmp_path_factory.mktemp(f"pil-{name}-{target}-{precision}")
            cache[key] = (run_pil(target, precision, vectors(name), out, gen_dir=GEN_DIR,
                                  model=name), out)
        return cache[key]
    return get


def test_every_speed_controller_is_covered():
    """The registry's speed controllers: the default here is the SNPI-RBF, and the
    others (pi, smc, snpi-rbf-ff at least) run in this file."""
    assert registry.DEFAULT == "snpi-rbf"
    assert {"pi", "smc", "snpi-rbf-ff"} <= set(MODELS)
    for name in [registry.DEFAULT] + MODELS:
        assert firmware_check(registry.get(name), params(name)) == [], name


@pytest.mark.parametrize("target,precision", CONFIGS)
@pytest.mark.parametrize("name", MODELS)
def test_bit_identical_to_reference(pil_runs, name, target, precision):
    report, out = pil_runs(name, target, precision)
    assert report["run"]["exit_status"] == 0, report.get("problem")
    assert report["model"]["name"] == name
    assert report["model"]["c_prefix"] == registry.get(name).c_prefix
    eq = report["equivalence"]
    assert eq["bit_identical"], eq["summary"]
    assert eq["max_ulp"] == 0 and not eq["problems"]
    outs, _, state, _ = declarations(registry.get(name), params(name))
    n = vectors(name).n_steps
    assert eq["signals_compared"] == len(outs) + len(state)
    assert eq["values_compared"] == n * eq["signals_compared"]
    assert report["firmware_metrics"]["steps_run"] == n


@pytest.mark.parametrize("target,precision", CONFIGS)
@pytest.mark.parametrize("name", MODELS)
def test_figures_and_targets(pil_runs, name, target, precision):
    """Instructions per step, stack and .text of the model's own step, and the
    targets of issue 5, which apply to every speed controller."""
    report, out = pil_runs(name, target, precision)
    model = registry.get(name)
    saved = json.loads((out / "pil.json").read_text())
    assert saved["model"]["name"] == name and saved["precision"] == precision
    ins = saved["instructions_per_step"]
    assert ins["steps_measured"] == vectors(name).n_steps
    assert 0 < ins["min"] <= ins["mean"] <= ins["max"]
    counts = np.fromfile(out / "insn_counts.bin", dtype="<u4")
    assert counts.size == vectors(name).n_steps and int(counts.max()) == ins["max"]
    size = saved["code_size"]["controller"]
    objs = saved["code_size"]["controller_objects"]
    assert size[".text"] > 0
    assert f"{model.c_prefix}_{precision}.o" in objs             # the model's own objects
    assert not [o for o in objs if o.startswith("dynogen_ctrl_") and model.c_prefix != "dynogen_ctrl"]
    st = saved["stack"]
    assert 0 < st["measured_step_peak_bytes"] <= st["static_step_bound_bytes"]
    assert st["measured_control_isr_peak_bytes"] > st["measured_step_peak_bytes"]
    assert any(r["function"] == f"{model.c_prefix}_step_{precision}" for r in st["per_function"])
    real = 8 if precision == "f64" else 4
    _, _, state, par = declarations(model, params(name))
    ram = saved["ram"]
    assert ram["state_bytes"] == len(state) * real and ram["params_bytes"] == len(par) * real
    assert ram["instance_bytes"] == ram["state_bytes"] + ram["params_bytes"]
    t = saved["targets"]
    assert t["instructions_per_step_max"]["value"] == ins["max"]
    assert t["instructions_per_step_max"]["limit"] == LIMITS["instructions_per_step"]
    assert all(v["applies"] and v["met"] == (v["value"] <= v["limit"]) for v in t.values()), t
    known = KNOWN_MISSES.get((name, target, precision), {})
    for key, v in t.items():
        assert v["met"] or v["value"] <= known.get(key, -1), (key, v)
    assert saved["targets_met"] == all(v["met"] for v in t.values())
    assert saved["passed"]                     # equivalent; the targets are not enforced here


@pytest.mark.parametrize("name", MODELS)
def test_vector_file_carries_the_model_inputs(pil_runs, name):
    """The vector file holds exactly the model's inputs, in declaration order, and the
    image checks the count (an image for five inputs refuses six)."""
    report, out = pil_runs(name, "cortex-m7", "f64")
    back, precision = read_vectors(out / "vectors.dgv")
    names = tuple(s.name for s in registry.get(name).inputs)
    assert back.names == names and precision == "f64"
    assert report["vectors"]["columns"] == list(names)
    assert back.data.tobytes() == vectors(name).as_precision("f64").tobytes()


def test_six_input_model_refuses_five_input_vectors(tmp_path):
    """The snpi-rbf-ff image reads six reals per step: a five-column file (the
    SNPI-RBF's) is refused by the image itself, not misread."""
    from dynogen.verify.vectors import write_vectors
    b = build_image("cortex-m7", "f64", "pil", gen_dir=GEN_DIR, model="snpi-rbf-ff")
    five = generate_vectors(registry.get("snpi-rbf"), scale=0.02).head(40)
    write_vectors(tmp_path / "vectors.dgv", five, "f64")
    run = run_qemu("mps2-an500", b.elf, tmp_path, timeout=30)
    assert run.returncode == 2 and "signal count" in run.console


def test_vectors_with_other_columns_are_refused(tmp_path):
    v = vectors("pi")
    shuffled = VectorSet(tuple(reversed(v.names)), v.data[:, ::-1], v.sequences, v.seed)
    report = run_pil("cortex-m7", "f64", shuffled.head(200), tmp_path / "ok", gen_dir=GEN_DIR,
                     model="pi")
    assert report["equivalent"]                     # same columns, other order: reordered
    with pytest.raises(PilError, match="load_model"):
        run_pil("cortex-m7", "f64", v.head(50), tmp_path / "o", gen_dir=GEN_DIR,
                model="snpi-rbf-ff")


# ------------------------------------------------------------ models that are not speed controllers

def _toy_module():
    import importlib.util
    spec = importlib.util.spec_from_file_location(
        "toy_lowpass_fw", Path(__file__).parent / "data" / "toy_lowpass.py")
    toy = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = toy
    spec.loader.exec_module(toy)
    return toy


@pytest.fixture(scope="module")
def open_loop_models(tmp_path_factory):
    """name -> (Model, folder of its generated C): the toy low-pass (a status output, no
    ts) and a variant without the status output, generated here."""
    import dataclasses
    from dynogen.codegen import generate
    toy = _toy_module()

    def step_without_status(state, inputs, p, ops):
        state, out = toy.step(state, inputs, p, ops)
        return state, {"y": out["y"]}
    plain = dataclasses.replace(toy.MODEL, name="toy-lowpass-plain", c_prefix="toy_lowpass_plain",
                                outputs=toy.OUTPUTS[:1], status_bits=(), step=step_without_status)
    out = tmp_path_factory.mktemp("toy-c")
    generate.write_files(generate.generate(load_config(), [toy.MODEL, plain]).files, out)
    return {m.name: (m, out) for m in (toy.MODEL, plain)}


def _in_range(v: VectorSet) -> VectorSet:
    """The sequences of v whose inputs are all finite and moderate."""
    keep = []
    for (label, n), start in zip(v.sequences, v.starts()):
        rows = v.data[start:start + n]
        if np.isfinite(rows).all() and (np.abs(rows) < 1e6).all():
            keep.append((label, rows))
    return VectorSet(v.names, np.concatenate([r for _, r in keep]),
                     [(label, len(r)) for label, r in keep], v.seed)


@pytest.mark.parametrize("target,precision", [("cortex-m7", "f64"), ("cortex-m4f", "f32")])
@pytest.mark.parametrize("name", ["toy-lowpass", "toy-lowpass-plain"])
def test_open_loop_model_in_the_pil(open_loop_models, tmp_path, name, target, precision):
    """A model that is no speed controller: every input from the link, the period from
    the configuration (no ts), no production image, no targets; 0 ULP over its generic
    vector set's finite sequences. Over the whole set, with NaN and inf inputs, the step
    creates NaNs by invalid operations: only their encoding differs from x86's."""
    model, gen = open_loop_models[name]
    assert model.role == "model" and firmware_check(model, model.params_from_config(
        load_config()))
    full = generate_vectors(model, scale=0.3)
    part = _in_range(full)
    assert part.n_steps > 200 and len(part.sequences) >= 3
    report = run_pil(target, precision, part, tmp_path / "in-range", gen_dir=gen, model=model)
    eq = report["equivalence"]
    assert report["equivalent"] and report["passed"], eq["summary"]
    outs, kinds, state, _ = declarations(model, model.params_from_config(load_config()))
    assert eq["signals_compared"] == len(outs) + len(state)
    assert ("u" in kinds) == (name == "toy-lowpass")
    assert report["images"]["production"] is None
    assert report["code_size"]["controller"][".text"] > 0
    assert not any(t["applies"] for t in report["targets"].values())
    assert 0 < report["instructions_per_step"]["min"] <= report["instructions_per_step"]["max"]
    assert report["firmware_metrics"]["steps_run"] == part.n_steps

    whole = run_pil(target, precision, full, tmp_path / "whole", gen_dir=gen, model=model)
    assert not whole["equivalent"] and not whole["passed"]
    assert whole["equivalence"]["only_nan_encodings_differ"]
    assert "default NaN" in whole["problem"]


#: the registered models that are not speed controllers (the plant: dvrrt, vcu, ...)
OTHER_MODELS = [m.name for m in registry.models() if m.role != "speed-controller"]


@pytest.mark.parametrize("target,precision", [("cortex-m7", "f64"), ("cortex-m4f", "f32")])
@pytest.mark.parametrize("name", OTHER_MODELS)
def test_registered_models_in_the_pil(tmp_path, name, target, precision):
    """Every registered model that is no speed controller, over its own vector set (bad
    values included): bit-identical, or differing only in the encoding of NaNs the step
    creates by invalid operations (x86's default NaN against the Cortex-M's); any other
    difference fails. A model not generated in the precision is refused by name."""
    model = registry.get(name)
    v = generate_vectors(model, scale=0.3)
    if precision not in model.precisions:
        with pytest.raises(PilError, match=f"only, not {precision}"):
            run_pil(target, precision, v, tmp_path / "o", gen_dir=GEN_DIR, model=model)
        return
    report = run_pil(target, precision, v, tmp_path / "o", gen_dir=GEN_DIR, model=model)
    eq = report["equivalence"]
    assert report["run"]["exit_status"] == 0, report.get("problem")
    assert eq["bit_identical"] or eq["only_nan_encodings_differ"], eq["summary"]
    assert report["firmware_metrics"]["steps_run"] == v.n_steps
    assert report["images"]["production"] is None
    assert not any(t["applies"] for t in report["targets"].values())


def test_production_image_is_a_speed_controllers(open_loop_models):
    model, gen = open_loop_models["toy-lowpass"]
    with pytest.raises(PilError, match="production firmware runs a speed controller"):
        build_image("cortex-m7", "f64", "production", gen_dir=gen, model=model)


def test_speed_controller_without_the_interface_is_refused(tmp_path):
    """A model of role speed-controller must have the measured speed, the torque command,
    the status and ts: refused with what it lacks, before anything is built."""
    import dataclasses
    toy = _toy_module()
    fake = dataclasses.replace(toy.MODEL, role="speed-controller")
    lacks = firmware_check(fake, toy.params_from_config(load_config()))
    assert any("omega_meas" in x for x in lacks) and any("torque_cmd" in x for x in lacks)
    assert any("ts" in x for x in lacks)
    v = VectorSet(("u",), np.zeros((4, 1)), [("zeros", 4)])
    with pytest.raises(PilError, match="lacks the input omega_meas"):
        run_pil("cortex-m7", "f64", v, tmp_path / "o", gen_dir=GEN_DIR, model=fake)
    assert not (tmp_path / "o").exists()


def test_production_loop_feeds_the_extra_input(tmp_path):
    """The production image of the six-input model: the tick reads the model link frame
    (six reals, load_model among them) and the speed sensor, and runs the step over and
    over from SysTick without a fault (the stub's inputs are zero: the disabled path)."""
    b = build_image("cortex-m4f", "f32", "production", gen_dir=GEN_DIR, model="snpi-rbf-ff")
    assert b.warnings == 0, b.output
    syms = symbols(b.elf)
    assert "dynogen_snpi_ff_in_from_values_f32" in syms
    assert not [s for s in syms if s.startswith("dynogen_ctrl_")]
    assert syms["hal_link_frame"][1] == 6 * 4                    # six reals from the link
    entry = syms["dynogen_snpi_ff_step_f32"][0]
    lo, size = syms["control_loop_tick"]
    plugin = [str(build_plugin()), f"entry={entry:#x}", f"caller_lo={lo:#x}",
              f"caller_hi={lo + size:#x}", "out=c.bin"]
    run = run_qemu("mps2-an386", b.elf, tmp_path, plugin=plugin, timeout=3)
    assert run.timed_out                              # still running: no fault, no reset
    steps = np.fromfile(tmp_path / "c.bin", dtype="<u4")
    assert steps.size > 100 and steps.min() > 50


def test_cli_matrix(tmp_path, capsys):
    """`dynogen pil --model pi --target all`: one folder per configuration, a summary
    pil.json and a table."""
    out = tmp_path / "m"
    status = cli_main(["pil", "--model", "pi", "--target", "all", "--scale", "0.05",
                       "--c-dir", str(GEN_DIR), "--out", str(out)])
    summary = json.loads((out / "pil.json").read_text())
    assert status == (0 if summary["passed"] else 1) and summary["equivalent"]
    assert [(r["model"], r["target"], r["precision"]) for r in summary["runs"]] == \
        [("pi", t, p) for t, p in CONFIGS]
    for r in summary["runs"]:
        one = json.loads((out / r["folder"] / "pil.json").read_text())
        assert one["instructions_per_step"]["max"] == r["instructions_per_step"]["max"]
        assert one["stack"]["measured_step_peak_bytes"] == r["step_stack_bytes"]
        assert one["code_size"]["controller"][".text"] == r["controller_text_bytes"]
        assert (out / r["folder"] / "results.dgr").is_file()
    text = capsys.readouterr().out
    assert "insn/step min/mean/max" in text and "cortex-m7" in text


def test_cli_unknown_model_exits_2(tmp_path, capsys):
    status = cli_main(["pil", "--model", "no-such-model", "--target", "cortex-m7",
                       "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err
    assert status == 2 and "no-such-model" in err
    for name in registry.names():
        assert name in err
    assert not (tmp_path / "o").exists()


def test_make_takes_the_model_prefix(tmp_path):
    """`make model-header MODEL=...` maps the fw_* names onto that prefix; a name that is
    not a C prefix is refused."""
    fw = Path(__file__).resolve().parents[1] / "firmware_stub"
    r = subprocess.run(["make", "-s", "-C", str(fw), "model-header", "MODEL=dynogen_smc",
                        "PRECISION=f64", f"BUILD={tmp_path}"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    header = Path(r.stdout.strip().splitlines()[-1]).read_text()
    assert '#include "dynogen_smc_f64.h"' in header
    assert "#define fw_ctrl_step dynogen_smc_step_f64" in header
    assert "#define FW_CTRL_N_IN DYNOGEN_SMC_N_IN_F64" in header
    assert not re.search(r"@[A-Z]+@", header)                   # every placeholder filled
    for args, message in ((["MODEL=Not-A-Prefix"], "MODEL must be"),
                          (["ROLE=plant"], "ROLE must be"),
                          (["ROLE=model", "VARIANT=production"], "production firmware runs a"),
                          (["STATUS=0"], "ROLE=speed-controller has the status"),
                          (["ROLE=model", "VARIANT=pil", "PERIOD_US=2ms"], "PERIOD_US must be")):
        bad = subprocess.run(["make", "-C", str(fw), "image", *args, f"BUILD={tmp_path}"],
                             capture_output=True, text=True)
        assert bad.returncode != 0 and message in bad.stdout + bad.stderr, args
    r = subprocess.run(["make", "-s", "-C", str(fw), "model-header", "MODEL=dynogen_smc",
                        "ROLE=model", "STATUS=0", "PERIOD_US=250", "VARIANT=pil",
                        "PRECISION=f32", f"BUILD={tmp_path / 'm'}"], capture_output=True,
                       text=True)
    header = Path(r.stdout.strip().splitlines()[-1]).read_text()
    assert "#define FW_CTRL_SPEED_CONTROLLER (0)" in header
    assert "#define FW_CTRL_HAS_STATUS (0u)" in header and "#define FW_CTRL_PERIOD_US (250u)" in header
