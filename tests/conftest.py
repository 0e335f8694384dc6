"""Shared fixtures: closed-loop scenario runs, cached per test process.

The full scenarios run as the generated C loop (`dynogen.sil`), which equals the Python
reference run bit for bit in f64: tests/test_sil.py checks every column of a full DLC
and windows of the others against `simulate`, and `dynogen verify` the three scenarios
at full length. The scenario tests then check the paper's targets on exactly the Python
reference's figures in seconds instead of minutes.
"""
from __future__ import annotations

import functools
import os

import pytest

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


@pytest.fixture(scope="session", autouse=True)
def firmware_images_out_of_the_tree(tmp_path_factory):
    """Firmware images of the session are built in a temporary folder
    (DYNOGEN_FIRMWARE_BUILD_DIR, `verify.pil.firmware_build_root`): a test run leaves no
    ELF in firmware_stub/build for a later tool to pick up by mistake."""
    old = os.environ.get("DYNOGEN_FIRMWARE_BUILD_DIR")
    os.environ["DYNOGEN_FIRMWARE_BUILD_DIR"] = str(tmp_path_factory.mktemp("firmware-build"))
    yield
    if old is None:
        os.environ.pop("DYNOGEN_FIRMWARE_BUILD_DIR", None)
    else:
        os.environ["DYNOGEN_FIRMWARE_BUILD_DIR"] = old
