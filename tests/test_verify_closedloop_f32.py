"""Closed loop, f32: with a speed controller's single-precision C in the loop, every
target the f64 run meets is met, and a window is bit for bit the float32 Python
reference in the loop.

The default model: DLC and split-mu full length, the drive cycle its first 60 s (the
first launch, the lane changes from 28 to 55 s and the launches after them), and all of
the paper's gated targets; `dynogen verify` runs the whole 195 s cycle. Every other
speed controller: a window of each scenario."""
import pytest

from dynogen import registry
from dynogen.verify import closedloop, suite
from dynogen.verify.testing import config_and_params, model_build

DEFAULT = registry.get(registry.DEFAULT)
SPEED = {m.name: m for m in registry.speed_controllers()}
CFG, PARAMS = config_and_params(DEFAULT)
DRIVE_CYCLE_WINDOW = 60.0
WINDOW = 3.0


@pytest.fixture(scope="module")
def build():
    return model_build(DEFAULT, precisions=("f32",))


@pytest.mark.parametrize("scenario", ["dlc", "split-mu", "drive-cycle"])
def test_scenario_meets_the_targets_in_single_precision(build, scenario):
    duration = closedloop.scenario_duration(scenario, CFG, quick=False)
    if scenario == "drive-cycle":
        duration = DRIVE_CYCLE_WINDOW
    c = closedloop.c_runs(DEFAULT, scenario, CFG, {"f32": build}, ("f32",), duration, f32_window=0.5)
    m = c["f32"]["metrics"]
    assert m["finite"] and m["duration_s"] == pytest.approx(duration)
    targets = closedloop.targets_met(scenario, m)
    assert closedloop.gated_targets_met(targets), targets
    gated = {k for k, t in targets.items() if t["gated"]}
    if scenario == "split-mu":
        assert targets["load_error_rms_nm"]["figure"] == "load_error_vs_model_rms_nm"
        assert gated == {"speed_error_max_pct", "load_error_rms_nm", "work_error_pct"}
    else:
        assert gated == set(targets)
    if scenario == "drive-cycle":
        assert targets["speed_error_max_pct"]["figure"] == "speed_error_max_pct_after_first_launch"
    assert c["f32"]["window"]["identical"], c["f32"]["window"]


def test_window_equals_the_float32_reference_in_the_loop(build):
    c = closedloop.c_runs(DEFAULT, "dlc", CFG, {"f32": build}, ("f32",), 2.0, f32_window=2.0)
    w = c["f32"]["window"]
    assert w["identical"], w
    assert w["samples"] == int(round(2.0 / CFG.controller.sample_time))


@pytest.mark.parametrize("scenario", suite.SCENARIO_NAMES)
@pytest.mark.parametrize("name", sorted(set(SPEED) - {DEFAULT.name}))
def test_every_speed_controller_meets_the_targets_of_its_f64_run(name, scenario):
    m = SPEED[name]
    res = closedloop.run_closed_loop(m, scenario, CFG, {"f32": model_build(m, precisions=("f32",))},
                                     ("f32",), WINDOW, f32_window=1.0)
    assert res.f32["targets_met"], (res.f32["targets"], res.f32["targets_met_by_f64"])
    assert res.f32["window_vs_float32_reference"]["identical"], res.f32["window_vs_float32_reference"]
    assert res.f32["metrics"]["finite"]


def test_the_f32_target_rule_is_those_the_f64_run_meets():
    t64 = {"a": {"met": True, "gated": True}, "b": {"met": False, "gated": True},
           "c": {"met": True, "gated": False}}
    ok = {"a": {"met": True, "gated": True}, "b": {"met": False, "gated": True},
          "c": {"met": False, "gated": False}}
    assert closedloop.same_targets(ok, t64)
    assert not closedloop.same_targets(dict(ok, a={"met": False, "gated": True}), t64)
