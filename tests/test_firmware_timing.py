"""Firmware timing faults and the supervisor under QEMU: the SysTick control loop's
overrun detection and safe state, the fault record kept across a reset, and the safety
supervisor stepped after the speed controller in the control interrupt.

QEMU models no cycle timing: with `-icount shift=S` every instruction takes 2**S ns of
virtual time, and the SysTick counts the 25 MHz processor clock in that time. The
figures' runs use shift=0 (1 ns per instruction: a 500 us control period is 500,000
instructions, no step can overrun it). These tests run shift=5, 32 ns per instruction,
about one instruction per 25 MHz clock cycle (40 ns), the rate of a Cortex-M4 running
straight-line code: the period is then about 15,600 instructions, and a step slowed by
a busy loop (the PIL build's SLOW_LOOPS) outlasts it. The timing is an approximation
(no pipeline, no wait states, no cache), the detection logic is exact.

Every test runs (a missing tool is a failure, not a skip)."""
from __future__ import annotations

import dataclasses
import functools
import os
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

from dynogen import registry
from dynogen.config import load_config
from dynogen.verify.pil import (TARGETS, build_image, default_c_dirs, read_firmware_results,
                                run_qemu, symbols)
from dynogen.verify.reference import run_reference
from dynogen.verify.vectors import VectorSet, real_dtype, write_vectors

GEN_DIR = Path(os.environ.get("DYNOGEN_FW_GEN_DIR") or default_c_dirs()[1])
CFG = load_config()
MODEL = registry.get(registry.DEFAULT)
SUPERVISOR = registry.get("supervisor")
#: instructions take 2**5 ns (see the module docstring)
SHIFT = 5
NS_PER_INSTRUCTION = 2 ** SHIFT
SYSCLK_HZ = 25_000_000
PERIOD_S = CFG.controller.sample_time
PERIOD_COUNTS = round(PERIOD_S * SYSCLK_HZ)
#: busy-loop iterations: each is a handful of instructions (a store, an add, a compare,
#: a branch), so these make the tick about 1.5 periods and about 0.6 of a period long at
#: SHIFT (the under-period build's measured response time is checked below)
LOOPS_OVER = 6000
LOOPS_UNDER = 2000
#: the first slowed tick of the trip runs
SLOW_FROM = 20
STEPS = 200
NO_TICK = 0xFFFFFFFF
FAULT_OVERRUN = 1
FAULT_RESET = 2


#: the encoder glitch of the supervisor's trip run: one sample off by this (rad/s) at
#: this step, an implausible speed step (beyond supervisor.encoder_step_max)
GLITCH_STEP = 100
GLITCH = 40.0


@functools.lru_cache(maxsize=None)
def vectors(glitch: bool = False) -> VectorSet:
    """One sequence with the controller enabled and a speed error, so that the reference
    commands a torque at every step (a zero command after a trip is then the safe
    state, not the controller's output); with `glitch`, one encoder sample jumps."""
    names = tuple(s.name for s in MODEL.inputs)
    k = np.arange(STEPS)
    values = {"omega_ref": 100.0 + 0.05 * k, "domega_ref": np.full(STEPS, 100.0),
              "omega_meas": 95.0 + 0.04 * k, "fx_max": np.full(STEPS, 2000.0),
              "enable": np.ones(STEPS)}
    if glitch:
        values["omega_meas"][GLITCH_STEP] += GLITCH
    assert set(names) == set(values), names
    data = np.column_stack([values[n] for n in names])
    return VectorSet(names, data, [("enabled, speed error", STEPS)], None)


@functools.lru_cache(maxsize=None)
def reference(precision: str, glitch: bool = False):
    return run_reference(MODEL, vectors(glitch), precision, params=MODEL.params_from_config(CFG))


