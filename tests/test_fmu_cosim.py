"""The closed bench loop co-simulated on FMI 3 FMUs (an fmpy FMU3Slave master in the
schedule's order) reproduces `dynogen sil`'s DLC trace bit for bit."""
from __future__ import annotations

import numpy as np
import pytest

import fmpy  # noqa: F401  (a missing fmpy must fail the module, not skip it)

from dynogen import registry
from dynogen.config import load_config
from dynogen.fmu import build_fmu
from dynogen.fmu.cosim import cosimulate
from dynogen.scenarios import simulate as sim
from dynogen.scenarios.definitions import build_scenario
from dynogen.sil.loop import run_sil

CFG = load_config()
PLANT = ("vcu", "drive-motor", "dvrrt", "bench", "supervisor")
DURATION = 1.0


@pytest.fixture(scope="module")
def plant_fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("cosim")
    return {m: build_fmu(registry.get(m), CFG, "f64", "3", out / f"{m}.fmu").path for m in PLANT}


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_dlc_window_bit_for_bit_with_sil(plant_fmus, tmp_path, precision):
    ctrl = build_fmu(registry.get("snpi-rbf"), CFG, precision, "3", tmp_path / "ctrl.fmu").path
    scenario = build_scenario("dlc", CFG)
    got = cosimulate(scenario, "snpi-rbf", CFG, dict(plant_fmus, **{"snpi-rbf": ctrl}),
                     DURATION, precision)
    ref, _facts = run_sil(scenario, "snpi-rbf", CFG, precision, duration=DURATION)
    assert got.n == ref.n == 2000
    bad = [c for c in sim.COLUMNS
           if not np.array_equal(got[c].view(np.uint64), ref[c].view(np.uint64))]
    assert bad == []
    assert np.ptp(got["T_cmd_l"]) > 0.0 and np.ptp(got["vx"]) > 0.0     # the loop runs
