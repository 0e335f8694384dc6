"""DLC at 20 km/h on mu = 0.4 (Fig. 9): the paper's targets, and SNPI-RBF against SMC."""
import json
import subprocess
import sys

import numpy as np
import pytest

from conftest import scenario_run
from dynogen.scenarios.metrics import TARGETS
from dynogen.scenarios.simulate import COLUMNS


@pytest.mark.parametrize("figure", sorted(TARGETS))
def test_snpi_rbf_meets_the_paper_targets(figure):
    _, m = scenario_run("dlc", "snpi-rbf")
    assert m["finite"]
    assert m[figure] <= TARGETS[figure], (figure, m[figure])


def test_the_dlc_course_is_driven():
    trace, _ = scenario_run("dlc", "snpi-rbf")
    assert np.max(np.abs(trace["y_ref"])) >= 3.0          # the lane offset is reached
    assert np.max(trace["y"]) >= 3.0
    assert np.max(np.abs(trace["delta"])) > 0.01
    v = trace["vx"][trace["t"] > 2.0]
    assert np.all(np.abs(v - 20.0 / 3.6) < 0.5)           # held near 20 km/h


def test_snpi_rbf_beats_smc_on_speed_fluctuation_and_load_accuracy():
    _, ours = scenario_run("dlc", "snpi-rbf")
    _, smc = scenario_run("dlc", "smc")
    assert ours["speed_error_rms_pct"] < smc["speed_error_rms_pct"]
    assert ours["load_error_rms_nm"] < smc["load_error_rms_nm"]


def test_gains_are_tuned_online_within_their_bounds():
    trace, _ = scenario_run("dlc", "snpi-rbf")
    for side in ("l", "r"):
        kp, ki = trace[f"kp_{side}"], trace[f"ki_{side}"]
        assert np.all((kp >= 0.0) & (kp <= 50.0)) and np.all(ki >= 0.0)
        assert np.ptp(kp) > 1.0                            # tuned, not constant


def test_simulate_cli_writes_trace_metrics_and_figures(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-m", "dynogen", "simulate", "--scenario", "dlc",
                           "--controller", "pi", "--duration", "1.0", "--out", str(out)],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    header = (out / "trace.csv").read_text().splitlines()[0].split(",")
    assert header == list(COLUMNS)
    for required in ("t", "x", "y", "y_ref", "vx", "vy", "r", "delta", "omega_ref_l", "omega_dm_r",
                     "omega_dyno_l", "T_dm_r", "T_shaft_l", "T_theory_r", "T_cmd_l", "kp_r", "ki_l",
                     "dydu_r", "Fz_fl", "Fx_rr", "Fy_fr", "lambda_rl", "alpha_fl", "mu_rr"):
        assert required in header
    rows = np.loadtxt(out / "trace.csv", delimiter=",", skiprows=1)
    assert rows.shape == (int(round(1.0 / 0.0005)), len(COLUMNS))
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["controller"] == "pi" and "targets" in metrics
    for png in ("track", "steering", "speeds", "loads", "gains", "adhesion_limit"):
        assert (out / f"{png}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