def read_dyno(path: Path) -> dict:
    """The PIL image's dyno.dgd (firmware_stub/pil/dyno_record.h): per step the
    supervisor's inputs and outputs, the torque sent to the dyno, the loop's fault code."""
    raw = path.read_bytes()
    assert raw[:8] == b"DYNGDYN\0", "not a dyno record file"
    version, real_bytes, n_in, n_out, n = np.frombuffer(raw, "<u4", 5, 8)
    assert version == 1
    real = real_dtype("f32" if real_bytes == 4 else "f64")
    fields = [("sup_in", real, (int(n_in),))] if n_in else []
    fields += [("sup_out", real, (int(n_out),))] if n_out else []
    fields += [("sup_status", "<u4"), ("torque", real), ("fault_code", "<u4")]
    rec = np.frombuffer(raw, np.dtype(fields), int(n), 28)
    assert len(raw) == 28 + rec.nbytes
    return {name: rec[name] for name in rec.dtype.names}


@pytest.fixture(scope="module")
def builds(tmp_path_factory) -> Path:
    """One build folder for the module: an image built once serves every test of its
    configuration (make rebuilds what a changed configuration touches)."""
    return tmp_path_factory.mktemp("fw-timing-build")


def pil_run(tmp: Path, builds: Path, target: str, precision: str, slow=None, cfg=CFG,
            glitch=False):
    """Build the PIL image (slowed if `slow`), play the vectors at SHIFT; the results and
    the dyno record."""
    build = build_image(target, precision, "pil", builds, gen_dir=GEN_DIR, model=MODEL,
                        cfg=cfg, slow=slow)
    run_dir = tmp / "run"
    run_dir.mkdir()
    write_vectors(run_dir / "vectors.dgv", vectors(glitch), precision)
    run = run_qemu(TARGETS[target].machine, build.elf, run_dir, timeout=60, icount_shift=SHIFT)
    assert not run.timed_out and run.returncode == 0, run.console
    res = read_firmware_results(run_dir / "results.dgr", MODEL, MODEL.params_from_config(cfg))
    assert res.n_steps == STEPS and res.metrics["ticks"] == STEPS
    assert res.metrics["overrun_trip_count"] == cfg.controller.overrun_trip_count
    m = res.metrics
    # the figures (pytest -s shows them)
    print(f"\n{target} {precision} slow={slow} N={m['overrun_trip_count']}: {m['ticks']} ticks, "
          f"{m['overruns']} overruns (longest run {m['overrun_run_max']}), fault code "
          f"{m['fault_code']}, trip tick {m['trip_tick'] if m['trip_tick'] != NO_TICK else '-'}, "
          f"longest on-time tick {m['response_max_counts']} counts = "
          f"{m['response_max_counts'] / SYSCLK_HZ * 1e6:.1f} us of {PERIOD_S * 1e6:.0f} us "
          f"(QEMU {run.seconds:.2f} s)")
    return res, read_dyno(run_dir / "dyno.dgd")


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("target,precision", [("cortex-m4f", "f32"), ("cortex-m7", "f64")])
def test_normal_build_has_no_overrun(tmp_path, builds, target, precision):
    """The unslowed step keeps its period: no overrun, no fault, every output and state
    element the reference's; the longest tick (controller and supervisor) is a small
    part of the period; the healthy supervisor passes the controller's torque on."""
    res, dyno = pil_run(tmp_path, builds, target, precision)
    m = res.metrics
    assert m["overruns"] == 0 and m["overrun_run_max"] == 0
    assert m["fault_code"] == 0 and m["trip_tick"] == NO_TICK
    # the longest tick, from the SysTick expiry to the outputs: about 1000 instructions
    # (step, tick, exception entry) at 32 ns, i.e. 30-60 us of the 500 us period
    assert 0.02 * PERIOD_COUNTS < m["response_max_counts"] < 0.2 * PERIOD_COUNTS, m
    ref = reference(precision)
    for (name, got), (_, want) in zip(res.signals(), ref.signals()):
        assert same_bits(got, want), name
    assert same_bits(dyno["torque"], ref.outputs["torque_cmd"])
    assert np.all(dyno["sup_status"] == 0) and np.all(dyno["fault_code"] == 0)


