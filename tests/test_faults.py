"""The safety supervisor, the fault injectors and the fault campaign in the SIL loop."""
from __future__ import annotations

import json
import math
import struct
import subprocess
import sys

import numpy as np
import pytest

from dynogen.config import load_config
from dynogen.controller import ControllerRunner, supervisor as sv
from dynogen.faults import campaign, catalogue
from dynogen.plant import fault_injection as injector
from dynogen.model import params_in
from dynogen.ops import FLOAT64
from dynogen.scenarios import simulate as S
from dynogen.scenarios.definitions import build_scenario
from dynogen.sil.loop import run_sil

CFG = load_config()
TS = CFG.controller.sample_time


def _bits(x: float) -> bytes:
    return struct.pack("<d", x)


class Bench:
    """A healthy bench around the supervisor: the torque estimate follows the commands it
    sends through the torque loop's lag (computed here from the configuration)."""

    def __init__(self):
        self.p = params_in(sv.params_from_config(CFG), FLOAT64)
        self.s = sv.initial_state(self.p, FLOAT64)
        self.k = 0
        self.t_dyno = 0.0
        self.lag = math.exp(-TS / CFG.bench.dyno_torque_time_constant)

    def step(self, **changes) -> dict:
        self.k += 1
        u = {"omega_ref": 100.0, "ref_time": self.k * TS, "omega_meas": 100.0 + 0.1 * (self.k % 2),
             "ctrl_torque": 40.0, "ctrl_status": 0.0, "t_dyno": self.t_dyno, "t_shaft": 0.0,
             "t_dm": 20.0, "enable": 1.0, "periods": 1.0, "reset": 0.0}
        u.update(changes)
        self.s, out = sv.step(self.s, u, self.p, FLOAT64)
        sent = out["torque_cmd"]
        self.t_dyno = sent + (self.t_dyno - sent) * self.lag
        return out


def test_a_healthy_bench_passes_the_command_unchanged_and_never_trips():
    bench = Bench()
    for k in range(400):
        cmd = 40.0 * math.sin(k / 30.0)
        out = bench.step(ctrl_torque=cmd)
        assert _bits(out["torque_cmd"]) == _bits(cmd) and out["status"] == 0.0 and out["tripped"] == 0.0


def test_a_trip_latches_ramps_to_zero_within_ramp_time_and_releases_only_on_a_healthy_reset():
    bench = Bench()
    for _ in range(50):
        bench.step(ctrl_torque=150.0)
    out = bench.step(ctrl_torque=150.0, omega_meas=math.nan)             # encoder dropout
    assert int(out["status"]) & 2 and out["tripped"] == 1.0              # ENCODER
    ramp = [out["torque_cmd"]]
    while bench.k < 200:
        out = bench.step(ctrl_torque=150.0)                              # the controller insists
        ramp.append(out["torque_cmd"])
    # from the limit to zero in ramp_time, monotonic, then free-wheeling
    first_zero = ramp.index(0.0)
    assert first_zero * TS <= CFG.supervisor.ramp_time + 1e-12
    assert all(a >= b for a, b in zip(ramp, ramp[1:])) and out["safe"] == 1.0
    assert int(out["status"]) & 2, "the fault stays latched with healthy inputs and no reset"
    out = bench.step(reset=1.0, omega_meas=math.nan)                    # a fault present: refused
    assert out["tripped"] == 1.0 and out["torque_cmd"] == 0.0
    out = bench.step(reset=1.0)
    assert out["status"] == 0.0 and out["tripped"] == 0.0 and out["torque_cmd"] == 40.0


@pytest.mark.parametrize("change,bit", [
    ({"omega_meas": CFG.supervisor.overspeed_limit + 1.0}, "OVERSPEED"),
    ({"t_shaft": CFG.supervisor.shaft_torque_trip + 1.0}, "SHAFT_OVERLOAD"),
    ({"ctrl_torque": math.inf}, "CONTROLLER"),
    ({"periods": 2.0}, "LOST_SAMPLE"),
    ({"periods": CFG.supervisor.lost_periods_max + 1.0}, "TIMING"),
    ({"t_dm": 20.0 + CFG.supervisor.dut_torque_step_max + 1.0}, "DUT_TORQUE_STEP"),
])
def test_each_immediate_check_sets_its_bit(change, bit):
    bench = Bench()
    for _ in range(20):
        bench.step()
    out = bench.step(**change)
    assert bit in campaign.names_of(int(out["status"]))
    assert (out["tripped"] == 1.0) == (bit in campaign.TRIPS)


def test_timed_checks_wait_their_configured_time():
    bench = Bench()
    for _ in range(20):
        bench.step()
    stale_time = bench.k * TS
    n = int(round(CFG.supervisor.reference_timeout / TS))
    for i in range(n):                                     # tolerated for reference_timeout
        assert bench.step(ref_time=stale_time)["status"] == 0.0, i
    assert campaign.names_of(int(bench.step(ref_time=stale_time)["status"])) == ["REFERENCE"]


