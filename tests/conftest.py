"""Shared fixtures: closed-loop scenario runs are cached per test process."""
from __future__ import annotations

import functools

from dynogen.config import load_config
from dynogen.controller import ControllerRunner
from dynogen.scenarios.definitions import build_scenario
from dynogen.scenarios.metrics import compute_metrics
from dynogen.scenarios.simulate import simulate


@functools.lru_cache(maxsize=None)
def scenario_run(scenario: str, controller: str):
    """(trace, metrics) of the full scenario with the Python reference controller."""
    cfg = load_config()
    trace = simulate(build_scenario(scenario, cfg), cfg, lambda side: ControllerRunner(controller, cfg))
    return trace, compute_metrics(trace, cfg.controller.sample_time, scenario)
