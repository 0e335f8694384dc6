"""Closed loop, f32: the paper's targets with the single-precision C in the loop, and a
window bit for bit against the float32 Python reference in the loop.

DLC and split-mu run full length; the drive cycle its first 60 s (the first launch, the
lane changes from 28 to 55 s and the launches after them); `dynogen verify` runs the
whole 195 s cycle."""
import pytest

from dynogen.verify import cbuild, closedloop
from dynogen.verify.testing import config_and_params, generated_sources, interface

CFG, PARAMS = config_and_params()


@pytest.fixture(scope="module")
def build():
    return cbuild.build(generated_sources(), cbuild.DEFAULT_TOOLCHAIN, ("f32",), interface())


DRIVE_CYCLE_WINDOW = 60.0


@pytest.mark.parametrize("scenario", ["dlc", "split-mu", "drive-cycle"])
def test_scenario_meets_the_targets_in_single_precision(build, scenario):
    duration = closedloop.scenario_duration(scenario, CFG, quick=False)
    if scenario == "drive-cycle":
        duration = DRIVE_CYCLE_WINDOW
    c = closedloop.c_runs(scenario, CFG, {"f32": build}, ("f32",), duration, f32_window=0.5)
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
    c = closedloop.c_runs("dlc", CFG, {"f32": build}, ("f32",), 2.0, f32_window=2.0)
    w = c["f32"]["window"]
    assert w["identical"], w
    assert w["samples"] == int(round(2.0 / CFG.controller.sample_time))
