"""MDF4 traces: written by dynogen, read back by asammdf bit for bit, units and comments
from the signal declarations, uint32 status and float32 f32 channels kept."""
from __future__ import annotations

import subprocess

import numpy as np
import pytest

import asammdf  # noqa: F401  (a missing asammdf must fail the module, not skip it)
from asammdf import MDF

from dynogen import mdf, registry
from dynogen.cli import main
from dynogen.config import load_config
from dynogen.controller import ControllerRunner
from dynogen.scenarios import simulate as sim
from dynogen.scenarios.definitions import build_scenario
from dynogen.sil.loop import run_sil
from dynogen.verify.sources import REPO

CFG = load_config()


def _bits(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    return a.view({8: np.uint64, 4: np.uint32}[a.dtype.itemsize]) if a.dtype.kind == "f" else a


@pytest.fixture(scope="module")
def dlc_trace():
    scenario = build_scenario("dlc", CFG)
    return sim.simulate(scenario, CFG, lambda side: ControllerRunner("snpi-rbf", CFG),
                        duration=0.5)


def test_read_back_bit_for_bit(dlc_trace, tmp_path):
    path = mdf.write_trace_mdf(dlc_trace, tmp_path / "trace.mf4", "snpi-rbf")
    back, meta = mdf.read_trace_mdf(path)
    for column in sim.COLUMNS:
        got = back[column]
        want = dlc_trace[column]
        if column.startswith(("status_", "fault_")):
            assert got.dtype == np.uint32, column
            assert np.array_equal(got, want.astype(np.uint32)) and np.array_equal(
                got.astype(np.float64), want), column
        else:
            assert got.dtype == np.float64, column
            assert np.array_equal(_bits(got), _bits(want)), column
    with MDF(str(path)) as f:
        assert f.version == "4.10"
        assert len(f.groups) == 1                       # one rate, one channel group
        assert f.get("T_cmd_l").unit == "N*m"
        assert f.get("omega_dyno_r").unit == "rad/s"
        assert f.get("Fz_fl").unit == "N"
        assert np.array_equal(f.get("vx").timestamps, dlc_trace["t"])


def test_units_and_comments_from_the_declarations(dlc_trace, tmp_path):
    path = mdf.write_trace_mdf(dlc_trace, tmp_path / "trace.mf4", "snpi-rbf")
    _back, meta = mdf.read_trace_mdf(path)
    ctrl = {s.name: s for s in registry.get("snpi-rbf").outputs}
    bench = {s.name: s for s in registry.get("bench").outputs}
    dvrrt = {s.name: s for s in registry.get("dvrrt").outputs}
    expected = {"T_cmd_l": (ctrl["torque_cmd"], "ctrl_l.torque_cmd"),
                "kp_r": (ctrl["kp"], "ctrl_r.kp"),
                "omega_meas_l": (bench["omega_meas"], "bench_l.omega_meas of the previous sample"),
                "psi": (dvrrt["psi"], "dvrrt.psi")}
    for column, (sig, source) in expected.items():
        _dtype, unit, comment = meta[column]
        assert unit == sig.unit
        assert sig.doc and sig.doc in comment and source in comment, (column, comment)


def test_f32_controller_channels_stay_float32(tmp_path):
    scenario = build_scenario("dlc", CFG)
    trace, _facts = run_sil(scenario, "snpi-rbf", CFG, "f32", duration=0.2)
    path = mdf.write_trace_mdf(trace, tmp_path / "trace.mf4", "snpi-rbf", "f32")
    back, _meta = mdf.read_trace_mdf(path)
    for column in ("T_cmd_l", "kp_r", "dydu_l", "adhesion_torque_r"):
        assert back[column].dtype == np.float32, column
        assert np.array_equal(_bits(back[column].astype(np.float64)), _bits(trace[column]))
    assert back["status_l"].dtype == np.uint32
    assert back["omega_dyno_l"].dtype == np.float64      # the plant stays f64
    assert np.array_equal(_bits(back["omega_dyno_l"]), _bits(trace["omega_dyno_l"]))


def test_a_lossy_column_is_refused(dlc_trace, tmp_path):
    bad = sim.Trace(dlc_trace)
    bad["status_l"] = dlc_trace["status_l"] + 0.5
    with pytest.raises(mdf.MdfError, match="status_l"):
        mdf.write_trace_mdf(bad, tmp_path / "trace.mf4", "snpi-rbf")
    bad = sim.Trace(dlc_trace)
    bad["T_cmd_l"] = dlc_trace["T_cmd_l"] + 1e-12
    with pytest.raises(mdf.MdfError, match="T_cmd_l"):
        mdf.write_trace_mdf(bad, tmp_path / "trace.mf4", "snpi-rbf", "f32")


@pytest.mark.parametrize("fmt, files", [("mf4", {"trace.mf4"}), ("both", {"trace.csv", "trace.mf4"}),
                                        (None, {"trace.csv"})])
def test_simulate_format(tmp_path, fmt, files):
    out = tmp_path / "run"
    argv = ["simulate", "--scenario", "dlc", "--duration", "0.6", "--no-plots", "--out", str(out)]
    assert main(argv + (["--format", fmt] if fmt else [])) == 0
    traces = {p.name for p in out.iterdir() if p.name.startswith("trace.")}
    assert traces == files
    if "trace.mf4" in files:
        back, _meta = mdf.read_trace_mdf(out / "trace.mf4")
        assert len(back["t"]) == 1200


def test_sil_both_formats_agree(tmp_path):
    out = tmp_path / "sil"
    assert main(["sil", "--scenario", "dlc", "--duration", "0.6", "--no-plots",
                 "--format", "both", "--out", str(out)]) == 0
    back, _meta = mdf.read_trace_mdf(out / "trace.mf4")
    rows = np.loadtxt(out / "trace.csv", delimiter=",", skiprows=1)
    header = (out / "trace.csv").read_text().splitlines()[0].split(",")
    assert header == list(sim.COLUMNS)
    for i, column in enumerate(header):        # the CSV holds 9 significant digits
        np.testing.assert_allclose(back[column].astype(np.float64), rows[:, i], rtol=1e-8,
                                   atol=0.0, err_msg=column)


def test_bad_format_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["simulate", "--scenario", "dlc", "--format", "mdf", "--out", str(tmp_path / "x")])
    assert exc.value.code == 2
    assert not (tmp_path / "x").exists()


def test_no_measurement_file_is_committed():
    """MDF4 files carry their save time (not byte-reproducible): none is in the repository."""
    tracked = subprocess.run(["git", "ls-files", "*.mf4", "*.MF4", "*.mdf"], cwd=REPO,
                             capture_output=True, text=True, check=True).stdout.split()
    assert tracked == []