def test_step_slowed_within_its_period_is_no_overrun(tmp_path, builds):
    """A tick made about 0.6 periods long by the busy loop is late but keeps its period:
    the detector does not count it (the measured response time shows it is slowed)."""
    res, dyno = pil_run(tmp_path, builds, "cortex-m4f", "f32", slow=(LOOPS_UNDER, 0, 0))
    m = res.metrics
    assert 0.4 * PERIOD_COUNTS < m["response_max_counts"] < 0.9 * PERIOD_COUNTS, m
    assert m["overruns"] == 0 and m["fault_code"] == 0 and m["trip_tick"] == NO_TICK
    assert same_bits(dyno["torque"], reference("f32").outputs["torque_cmd"])


@pytest.mark.parametrize("trip", [CFG.controller.overrun_trip_count, 5])
def test_slowed_step_trips_after_n_consecutive_overruns(tmp_path, builds, trip):
    """From tick SLOW_FROM on every tick is about 1.5 periods long. Each counts as an
    overrun; the trip-th in a row latches the safe state: fault code set, the torque
    sent to the dyno zero from that tick on, though the controller and the supervisor
    still command one (the loop's safe state takes precedence; the controller's
    outputs and state stay the reference's). N is the configuration's (and a changed
    configuration's: the firmware takes it from the configuration it is built with)."""
    cfg = CFG
    if trip != CFG.controller.overrun_trip_count:
        cfg = dataclasses.replace(CFG, controller=dataclasses.replace(
            CFG.controller, overrun_trip_count=trip))
    res, dyno = pil_run(tmp_path, builds, "cortex-m4f", "f32", slow=(LOOPS_OVER, SLOW_FROM, 0),
                        cfg=cfg)
    m = res.metrics
    assert m["overruns"] == STEPS - SLOW_FROM
    assert m["overrun_run_max"] == STEPS - SLOW_FROM
    assert m["fault_code"] == FAULT_OVERRUN
    first_safe = SLOW_FROM + trip - 1
    assert m["trip_tick"] == first_safe
    ref = reference("f32")
    ref_t, got_t = ref.outputs["torque_cmd"], dyno["torque"]
    assert np.all(ref_t != 0.0)                       # the controller commands a torque
    assert same_bits(got_t[:first_safe], ref_t[:first_safe])   # overruns before N: counted only
    assert np.all(got_t[first_safe:] == 0.0)          # safe state, latched to the end
    assert np.all(dyno["fault_code"][:first_safe] == 0)
    assert np.all(dyno["fault_code"][first_safe:] == FAULT_OVERRUN)
    # the supervisor passed the controller's torque on up to the loop's trip; it reads
    # each overrun's successor as a lost sample (periods 2: a warning), and the dyno not
    # following its command (the loop sends zero) as a tracking fault later
    sup_torque = dyno["sup_out"][:, _sup_out_index("torque_cmd")]
    assert same_bits(sup_torque[:first_safe + 1], ref_t[:first_safe + 1])
    lost = 1024                                       # DYNOGEN_SUP_FAULT_LOST_SAMPLE
    assert np.all(dyno["sup_status"][:SLOW_FROM + 1] == 0)
    assert np.all(dyno["sup_status"][SLOW_FROM + 1:] & lost)
    sref = _supervisor_reference(dyno, "f32")
    assert same_bits(dyno["sup_status"], sref.outputs["status"])
    assert same_bits(sup_torque, sref.outputs["torque_cmd"])
    for (name, got), (_, want) in zip(res.signals(), ref.signals()):
        assert same_bits(got, want), name


def test_runs_shorter_than_n_are_counted_but_do_not_trip(tmp_path, builds):
    """Runs of N-1 slowed ticks, each followed by one at full speed: every slowed tick is
    an overrun, none is the N-th in a row, so the torque is never cut."""
    n = CFG.controller.overrun_trip_count
    if n == 1:
        pytest.fail("overrun_trip_count = 1: every overrun trips, no run can be shorter")
    res, dyno = pil_run(tmp_path, builds, "cortex-m4f", "f32", slow=(LOOPS_OVER, 0, n - 1))
    m = res.metrics
    slowed = int(np.sum(np.arange(STEPS) % n < n - 1))
    assert m["overruns"] == slowed and m["overrun_run_max"] == n - 1
    assert m["fault_code"] == 0 and m["trip_tick"] == NO_TICK
    assert same_bits(dyno["torque"], reference("f32").outputs["torque_cmd"])


