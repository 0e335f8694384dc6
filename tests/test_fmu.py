"""`dynogen fmu`: FMUs that fmpy validates, loads and simulates, bit for bit the Python reference.

The one-step co-simulation convention (fmpy's Co-Simulation loop): the inputs of row k are
set at t(k), fmi*DoStep(t(k), ts) runs one sample, and the outputs recorded at t(k+1), row
k + 1 of the result, are the reference step of the inputs of row k; row 0 holds the start
values (0). Real outputs are compared as integer views (uint64 for f64, uint32 for f32),
so a sign of zero or a NaN payload counts; the status word as uint32.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from dynogen import registry
from dynogen.cli import main
from dynogen.config import load_config
from dynogen.fmu.variables import RENAMED
from dynogen.verify.reference import run_reference
from dynogen.verify.vectors import VectorSet, generate_vectors

import fmpy  # noqa: E402  (a missing fmpy must fail the module, not skip it)
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

#: fmpy looks for input events with numpy.diff, which meets the bad values of the vectors
pytestmark = pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")

CFG = load_config()
TS = CFG.controller.sample_time
#: rows of each verify sequence in the stitched window (closed-loop-like runs, decision
#: boundaries, bad values in every input, random points: every kind, in a short run)
ROWS_PER_SEQUENCE = 200
BUILDS = [("snpi-rbf", "3", "f64"), ("snpi-rbf", "3", "f32"), ("snpi-rbf", "2", "f64")]


def _build(out: Path, model: str, fmi: str, precision: str, *extra: str) -> Path:
    path = out / f"{model}-fmi{fmi}-{precision}{'-src' if extra else ''}.fmu"
    rc = main(["fmu", "--model", model, "--fmi", fmi, "--precision", precision,
               "--out", str(path), *extra])
    assert rc == 0 and path.is_file()
    return path


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmu")
    return {key: _build(out, *key) for key in BUILDS}


def _window(model) -> VectorSet:
    """The verify vector set of the model, the first rows of every sequence stitched into
    one continuous run (simulate_fmu runs one instance without resets). For a speed
    controller: its input guard keeps every bad value out of the state, so no sequence
    leaves anything to the next but a state the reference reaches the same way."""
    vs = generate_vectors(model, CFG, scale=0.2)
    rows = np.concatenate([vs.data[s:s + n][:ROWS_PER_SEQUENCE]
                           for s, (_label, n) in zip(vs.starts(), vs.sequences)])
    return VectorSet(vs.names, rows, [("window", len(rows))], vs.seed)


def _sequences(model) -> list[VectorSet]:
    """The verify vector set of the model, each sequence (its first rows) on its own: a
    model without an input guard keeps a NaN in its state, and two NaNs meeting give the
    payload of either (IEEE 754 leaves it open), so each sequence starts from a reset."""
    vs = generate_vectors(model, CFG, scale=0.2)
    out = []
    for start, (label, n) in zip(vs.starts(), vs.sequences):
        n = min(n, ROWS_PER_SEQUENCE)
        out.append(VectorSet(vs.names, vs.data[start:start + n], [(label, n)]))
    return out


def _input_table(vs: VectorSet, precision: str) -> np.ndarray:
    data = vs.as_precision(precision)
    n = vs.n_steps
    table = np.zeros(n + 1, dtype=[("time", "f8")] + [(k, "f8") for k in vs.names])
    table["time"] = np.arange(n + 1) * TS
    for i, name in enumerate(vs.names):
        table[name][:n] = data[:, i]
        table[name][n] = data[-1, i]
    return table


def _int_view(a: np.ndarray, precision: str) -> np.ndarray:
    if a.dtype.kind in "ui":
        return a.astype(np.uint32)
    real = np.float32 if precision == "f32" else np.float64
    return np.ascontiguousarray(a, dtype=real).view(np.uint32 if precision == "f32" else np.uint64)


def _compare(fmu, model, vs: VectorSet, precision: str) -> tuple[int, int]:
    ref = run_reference(model, vs, precision, cfg=CFG)
    res = simulate_fmu(str(fmu), start_time=0.0, stop_time=vs.n_steps * TS,
                       output_interval=TS, input=_input_table(vs, precision))
    assert len(res) == vs.n_steps + 1
    bad = total = 0
    for name in ref.output_names:
        want = _int_view(ref.outputs[name], precision)
        got = res[RENAMED.get(name, name)][1:]      # the DVRRT's `time` is `model_time`
        if ref.outputs[name].dtype.kind == "f":
            assert got.dtype == (np.float32 if precision == "f32" else np.float64), name
        got = _int_view(got, precision)
        bad += int(np.count_nonzero(got != want))
        total += want.size
    return bad, total


def _mismatches(fmu: Path, model_name: str, precision: str) -> tuple[int, int]:
    """(mismatching values, values compared) of every output over the window (speed
    controllers) or over every sequence from a reset (other models)."""
    model = registry.get(model_name)
    if model.role == "speed-controller":
        return _compare(fmu, model, _window(model), precision)
    unzipped = fmpy.extract(str(fmu))
    try:
        counts = [_compare(unzipped, model, vs, precision) for vs in _sequences(model)]
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)
    return sum(c[0] for c in counts), sum(c[1] for c in counts)


def test_validate_reports_nothing(built):
    for key, path in built.items():
        assert validate_fmu(str(path)) == [], key


@pytest.mark.parametrize("key", BUILDS, ids=lambda k: "-".join(k))
def test_bit_identical_to_the_reference(built, key):
    model, _fmi, precision = key
    bad, total = _mismatches(built[key], model, precision)
    assert total > 7 * 1000
    assert bad == 0, f"{bad} of {total} output values differ from the Python reference"


def test_model_description_from_the_signals(built):
    md = read_model_description(str(built[("snpi-rbf", "3", "f32")]))
    model = registry.get("snpi-rbf")
    params = model.params_from_config(CFG)
    by_name = {v.name: v for v in md.modelVariables}
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert float(md.defaultExperiment.stepSize) == TS
    for sig in model.inputs:
        v = by_name[sig.name]
        assert (v.type, v.causality, v.variability, v.unit) == ("Float32", "input", "discrete", sig.unit)
        assert v.description == sig.doc
    assert by_name["status"].type == "UInt32"
    assert by_name["torque_cmd"].unit == "N*m"
    units = {u.name: u for u in md.unitDefinitions}
    nm = units["N*m"].baseUnit
    assert (nm.kg, nm.m, nm.s, nm.rad) == (1, 2, -2, 0)
    # parameter start values: the configuration's, rounded to binary32 (shortest text
    # that reads back as that binary32)
    for name, value in (("kp_initial", params["kp_initial"]),
                        ("c_initial[5][2]", params["c_initial"][5][2]),
                        ("ki_max", params["ki_max"])):
        want = np.float32(value)
        assert np.float32(float(by_name[name].start)).tobytes() == want.tobytes(), name
    assert by_name["kp_initial"].variability == "fixed"


def test_every_fmi_function_is_exported(built):
    headers = Path(fmpy.__file__).parent / "c-code"
    for (model, fmi, precision), path in built.items():
        text = (headers / f"fmi{fmi}Functions.h").read_text()
        wanted = set(re.findall(rf"FMI{fmi}_Export\s+fmi{fmi}\w+TYPE\s+(fmi{fmi}\w+);", text))
        assert len(wanted) == {"2": 44, "3": 75}[fmi]
        with zipfile.ZipFile(path) as zf:
            so = [n for n in zf.namelist() if n.endswith(".so")]
            folder = {"2": "binaries/linux64/", "3": "binaries/x86_64-linux/"}[fmi]
            assert so == [f"{folder}dynogen_ctrl_{precision}.so"]
            lib = Path(path).with_suffix(".so")
            lib.write_bytes(zf.read(so[0]))
        out = subprocess.run(["nm", "-D", "--defined-only", str(lib)], capture_output=True,
                             text=True, check=True).stdout
        exported = {line.split()[-1] for line in out.splitlines() if " T " in line}
        assert wanted <= exported, sorted(wanted - exported)
        assert exported <= wanted, sorted(exported - wanted)   # nothing of the model leaks


def test_parameters_are_set_before_initialisation(built, tmp_path):
    """A fixed parameter given as a start value reaches the model: torque_max lowered, the
    command saturates at it, as the reference run with the same parameter does."""
    model = registry.get("snpi-rbf")
    vs = _window(model)
    params = dict(model.params_from_config(CFG), torque_max=3.0)
    ref = run_reference(model, vs, "f64", params=params)
    res = simulate_fmu(str(built[("snpi-rbf", "3", "f64")]), start_time=0.0,
                       stop_time=vs.n_steps * TS, output_interval=TS,
                       input=_input_table(vs, "f64"), start_values={"torque_max": 3.0})
    got = res["torque_cmd"][1:]
    assert np.abs(got).max() == 3.0
    assert np.array_equal(got.view(np.uint64), ref.outputs["torque_cmd"].view(np.uint64))


def test_refuses_other_step_sizes_and_late_parameters(built):
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi3 import FMU3Slave, fmi3Error
    path = built[("snpi-rbf", "3", "f64")]
    md = read_model_description(str(path))
    unzipped = fmpy.extract(str(path))
    try:
        fmu = FMU3Slave(guid=md.guid, unzipDirectory=unzipped,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="probe")
        fmu.instantiate()
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        vr = {v.name: v.valueReference for v in md.modelVariables}
        with pytest.raises(FMICallException) as exc:
            fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.7 * TS)
        assert exc.value.status == fmi3Error
        with pytest.raises(FMICallException) as exc:
            fmu.setFloat64([vr["torque_max"]], [1.0])
        assert exc.value.status == fmi3Error
        with pytest.raises(FMICallException):
            fmu.setFloat64([vr["torque_cmd"]], [1.0])          # an output
        with pytest.raises(FMICallException):
            fmu.getFloat64([len(md.modelVariables)])         # no such variable
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=3 * TS)
        fmu.terminate()
        fmu.freeInstance()
    finally:
        shutil.rmtree(unzipped, ignore_errors=True)


@pytest.mark.parametrize("key, binary", [
    (("snpi-rbf", "3", "f32"), "binaries/x86_64-linux/dynogen_ctrl_f32.so"),
    (("pi", "2", "f64"), "binaries/linux64/dynogen_pi_f64.so")], ids=["fmi3-f32", "fmi2-f64"])
def test_source_fmu_compiled_by_fmpy_gives_the_same_bits(tmp_path, key, binary):
    """`fmpy compile` (CMake, the importer's own FMI headers) builds the sources alone:
    from buildDescription.xml (FMI 3) or SourceFiles (FMI 2)."""
    assert shutil.which("cmake"), "cmake is needed by fmpy compile"
    path = _build(tmp_path, *key, "--sources-only")
    with zipfile.ZipFile(path) as zf:
        assert not [n for n in zf.namelist() if n.startswith("binaries/")]
        assert ("sources/buildDescription.xml" in zf.namelist()) == (key[1] == "3")
    proc = subprocess.run([sys.executable, "-m", "fmpy.cli", "compile", str(path)],
                          capture_output=True, text=True, cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with zipfile.ZipFile(path) as zf:
        assert binary in zf.namelist()
    bad, total = _mismatches(path, key[0], key[2])
    assert total > 7 * 1000 and bad == 0


@pytest.mark.parametrize("key", [("bench", "2", "f64"), ("vcu", "3", "f32"), ("dvrrt", "3", "f64")],
                         ids=lambda k: "-".join(k))
def test_plant_model_fmu_is_bit_identical(tmp_path, key):
    """The wrapper is generic: the plant models too (the bench side and the DVRRT, f64
    only, the DVRRT's output `time` as `model_time`; the VCU in f32)."""
    path = _build(tmp_path, *key)
    assert validate_fmu(str(path)) == []
    bad, total = _mismatches(path, key[0], key[2])
    assert total > 1000 and bad == 0


@pytest.mark.parametrize("argv, message", [
    (["--fmi", "2", "--precision", "f32"], "FMI 2.0 has no single-precision"),
    (["--model", "dvrrt", "--precision", "f32"], "f64 only"),
    (["--model", "no-such-model"], "unknown model"),
])
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "x.fmu"
    assert main(["fmu", *argv, "--out", str(out)]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_bad_out_name_exits_2(tmp_path, capsys):
    assert main(["fmu", "--out", str(tmp_path / "x.zip")]) == 2
    assert ".fmu" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_configuration_gives_the_parameters(tmp_path):
    """--config: the FMU's parameter start values and compiled defaults are that
    configuration's (kp_initial 5 -> 7), and its outputs that configuration's reference."""
    from dynogen.config import loader
    text = (Path(loader.__file__).parent / "bench.toml").read_text()
    old = 'kp_initial = { value = 5.0,'
    assert old in text
    toml = tmp_path / "bench.toml"
    toml.write_text(text.replace(old, 'kp_initial = { value = 7.0,'))
    path = tmp_path / "kp7.fmu"
    assert main(["fmu", "--model", "snpi-rbf", "--config", str(toml), "--out", str(path)]) == 0
    md = read_model_description(str(path))
    assert {v.name: v for v in md.modelVariables}["kp_initial"].start in ("7.0", 7.0)
    cfg = load_config(toml)
    model = registry.get("snpi-rbf")
    vs = _window(model)
    ref = run_reference(model, vs, "f64", cfg=cfg)
    res = simulate_fmu(str(path), start_time=0.0, stop_time=vs.n_steps * TS,
                       output_interval=TS, input=_input_table(vs, "f64"))
    assert res["kp"][1] == 7.0
    assert np.array_equal(res["kp"][1:].view(np.uint64), ref.outputs["kp"].view(np.uint64))


def test_same_inputs_same_bytes(tmp_path):
    a = _build(tmp_path / "a", "pi", "3", "f64")
    b = _build(tmp_path / "b", "pi", "3", "f64")
    assert a.read_bytes() == b.read_bytes()
