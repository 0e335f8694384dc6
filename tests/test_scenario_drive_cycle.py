"""ECE-15 driving cycle with lane changes from 28 to 55 s (Fig. 11)."""
import numpy as np
import pytest

from conftest import scenario_run
from dynogen.scenarios.metrics import TARGETS


def test_the_cycle_is_followed_and_the_lanes_are_changed():
    trace, _ = scenario_run("drive-cycle", "snpi-rbf")
    assert trace["t"][-1] == pytest.approx(195.0, abs=0.01)
    moving = trace["v_ref"] > 1.0
    assert np.max(np.abs(trace["vx"][moving] - trace["v_ref"][moving])) < 1.0
    window = (trace["t"] > 28.0) & (trace["t"] < 55.0)
    assert np.max(np.abs(trace["y_ref"][window])) > 3.0
    assert np.all(np.abs(trace["y_ref"][trace["t"] < 27.0]) < 1e-9)
    assert np.all(np.abs(trace["y_ref"][trace["t"] > 56.0]) < 1e-9)


@pytest.mark.parametrize("figure", ["speed_error_max_pct", "load_error_rms_nm", "work_error_pct"])
def test_targets_over_the_cycle(figure):
    _, m = scenario_run("drive-cycle", "snpi-rbf")
    assert m["finite"]
    assert m[figure] <= TARGETS[figure], (figure, m[figure])


def test_gains_adapt_differently_on_the_two_sides():
    trace, _ = scenario_run("drive-cycle", "snpi-rbf")
    assert np.max(np.abs(trace["ki_l"] - trace["ki_r"])) > 0.0
