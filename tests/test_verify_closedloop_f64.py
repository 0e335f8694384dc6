"""Closed loop, f64: the scenarios with the C controller in the loop give the traces of
the Python controller in the loop, bit for bit (one full DLC, windows of the others)."""
import numpy as np
import pytest

from dynogen.controller import ControllerRunner
from dynogen.verify import cbuild, closedloop
from dynogen.verify.testing import config_and_params, generated_sources, interface

CFG, PARAMS = config_and_params()


@pytest.fixture(scope="module")
def build():
    return cbuild.build(generated_sources(), cbuild.DEFAULT_TOOLCHAIN, ("f64",), interface())


def test_c_controller_has_the_runner_interface(build):
    c = closedloop.CController(build, "f64")
    py = ControllerRunner("snpi-rbf", CFG)
    for args in ((50.0, 0.0, 49.5, 2000.0, 1.0), (50.0, 3.0, 50.5, 2000.0, 1.0),
                 (float("nan"), 0.0, 49.0, 2000.0, 1.0), (50.0, 0.0, 49.5, 2000.0, 0.0),
                 (52.0, 0.0, 49.5, 2000.0, 1.0)):
        a, b = py.step(*args), c.step(*args)
        assert set(a) == set(b)
        for key in a:
            assert np.float64(a[key]).tobytes() == np.float64(b[key]).tobytes(), (args, key)
    c.reset()
    py.reset()
    assert c.step(50.0, 0.0, 49.5, 2000.0)["torque_cmd"] == py.step(50.0, 0.0, 49.5, 2000.0)["torque_cmd"]


def test_full_dlc_traces_are_bit_identical(build):
    duration = closedloop.scenario_duration("dlc", CFG, quick=False)
    assert duration == pytest.approx(30.0)
    res = closedloop.run_closed_loop("dlc", CFG, {"f64": build}, ("f64",), duration)
    cmp = res.f64["comparison"]
    assert cmp["identical"], cmp
    assert cmp["samples"] == int(round(duration / CFG.controller.sample_time))
    assert cmp["columns_compared"] == len(res.traces["f64_py"])
    # the C in the loop is what makes the run fast (the plant dominates)
    assert res.f64["seconds_c"] < res.f64["seconds_python"]


@pytest.mark.parametrize("scenario", ["split-mu", "drive-cycle"])
def test_scenario_windows_are_bit_identical(build, scenario):
    res = closedloop.run_closed_loop(scenario, CFG, {"f64": build}, ("f64",), 3.0)
    assert res.f64["comparison"]["identical"], res.f64["comparison"]


def test_a_one_bit_difference_in_a_trace_is_found():
    t = np.arange(10.0)
    ref = {"t": t, "T_cmd_l": np.linspace(-1.0, 1.0, 10), "status_l": np.zeros(10)}
    got = {k: v.copy() for k, v in ref.items()}
    got["T_cmd_l"][7] = np.nextafter(got["T_cmd_l"][7], np.inf)
    got["status_l"][9] = -0.0
    cmp = closedloop.compare_traces(ref, got)
    assert not cmp["identical"]
    assert cmp["mismatching_columns"] == ["T_cmd_l", "status_l"]
    assert cmp["first_mismatch"]["column"] == "T_cmd_l" and cmp["first_mismatch"]["sample"] == 7
    assert closedloop.compare_traces(ref, {k: v.copy() for k, v in ref.items()})["identical"]