def _sup_out_index(name: str) -> int:
    reals = [s.name for s in SUPERVISOR.outputs if s.ctype == "real"]
    return reals.index(name)


def _supervisor_reference(dyno: dict, precision: str):
    """The Python supervisor over the inputs the firmware's supervisor got."""
    names = tuple(s.name for s in SUPERVISOR.inputs)
    assert dyno["sup_in"].shape[1] == len(names)
    v = VectorSet(names, dyno["sup_in"].astype(np.float64), [("firmware", len(dyno["torque"]))])
    return run_reference(SUPERVISOR, v, precision, params=SUPERVISOR.params_from_config(CFG))


@pytest.mark.parametrize("glitch", [False, True])
def test_the_control_interrupt_steps_the_supervisor(tmp_path, builds, glitch):
    """The supervisor runs after the controller in the SysTick interrupt, on the
    controller's inputs and outputs and a healthy bench's signals (bench_echo.c). Its
    outputs are the Python supervisor's bit for bit over the inputs it got, and its
    torque is what the dyno gets. Healthy: the controller's command passes unchanged.
    One implausible encoder sample: it trips (ENCODER), ramps the dyno torque to zero
    within supervisor.ramp_time and keeps it there, while the controller's own outputs
    stay the controller reference's."""
    res, dyno = pil_run(tmp_path, builds, "cortex-m4f", "f32", glitch=glitch)
    ref = reference("f32", glitch)
    for (name, got), (_, want) in zip(res.signals(), ref.signals()):
        assert same_bits(got, want), name
    sup_in = {s.name: dyno["sup_in"][:, i] for i, s in enumerate(SUPERVISOR.inputs)}
    assert same_bits(sup_in["ctrl_torque"], ref.outputs["torque_cmd"])
    assert np.array_equal(sup_in["ctrl_status"], ref.outputs["status"].astype(np.float32))
    assert same_bits(sup_in["omega_meas"], vectors(glitch).data[:, MODEL.inputs.index(
        next(s for s in MODEL.inputs if s.name == "omega_meas"))].astype(np.float32))
    assert np.all(np.diff(sup_in["ref_time"]) > 0)    # the healthy bench's timestamp advances
    sref = _supervisor_reference(dyno, "f32")
    assert same_bits(dyno["sup_out"][:, _sup_out_index("torque_cmd")], sref.outputs["torque_cmd"])
    assert same_bits(dyno["sup_status"], sref.outputs["status"])
    assert same_bits(dyno["torque"], sref.outputs["torque_cmd"])
    assert np.all(dyno["fault_code"] == 0)
    if not glitch:
        assert same_bits(dyno["torque"], ref.outputs["torque_cmd"])
        assert np.all(dyno["sup_status"] == 0)
        return
    encoder = 2                                       # DYNOGEN_SUP_FAULT_ENCODER
    assert np.all(dyno["sup_status"][:GLITCH_STEP] == 0)
    assert np.all(dyno["sup_status"][GLITCH_STEP:] & encoder)
    t = dyno["torque"]
    assert same_bits(t[:GLITCH_STEP], ref.outputs["torque_cmd"][:GLITCH_STEP])
    ramp = int(np.ceil(CFG.supervisor.ramp_time / CFG.controller.sample_time))
    assert np.all(t[GLITCH_STEP + ramp:] == 0.0) and ref.outputs["torque_cmd"][-1] != 0.0
    assert np.all(np.abs(t[GLITCH_STEP:]) <= abs(float(t[GLITCH_STEP - 1])))   # ramping down


_RECORD = re.compile(r"dynogen-fw: FAULT RECORD((?: \w+=0x[0-9a-f]{8})+) frame=([01])")
CFSR_PRECISERR = 1 << 9
CFSR_BFARVALID = 1 << 15
HFSR_FORCED = 1 << 30
XPSR_THUMB = 1 << 24


