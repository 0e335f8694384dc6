"""Closed loop, f64: the scenarios with a speed controller's C in the loop give the traces
of its Python reference in the loop, bit for bit (the default model: one full DLC and
windows of the others; every other speed controller: a window of each scenario)."""
import numpy as np
import pytest

from dynogen import registry
from dynogen.controller import ControllerRunner
from dynogen.verify import closedloop, suite
from dynogen.verify.testing import config_and_params, model_build

DEFAULT = registry.get(registry.DEFAULT)
SPEED = {m.name: m for m in registry.speed_controllers()}
CFG, PARAMS = config_and_params(DEFAULT)
WINDOW = 3.0


@pytest.fixture(scope="module")
def build():
    return model_build(DEFAULT, precisions=("f64",))


@pytest.mark.parametrize("name", sorted(SPEED))
def test_c_controller_has_the_runner_interface(name):
    m = SPEED[name]
    c = closedloop.CController(model_build(m, precisions=("f64",)), "f64")
    py = ControllerRunner(m, CFG)
    names = ("omega_ref", "domega_ref", "omega_meas", "fx_max", "enable")
    for args in ((50.0, 0.0, 49.5, 2000.0, 1.0), (50.0, 3.0, 50.5, 2000.0, 1.0),
                 (float("nan"), 0.0, 49.0, 2000.0, 1.0), (50.0, 0.0, 49.5, 2000.0, 0.0),
                 (52.0, 0.0, 49.5, 2000.0, 1.0)):
        offered = dict(zip(names, args), load_model=12.5)   # every signal the bench offers
        a, b = py.step(**offered), c.step(**offered)
        assert set(a) == set(b)
        for key in a:
            assert np.float64(a[key]).tobytes() == np.float64(b[key]).tobytes(), (args, key)
    c.reset()
    py.reset()
    offered = dict(omega_ref=50.0, domega_ref=0.0, omega_meas=49.5, fx_max=2000.0, load_model=0.0)
    assert c.step(**offered)["torque_cmd"] == py.step(**offered)["torque_cmd"]


def test_full_dlc_traces_are_bit_identical(build):
    duration = closedloop.scenario_duration("dlc", CFG, quick=False)
    assert duration == pytest.approx(30.0)
    res = closedloop.run_closed_loop(DEFAULT, "dlc", CFG, {"f64": build}, ("f64",), duration)
    cmp = res.f64["comparison"]
    assert cmp["identical"], cmp
    assert cmp["samples"] == int(round(duration / CFG.controller.sample_time))
    assert cmp["columns_compared"] == len(res.traces["f64_py"])
    # the C in the loop is what makes the run fast (the plant dominates)
    assert res.f64["seconds_c"] < res.f64["seconds_python"]


@pytest.mark.parametrize("scenario", ["split-mu", "drive-cycle"])
def test_scenario_windows_are_bit_identical(build, scenario):
    res = closedloop.run_closed_loop(DEFAULT, scenario, CFG, {"f64": build}, ("f64",), WINDOW)
    assert res.f64["comparison"]["identical"], res.f64["comparison"]


@pytest.mark.parametrize("scenario", suite.SCENARIO_NAMES)
@pytest.mark.parametrize("name", sorted(set(SPEED) - {DEFAULT.name}))
def test_every_speed_controller_in_the_loop_is_bit_identical(name, scenario):
    m = SPEED[name]
    res = closedloop.run_closed_loop(m, scenario, CFG, {"f64": model_build(m, precisions=("f64",))},
                                     ("f64",), WINDOW)
    cmp = res.f64["comparison"]
    assert cmp["identical"], cmp
    assert cmp["samples"] == int(round(WINDOW / CFG.controller.sample_time))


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
    # the digests of the traces tell the same columns apart
    dig = closedloop.compare_digests(closedloop.trace_digest(ref), closedloop.trace_digest(got))
    assert not dig["identical"] and dig["mismatching_columns"] == ["T_cmd_l", "status_l"]
    assert closedloop.compare_digests(closedloop.trace_digest(ref), closedloop.trace_digest(ref))["identical"]
