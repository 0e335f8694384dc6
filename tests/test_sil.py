"""`dynogen sil`: the whole loop as one C executable, bit for bit the simulate trace (f64)."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from dynogen.cli import main
from dynogen.config import load_config
from dynogen.controller import ControllerRunner
from dynogen import registry
from dynogen.scenarios import simulate as sim
from dynogen.scenarios.definitions import build_scenario
from dynogen.sil import harness
from dynogen.sil.loop import instance_params, run_sil
from dynogen.sil.run import write_csv

CFG = load_config()


def _bits(a):
    return np.ascontiguousarray(a, dtype=np.float64).view(np.uint64)


@pytest.mark.parametrize("controller", ["snpi-rbf", "pi"])
def test_dlc_window_bit_for_bit(controller):
    scenario = build_scenario("dlc", CFG)
    got, facts = run_sil(scenario, controller, CFG, duration=2.0)
    ref = sim.simulate(scenario, CFG, lambda side: ControllerRunner(controller, CFG), duration=2.0)
    assert got.n == ref.n == 4000
    bad = [c for c in sim.COLUMNS if not np.array_equal(_bits(got[c]), _bits(ref[c]))]
    assert bad == []
    assert facts["steps"] == 4000 and facts["simulated_s"] == pytest.approx(2.0)
    assert facts["realtime_factor"] > 0.0
    assert facts["passes"] == 1 and facts["passes_identical"] is True


def test_passes_run_the_scenario_again_with_the_same_bits():
    """passes: the scenario run three times from the reset, every run the same bits; the
    fastest run's loop time reported, the first's kept."""
    scenario = build_scenario("dlc", CFG)
    once, _ = run_sil(scenario, "snpi-rbf", CFG, duration=1.0)
    trace, facts = run_sil(scenario, "snpi-rbf", CFG, duration=1.0, passes=3)
    assert facts["passes"] == 3 and facts["passes_identical"] is True
    assert 0.0 < facts["loop_wall_s"] <= facts["loop_wall_s_first_pass"]
    assert all(np.array_equal(_bits(trace[c]), _bits(once[c])) for c in sim.COLUMNS)


class _Inst:
    def __init__(self, name, model, precision="f64"):
        self.name, self.model, self.precision = name, model, precision


def test_pairs_only_where_the_schedule_allows():
    """A later instance joins an earlier one of its model only when all it reads of the
    sample is stepped before the earlier one."""
    m, other = object(), object()
    a, x, b = _Inst("a", m), _Inst("x", other), _Inst("b", m)
    # b reads x, which runs between a and b: no pair
    assert [u.label for u in harness.pair_units([a, x, b], {"a": set(), "x": set(), "b": {"x"}})] \
        == ["a", "x", "b"]
    # b reads only what runs before a: paired at a's place
    w = _Inst("w", other)
    units = harness.pair_units([w, a, x, b], {"w": set(), "a": {"w"}, "x": {"a"}, "b": {"w"}})
    assert [u.label for u in units] == ["w", "a+b", "x"]
    # reading the partner itself, or another precision, is never paired
    assert len(harness.pair_units([a, b], {"a": set(), "b": {"a"}})) == 2
    assert len(harness.pair_units([a, _Inst("b", m, "f32")], {"a": set(), "b": set()})) == 2
    # a pair moves its second instance up: what reads it may pair behind it
    c, d = _Inst("c", other), _Inst("d", other)
    units = harness.pair_units([a, c, b, d], {"a": set(), "c": {"a"}, "b": set(), "d": {"b"}})
    assert [u.label for u in units] == ["a+b", "c+d"]


@pytest.mark.parametrize("precision", ["f64", "f32"])
def test_pairs_give_the_bits_of_single_steps(precision):
    """The sides stepped as pairs (vector lanes) and one by one: the same trace, bit for
    bit (split-mu: the sides see different adhesion, so the lanes differ)."""
    scenario = build_scenario("split-mu", CFG)
    paired, facts = run_sil(scenario, "snpi-rbf", CFG, precision=precision, duration=6.0)
    single, alone = run_sil(scenario, "snpi-rbf", CFG, precision=precision, duration=6.0,
                            pairs=False)
    assert facts["pairs"] and not alone["pairs"]
    assert [c for c in sim.COLUMNS if not np.array_equal(_bits(paired[c]), _bits(single[c]))] == []
    assert not np.array_equal(paired["omega_dyno_l"], paired["omega_dyno_r"])


def test_a_run_shorter_than_the_start_up_transient_has_metrics(tmp_path):
    """The metrics leave out the first 0.5 s; a run no longer than that counts every sample."""
    out = tmp_path / "short"
    assert main(["sil", "--scenario", "dlc", "--duration", "0.3", "--no-plots", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["speed_error_max_pct"] >= 0.0 and math.isfinite(m["load_error_rms_nm"])


def test_the_executables_csv_has_the_bytes_of_write_trace_csv(tmp_path):
    """`sil csv` (the executable's writer of trace.csv) against numpy's savetxt with
    Python's "%.9g", on every kind of value: NaNs of both signs and payloads, infinities,
    signed zeros, subnormals, the extremes, and random values over 600 decades."""
    _trace, facts = run_sil(build_scenario("dlc", CFG), "snpi-rbf", CFG, duration=0.01)
    special = [np.nan, -np.nan, np.frombuffer(bytes.fromhex("0100000000f8ff7f"), "<f8")[0],
               np.inf, -np.inf, 0.0, -0.0, 5e-324, -1e-310, 2.2250738585072014e-308,
               1.7976931348623157e308, 1.0 / 3.0, 123456789.123, 1e-05, 1e16, 0.1, 100.0,
               999999999.5, 9.9999999995e-5]
    rng = np.random.default_rng(3)
    n = 2000
    values = np.concatenate([np.array(special), rng.normal(size=n - len(special))
                             * 10.0 ** rng.integers(-300, 300, n - len(special))])
    trace = sim.Trace({c: np.roll(values, k) for k, c in enumerate(sim.COLUMNS)})
    write_csv(Path(facts["executable"]), trace, tmp_path / "c.csv")
    sim.write_trace_csv(trace, tmp_path / "py.csv")
    assert (tmp_path / "c.csv").read_bytes() == (tmp_path / "py.csv").read_bytes()


def test_second_build_is_reused():
    scenario = build_scenario("dlc", CFG)
    run_sil(scenario, "snpi-rbf", CFG, duration=0.01)
    _trace, facts = run_sil(scenario, "snpi-rbf", CFG, duration=0.01)
    assert facts["build_reused"] is True


def test_the_harness_follows_the_schedule():
    ctrl = registry.get("snpi-rbf")
    params = instance_params(ctrl, CFG, build_scenario("dlc", CFG))
    plan = harness.plan(ctrl, "f64", params, pairs=False)
    assert [i.name for i in plan.instances] == [name for name, _m, _w in sim.SCHEDULE]
    assert [c for c, _e in plan.columns] == list(sim.COLUMNS)
    text = plan.c_text()
    order = [text.index(f"    step_{name}();") for name, _m, _w in sim.SCHEDULE]
    assert order == sorted(order)
    paired = harness.plan(ctrl, "f64", params)
    assert [u.label for u in paired.units if u.pair] == ["dm_l+dm_r", "ctrl_l+ctrl_r",
                                                          "sup_l+sup_r", "bench_l+bench_r"]
    assert sorted(i.name for u in paired.units for i in u.instances) == sorted(
        name for name, _m, _w in sim.SCHEDULE)
    f32 = harness.plan(ctrl, "f32", instance_params(ctrl, CFG, build_scenario("dlc", CFG)))
    ctrl_l = next(i for i in f32.instances if i.name == "ctrl_l")
    assert all(expr.startswith("(float32_t)") for _f, expr in ctrl_l.inputs)


def test_command_writes_simulate_outputs_and_timing(tmp_path):
    out = tmp_path / "run"
    assert main(["sil", "--scenario", "split-mu", "--controller", "smc", "--duration", "0.5",
                 "--no-plots", "--out", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    assert names == ["metrics.json", "sil.json", "trace.csv"]
    facts = json.loads((out / "sil.json").read_text())
    assert facts["steps"] == 1000 and facts["realtime_factor"] > 0.0
    assert facts["loop_wall_s"] > 0.0
    assert facts["passes"] == 10 and facts["passes_identical"] is True   # the fastest of 10
    assert "executable" not in facts                                       # no build path
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["scenario"] == "split-mu" and metrics["controller"] == "smc"
    header = (out / "trace.csv").read_text().splitlines()[0]
    assert header == ",".join(sim.COLUMNS)


def test_f32_controller_runs(tmp_path):
    scenario = build_scenario("dlc", CFG)
    trace, facts = run_sil(scenario, "snpi-rbf", CFG, precision="f32", duration=1.0)
    assert facts["precision"] == "f32"
    assert all(np.isfinite(trace[c]).all() for c in sim.COLUMNS)
    ref = sim.simulate(scenario, CFG, lambda side: ControllerRunner("snpi-rbf", CFG), duration=1.0)
    # the f32 controller drives the same plant: close to, not equal to, the f64 run
    assert np.max(np.abs(trace["omega_dm_l"] - ref["omega_dm_l"])) < 0.05 * np.max(ref["omega_ref_l"])


def test_realtime_counters_are_sane(tmp_path):
    out = tmp_path / "rt"
    assert main(["sil", "--scenario", "dlc", "--duration", "0.6", "--realtime", "--no-plots",
                 "--out", str(out)]) == 0
    rt = json.loads((out / "sil.json").read_text())["realtime"]
    assert rt["period_ns"] == 500000
    assert 0 < rt["step_ns_p99"] <= rt["step_ns_max"]
    assert 0 <= rt["overruns"] <= 1200
    assert rt["jitter_ns"] >= 0 and math.isfinite(rt["step_ns_mean"])


@pytest.mark.parametrize("argv", [
    ["sil", "--scenario", "dlc", "--controller", "nope", "--out", "x"],
    ["sil", "--scenario", "nope", "--out", "x"],
    ["sil", "--scenario", "dlc", "--duration", "-1", "--out", "x"],
])
def test_bad_arguments_exit_2(argv, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as exc:
        code = main(argv)
        raise SystemExit(code)
    assert exc.value.code == 2
    assert not (tmp_path / "x").exists()


def test_figure_envelope_keeps_every_extreme():
    from dynogen.commands.sil import envelope
    rng = np.random.default_rng(1)
    rows = rng.normal(size=(20000, 6))
    rows[123, 4] = np.nan
    env = envelope(rows, bins=500)
    assert env.shape[0] < rows.shape[0] and np.isnan(env[:, 4]).any()
    assert (env[0] == rows[0]).all() and (env[-1] == rows[-1]).all()
    for j in range(rows.shape[1]):
        assert np.nanmax(env[:, j]) == np.nanmax(rows[:, j])
        assert np.nanmin(env[:, j]) == np.nanmin(rows[:, j])
    short = rows[:1000]
    assert envelope(short, bins=500) is short


def test_build_failure_exits_1(tmp_path, monkeypatch, capsys):
    import dynogen.sil.build as sil_build
    monkeypatch.setattr(sil_build, "SPEED_FLAGS", ("-fno-such-option-for-the-test",))
    out = tmp_path / "fail"
    assert main(["sil", "--scenario", "dlc", "--duration", "1", "--no-plots",
                 "--out", str(out)]) == 1
    assert "build failed" in capsys.readouterr().err
    assert not out.exists()


def test_full_dlc_bit_for_bit():
    """The whole DLC (60 000 samples): the C loop the scenario tests use (conftest.py)
    equals the Python reference run in every column of every row."""
    scenario = build_scenario("dlc", CFG)
    got, _ = run_sil(scenario, "snpi-rbf", CFG)
    ref = sim.simulate(scenario, CFG, lambda side: ControllerRunner("snpi-rbf", CFG))
    assert got.n == ref.n == int(round(scenario.duration / CFG.controller.sample_time))
    bad = [c for c in sim.COLUMNS if not np.array_equal(_bits(got[c]), _bits(ref[c]))]
    assert bad == []