@pytest.mark.parametrize("target", ["cortex-m4f", "cortex-m7"])
def test_bus_fault_is_recorded_across_the_reset(tmp_path, builds, target):
    """The deliberate-fault build 3 loads from an address no device decodes, with the
    production fault reaction (record, zero torque, system reset). QEMU restarts the
    image keeping the RAM; the second boot finds the record in .noinit and reports it.
    The recorded frame and fault registers are checked against the image: the PC is a
    load instruction in main, BFAR is the address the link placed fw_test_unmapped at."""
    tgt = TARGETS[target]
    build = build_image(target, tgt.default_precision, "pil", builds, gen_dir=GEN_DIR,
                        model=MODEL, fault_test=3)
    run = run_qemu(tgt.machine, build.elf, tmp_path, timeout=30, reboot=True)
    assert not run.timed_out and run.returncode == 3, run.console      # PIL_EXIT_FAULT
    records = _RECORD.findall(run.console)
    assert len(records) == 1, run.console
    rec = {k: int(v, 16) for k, v in re.findall(r"(\w+)=(0x[0-9a-f]{8})", records[0][0])}
    assert records[0][1] == "1" and rec["count"] == 1 and rec["exc"] == 3     # HardFault
    syms = symbols(build.elf)
    assert rec["cfsr"] == CFSR_PRECISERR | CFSR_BFARVALID, hex(rec["cfsr"])   # precise data bus error
    assert rec["hfsr"] == HFSR_FORCED                 # escalated: BusFault is not enabled
    nm = subprocess.run(["arm-none-eabi-nm", str(build.elf)], capture_output=True, text=True,
                        check=True).stdout
    unmapped = re.search(r"^([0-9a-f]{8}) A fw_test_unmapped$", nm, re.M)
    assert unmapped, "the link placed no fw_test_unmapped"
    assert rec["bfar"] == int(unmapped.group(1), 16) != 0
    main_lo, main_size = syms["main"]
    assert main_lo <= rec["pc"] < main_lo + main_size, hex(rec["pc"])
    dis = subprocess.run(["arm-none-eabi-objdump", "-d", f"--start-address={rec['pc']:#x}",
                          f"--stop-address={rec['pc'] + 4:#x}", str(build.elf)],
                         capture_output=True, text=True, check=True).stdout
    insn = re.search(rf"^\s*{rec['pc']:x}:\s+(?:[0-9a-f]{{4}} ?){{1,2}}\s+(\S+)", dis, re.M)
    assert insn and insn.group(1).startswith("ldr"), dis
    assert rec["xpsr"] & XPSR_THUMB and rec["xpsr"] & 0x1FF == 0     # thread mode, Thumb
    assert rec["exc_return"] in (0xFFFFFFF9, 0xFFFFFFE9)   # thread mode on the main stack


def test_after_a_fault_reset_the_loop_starts_in_the_safe_state(tmp_path, builds):
    """Fault build 4: the first boot takes the bus fault (record, production reaction,
    system reset); the second finds the record, reports it and plays the vectors with
    the loop latched in its safe state from its first tick (fault code 2, as the
    production entry does after a fault reset): the dyno gets zero throughout, while the
    controller runs and its outputs stay the reference's."""
    build = build_image("cortex-m4f", "f32", "pil", builds, gen_dir=GEN_DIR, model=MODEL,
                        fault_test=4)
    write_vectors(tmp_path / "vectors.dgv", vectors(), "f32")
    run = run_qemu("mps2-an386", build.elf, tmp_path, timeout=60, icount_shift=SHIFT,
                   reboot=True)
    assert not run.timed_out and run.returncode == 0, run.console
    assert len(_RECORD.findall(run.console)) == 1, run.console
    res = read_firmware_results(tmp_path / "results.dgr", MODEL, MODEL.params_from_config(CFG))
    dyno = read_dyno(tmp_path / "dyno.dgd")
    m = res.metrics
    assert m["fault_code"] == FAULT_RESET and m["trip_tick"] == 0 and m["overruns"] == 0
    assert np.all(dyno["fault_code"] == FAULT_RESET) and np.all(dyno["torque"] == 0.0)
    ref = reference("f32")
    assert np.all(ref.outputs["torque_cmd"] != 0.0)
    for (name, got), (_, want) in zip(res.signals(), ref.signals()):
        assert same_bits(got, want), name