def test_the_injectors_pass_every_value_through_outside_their_window():
    model = injector.LINK
    p = params_in(injector.no_fault(injector.channels(model)), FLOAT64)
    p.update(k_start=5.0, k_end=6.0, omega_meas_replace=1.0, omega_meas_value=math.nan)
    s = model.initial_state(p, FLOAT64)
    values = [-0.0, 0.0, math.inf, -math.inf, math.nan, 5e-324, -1.5e308, 123.456]
    for k in range(10):
        x = values[k % len(values)]
        s, out = model.step(s, {ch: x for ch in injector.channels(model)}, p, FLOAT64)
        for ch in injector.channels(model):
            if ch == "omega_meas" and k == 5:
                assert math.isnan(out[ch])
            else:
                assert _bits(out[ch]) == _bits(x), (k, ch)


def test_the_noise_is_park_miller_in_integers():
    model = injector.DYNO
    p = params_in(injector.no_fault(injector.channels(model)), FLOAT64)
    p.update(seed=12345.0)
    s = model.initial_state(p, FLOAT64)
    state = 12345
    for _ in range(5000):
        s, _out = model.step(s, {"torque_cmd": 0.0}, p, FLOAT64)
        state = state * 16807 % (2 ** 31 - 1)
        assert s["lcg"] == float(state)


def test_the_everyday_schedule_is_the_full_one_without_injectors():
    kept = [inst for inst, model, _w in S.FAULT_SCHEDULE if model not in injector.MODELS]
    assert [inst for inst, _m, _w in S.SCHEDULE] == kept
    for inst, _m, wiring in S.SCHEDULE:
        for src in wiring.values():
            assert not (isinstance(src, str) and src.split(".")[0] in {"dut_l", "link_l", "dyno_l"})


def test_a_fault_run_in_sil_equals_the_python_loop_bit_for_bit():
    """Encoder noise, then a trip and the ramp: the full schedule in C and in Python."""
    sc = build_scenario("dlc", CFG)
    k0 = 300
    overrides = catalogue.by_key("encoder-noise").inject(CFG, k0, TS)
    ref = S.simulate(sc, CFG, lambda side: ControllerRunner("snpi-rbf", CFG), duration=0.3,
                     schedule=S.FAULT_SCHEDULE, params=overrides)
    got, _facts = run_sil(sc, "snpi-rbf", CFG, duration=0.3, schedule=S.FAULT_SCHEDULE,
                          params=overrides)
    assert ref["fault_l"][k0 - 1] == 0.0 and ref["fault_l"][-1] != 0.0 and ref["safe_l"][-1] == 1.0
    for col in S.COLUMNS:
        assert ref[col].tobytes() == got[col].tobytes(), col


def test_the_campaign_cli_on_the_dlc(tmp_path):
    out = tmp_path / "f"
    proc = subprocess.run([sys.executable, "-m", "dynogen", "faults", "--scenario", "dlc",
                           "--out", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads((out / "faults.json").read_text())
    n = len(catalogue.FAULTS) * len(catalogue.TIMES["dlc"])
    assert len(result["cases"]) == n and result["summary"]["passed"] == n
    for case in result["cases"]:
        assert case["detected"] is True and case["latency_s"] <= case["latency_max_s"] + 1e-12
        assert case["peak_shaft_torque"] <= CFG.supervisor.shaft_torque_rating
        assert set(case["expected"]) & set(case["bits"]), case["fault"]
    assert result["nominal"]["dlc"]["bits"] == []
    assert all(r["bits"] == [] for r in result["tolerated"])
    assert "| encoder dropout" in (out / "faults.md").read_text()


def test_a_missed_criterion_is_reported():
    """The judge fails a case: with the supervisor's encoder step limit far above the
    glitch, the glitch goes undetected."""
    from dynogen.config import load_config as load
    cfg = load(None, ["supervisor.encoder_step_max=1e6"])
    prep = campaign.prepare("dlc", __import__("dynogen.registry", fromlist=["get"]).get("snpi-rbf"),
                            "f64", cfg)
    k0 = int(round(3.0 / TS))
    fault = catalogue.by_key("encoder-glitch")
    trace = campaign.run_case(prep, fault.inject(cfg, k0, TS), 3.0, cfg)
    fig = campaign.measure(trace, fault, k0, cfg)
    passed, missed = campaign.judge(fig, fault, cfg)
    assert not passed and fig["detected"] is False and "not detected" in missed[0]
    assert np.all(trace["fault_l"] == 0.0)


def test_the_supervisor_on_the_m4f_detects_as_the_loop_does(tmp_path):
    """PIL subset: the loop's supervisor inputs through the f32 supervisor on the
    Cortex-M4F, bit for bit against the Python reference, the same detection latencies."""
    from dynogen.faults import pil
    res = pil.run_subset(CFG, tmp_path, faults=("encoder-nan", "dyno-torque-loss", "lost-samples"),
                         targets=(("cortex-m4f", "f32"),))
    m4f = res["targets"]["cortex-m4f"]
    assert m4f["equivalent"] and m4f["same_results"], m4f
    assert all(c["latency_s"] is not None for c in m4f["cases"])
