"""Shared fixtures: closed-loop scenario runs, cached per test process.

The full scenarios run as the generated C loop (`dynogen.sil`), which equals the Python
reference run bit for bit in f64: tests/test_sil.py checks every column of a full DLC
and windows of the others against `simulate`, and `dynogen verify` the three scenarios
at full length. The scenario tests then check the paper's targets on exactly the Python
reference's figures in seconds instead of minutes.
"""
from __future__ import annotations

import functools

from dynogen.config import load_config
from dynogen.scenarios.definitions import build_scenario
from dynogen.scenarios.metrics import compute_metrics
from dynogen.sil.loop import run_sil


@functools.lru_cache(maxsize=None)
def scenario_run(scenario: str, controller: str):
    """(trace, metrics) of the full scenario with the controller (f64, bit for bit the
    Python reference's run)."""
    cfg = load_config()
    trace, _facts = run_sil(build_scenario(scenario, cfg), controller, cfg)
    return trace, compute_metrics(trace, cfg.controller.sample_time, scenario)
