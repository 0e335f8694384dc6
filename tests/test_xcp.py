"""Calibration and measurement of the running firmware over XCP, pyxcp as the master.

The XCP build of the default speed controller (`make -C firmware_stub image
VARIANT=xcp`) runs on QEMU's mps2-an386 (Cortex-M4F), its control loop on the
SysTick at ts fed from the model's vector set, UART0 on a loopback TCP socket
(`-serial tcp:...,server=on,wait=on,nodelay=on`). pyxcp's Master("sxi") gets a
pyserial socket:// object (its port setting takes no URLs). Every address comes from
the A2L the build writes next to the ELF. The test reads MEASUREMENTs while the loop
runs, writes a new kp_max with SET_MTA + DOWNLOAD, and records every control step
through a DAQ list on the control-step event: no step may be missing, and every
output of every step, before and after the write, must equal the Python reference
(f32, op by op) run with kp_max changed from the step the firmware first used it.
Sockets, loops and the emulator are bounded; QEMU is killed at the end in any case.
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import re
import shutil
import socket
import struct
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from dynogen import registry
from dynogen.a2l import xcp_slave
from dynogen.a2l.vector_table import DEFAULT_ROWS, table_rows
from dynogen.config import load_config

from test_a2l import a2l_objects, build_xcp

ROOT = Path(__file__).resolve().parents[1]
FW = ROOT / "firmware_stub"
MODEL = registry.get(registry.DEFAULT)
#: the calibration written while the loop runs: below kp_initial, so below every Kp the
#: tuning has reached, and the outputs change at once
KP_MAX_NEW = 4.0
#: DAQ before and after the write, seconds of control steps (together over 1 s); the
#: test waits for them, at most WAIT_S each
DAQ_BEFORE_S = 0.5
DAQ_AFTER_S = 0.7
WAIT_S = 10.0
SLAVE_OBJECTS = ("xcp.o", "uart_cmsdk.o", "xcp_hal.o", "xcp_main.o")


@pytest.fixture(scope="module")
def xcp_image(tmp_path_factory):
    for tool in ("qemu-system-arm", "arm-none-eabi-gcc"):
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} missing: apt-get install qemu-system-arm gcc-arm-none-eabi "
                        "libnewlib-arm-none-eabi (or make setup)")
    return build_xcp(tmp_path_factory.mktemp("xcp-build"))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def qemu_uart(elf: Path, timeout: float = 60.0):
    """QEMU running the image, UART0 on a TCP socket; yields a pyserial object on it.
    A watchdog kills the emulator after `timeout` seconds; it is killed on exit anyway."""
    import serial
    port = _free_port()
    proc = subprocess.Popen(
        ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none",
         "-no-reboot", "-serial", f"tcp:127.0.0.1:{port},server=on,wait=on,nodelay=on",
         "-kernel", str(elf)], stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    watchdog = threading.Timer(timeout, proc.kill)
    watchdog.start()
    link = None
    try:
        deadline = time.monotonic() + 10.0
        while link is None:
            try:
                link = serial.serial_for_url(f"socket://127.0.0.1:{port}", timeout=0.1)
            except serial.SerialException:
                if time.monotonic() > deadline or proc.poll() is not None:
                    raise RuntimeError("QEMU's UART socket did not open: "
                                       + proc.stdout.read1(4096).decode(errors="replace"))
                time.sleep(0.05)
        time.sleep(0.2)                   # the firmware boots once the socket is connected
        yield link
    finally:
        watchdog.cancel()
        proc.kill()
        proc.wait(timeout=10)
        if link is not None:
            link.close()


def _policy(measurements, rows):
    from pyxcp.daq_stim import DaqList, DaqOnlinePolicy

    class StepRecorder(DaqOnlinePolicy):
        """Keeps every DAQ sample (on-line policy of pyxcp, decoded by its C++ core)."""
        pid_off = False

        def initialize(self):
            pass

        def finalize(self):
            pass

        def on_daq_list(self, daq_list, timestamp0, timestamp1, payload):
            # pyxcp packs the entries its own way: the payload follows the list's headers
            names = [h[0] for h in self.daq_lists[daq_list].headers]
            by_name = dict(zip(names, payload))
            rows.append([by_name[m[0]] for m in measurements])

    daq = DaqList(name="control_step", event_num=xcp_slave.EVENT_NUMBER, stim=False,
                  enable_timestamps=False, measurements=measurements, priority=0, prescaler=1)
    return StepRecorder([daq], logger=logging.getLogger("test_xcp.daq"))


def f32_bits(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).astype(np.float32).view(np.uint32)


def reference(cfg, rows: np.ndarray, n_steps: int, switch_step: int | None):
    """Outputs (real outputs as float32 bits, status) of control steps 1..n_steps of the
    Python f32 reference fed from the table (row (k-1) mod len), kp_max changed from
    step `switch_step` on (None: never)."""
    from dynogen.controller import ControllerRunner
    from dynogen.ops import float_ops
    ops = float_ops("f32")
    changed = dataclasses.replace(cfg, controller=dataclasses.replace(cfg.controller,
                                                                      kp_max=KP_MAX_NEW))
    runner = ControllerRunner(MODEL, cfg, ops=ops)
    names = [s.name for s in MODEL.inputs]
    reals = [s.name for s in MODEL.outputs if s.ctype == "real"]
    out_reals, out_status = [], []
    for k in range(1, n_steps + 1):
        if k == switch_step:
            state = runner.state
            runner = ControllerRunner(MODEL, changed, ops=ops)
            runner.state = state
        row = rows[(k - 1) % len(rows)]
        out = runner.step(**{n: row[i] for i, n in enumerate(names)})
        out_reals.append([out[n] for n in reals])
        out_status.append(int(out["status"]))
    return f32_bits(out_reals), np.asarray(out_status, dtype=np.uint32)


def test_calibrate_and_measure_the_running_firmware(xcp_image, capsys):
    from pyxcp.config import create_application_from_config
    from pyxcp.master import Master

    elf, a2l = xcp_image
    text = a2l.read_text()
    obj = a2l_objects(text)
    addr = {name: o["address"] for name, o in obj.items()}
    cfg = load_config()
    reals = [s.name for s in MODEL.outputs if s.ctype == "real"]
    inputs = [s.name for s in MODEL.inputs]
    measurements = ([("steps", addr["steps"], 0, "U32")]
                    + [(f"outputs.{n}", addr[f"outputs.{n}"], 0, "F32") for n in reals]
                    + [("outputs.status", addr["outputs.status"], 0, "U32"),
                       ("params.kp_max", addr["params.kp_max"], 0, "F32")]
                    + [(f"inputs.{n}", addr[f"inputs.{n}"], 0, "F32") for n in inputs])
    assert all(o["datatype"] in ("FLOAT32_IEEE", "ULONG", "RL_FLOAT32_IEEE") for o in obj.values())
    lo, hi = obj["params.kp_max"]["lower"], obj["params.kp_max"]["upper"]
    assert lo <= KP_MAX_NEW <= hi, "the calibration lies outside the A2L's limits"

    def u32(data: bytes) -> int:
        return struct.unpack("<I", data)[0]

    def f32(data: bytes) -> float:
        return struct.unpack("<f", data)[0]

    samples: list[list] = []
    figures: dict = {}
    with qemu_uart(elf) as link:
        policy = _policy(measurements, samples)
        app = create_application_from_config({"Transport": {"SxI": {}}}, log_level=logging.WARNING)
        xm = Master("sxi", config=app, policy=policy, transport_layer_interface=link)
        try:
            xm.transport.connect()
            xm.connect()
            props = xm.slaveProperties
            # CONNECT's answer is what IF_DATA XCP says (xcp_slave, checked against xcp.h
            # and the A2L by test_a2l)
            assert (props.maxCto, props.maxDto) == (xcp_slave.MAX_CTO, xcp_slave.MAX_DTO)
            assert props.byteOrder == "INTEL" and props.supportsDaq and props.supportsCalpag
            assert re.search(rf"\s{xcp_slave.MAX_CTO} {xcp_slave.MAX_DTO} BYTE_ORDER_MSB_LAST", text)
            assert xm.getCommModeInfo() is not None
            assert xm.getStatus().sessionStatus.daqRunning is False
            assert xm.synch() == b"\x00"           # SYNCH: ERR_CMD_SYNCH, the session stays
            ev = xm.getDaqEventInfo(xcp_slave.EVENT_NUMBER)
            cycle, unit = xcp_slave.event_cycle(cfg.controller.sample_time)
            assert (ev.eventChannelTimeCycle, int(ev.eventChannelTimeUnit)) == (cycle, unit)

            # MEASUREMENTs and CHARACTERISTICs at their A2L addresses, the loop running
            t0, s0 = time.monotonic(), u32(xm.shortUpload(4, addr["steps"]))
            rtt = []
            for _ in range(200):
                start = time.perf_counter()
                xm.shortUpload(4, addr["steps"])
                rtt.append(time.perf_counter() - start)
            time.sleep(0.2)
            t1, s1 = time.monotonic(), u32(xm.shortUpload(4, addr["steps"]))
            rate = (s1 - s0) / (t1 - t0)
            # the loop runs, on the SysTick at ts: not faster (slower when the host is too
            # loaded for QEMU to keep real time)
            assert 0.0 < rate < 1.2 / cfg.controller.sample_time, rate
            assert f32(xm.shortUpload(4, addr["params.ts"])) == np.float32(cfg.controller.sample_time)
            assert f32(xm.shortUpload(4, addr["params.kp_max"])) == cfg.controller.kp_max
            kp = f32(xm.shortUpload(4, addr["state.kp"]))
            assert cfg.controller.kp_initial <= kp <= cfg.controller.kp_max
            # a VAL_BLK larger than one response, by SET_MTA + UPLOAD in two parts
            n_c = int(np.prod(obj["params.c_initial"]["dims"])) * 4
            xm.setMta(addr["params.c_initial"])
            block = xm.upload(n_c // 2) + xm.upload(n_c - n_c // 2)
            centres = MODEL.params_from_config(cfg)["c_initial"]
            assert np.array_equal(np.frombuffer(block, "<f4"), np.float32(centres).ravel())

            # DAQ on the control-step event, the calibration written in the middle
            def record(seconds: float) -> None:
                wanted = len(samples) + int(round(seconds / cfg.controller.sample_time))
                deadline = time.monotonic() + WAIT_S
                while len(samples) < wanted and time.monotonic() < deadline:
                    time.sleep(0.05)

            policy.setup()
            policy.start()
            record(DAQ_BEFORE_S)
            assert xm.getStatus().sessionStatus.daqRunning is True
            xm.setMta(addr["params.kp_max"])
            xm.download(struct.pack("<f", KP_MAX_NEW))
            assert f32(xm.shortUpload(4, addr["params.kp_max"])) == KP_MAX_NEW
            record(DAQ_AFTER_S)
            policy.stop()
            deadline = time.monotonic() + 2.0     # the DTOs already queued arrive
            while time.monotonic() < deadline:
                n = len(samples)
                time.sleep(0.1)
                if len(samples) == n:
                    break
            xm.disconnect()
        finally:
            xm.close()

    # every control step, none lost
    steps = np.array([s[0] for s in samples], dtype=np.int64)
    assert len(steps) > 0
    gaps = np.diff(steps)
    span_s = len(steps) * cfg.controller.sample_time
    assert span_s >= 1.0, f"DAQ covered {span_s:.2f} s"
    assert (gaps == 1).all(), f"missing steps: {steps[1:][gaps != 1][:10]} (gaps {gaps[gaps != 1][:10]})"

    # the firmware played the table, row (k-1) mod rows at step k
    rows = table_rows(MODEL, "f32", DEFAULT_ROWS)
    got_in = f32_bits([s[-len(inputs):] for s in samples])
    assert np.array_equal(got_in, rows[(steps - 1) % len(rows)].view(np.uint32))

    # the outputs: the reference with kp_max changed from the first step that saw it
    kp_max = np.array([s[1 + len(reals) + 1] for s in samples])
    assert set(kp_max.tolist()) == {cfg.controller.kp_max, KP_MAX_NEW}
    switch = int(steps[np.argmax(kp_max == KP_MAX_NEW)])
    assert (kp_max[steps >= switch] == KP_MAX_NEW).all() and (kp_max[steps < switch] == cfg.controller.kp_max).all()
    got_reals = f32_bits([s[1:1 + len(reals)] for s in samples])
    got_status = np.array([s[1 + len(reals)] for s in samples], dtype=np.uint32)
    ref_reals, ref_status = reference(cfg, rows, int(steps[-1]), switch)
    idx = steps - 1
    mismatch = np.nonzero((got_reals != ref_reals[idx]).any(axis=1) | (got_status != ref_status[idx]))[0]
    assert mismatch.size == 0, f"{mismatch.size} steps differ from the reference, first step {steps[mismatch[0]]}"
    # ... and the write mattered: without it the outputs after it differ (at once, unless
    # the step after the write is one the input guard or enable holds)
    unchanged, _ = reference(cfg, rows, int(steps[-1]), None)
    after = idx[steps >= switch]
    differs = (unchanged[after] != ref_reals[after]).any(axis=1)
    assert differs.any(), "kp_max did not change the outputs"
    first_effect = int(steps[steps >= switch][np.argmax(differs)])

    size = subprocess.run(["arm-none-eabi-size", *[str(p) for name in SLAVE_OBJECTS
                                                    for p in elf.parent.rglob(name)]],
                          capture_output=True, text=True, check=True).stdout
    text_bytes = {line.split()[-1].rsplit("/", 1)[-1]: int(line.split()[0])
                  for line in size.splitlines()[1:]}
    k = int(np.nonzero(steps == switch)[0][0])
    figures = {
        "short_upload_rtt_ms": {"mean": round(1e3 * float(np.mean(rtt)), 3),
                                "max": round(1e3 * float(np.max(rtt)), 3)},
        "steps_per_s": round(rate, 1),
        "daq": {"samples": int(len(steps)), "first_step": int(steps[0]), "last_step": int(steps[-1]),
                "seconds_of_steps": round(span_s, 3), "lost": int((gaps - 1).sum())},
        "calibration": {"kp_max": [cfg.controller.kp_max, KP_MAX_NEW], "first_step_with_it": switch,
                        "first_step_it_changed": first_effect,
                        "before": dict(zip(reals + ["status"], samples[k - 1][1:2 + len(reals)])),
                        "after": dict(zip(reals + ["status"], samples[k][1:2 + len(reals)])),
                        "after_without_the_write": dict(zip(
                            reals, unchanged[switch - 1].view(np.float32).tolist()))},
        "slave_text_bytes": text_bytes,
    }
    with capsys.disabled():
        print("\nxcp figures: " + json.dumps(figures))


def test_the_xcp_build_is_misra_clean(tmp_path):
    """The XCP build's files in the firmware's MISRA gate (firmware_stub/misra), f32 and
    f64, every finding covered by MISRA_DEVIATIONS.md."""
    sys.path.insert(0, str(FW / "misra"))
    try:
        import check_misra
    finally:
        sys.path.pop(0)
    if shutil.which("cppcheck") is None or not check_misra.ADDON.is_file():
        pytest.fail("cppcheck and its MISRA addon are needed: apt-get install cppcheck")
    variants = dict(check_misra.VARIANTS)
    variants["xcp"] = check_misra.COMMON + ["src/xcp_main.c", "src/xcp_hal.c", "src/xcp.c",
                                            "src/uart_cmsdk.c", "src/fault_prod.c"]
    devs = check_misra.deviations()
    findings = []
    old = check_misra.VARIANTS
    check_misra.VARIANTS = variants
    try:
        for precision in ("f32", "f64"):
            findings += check_misra.run("xcp", precision, ROOT / "c_src" / "generated",
                                        ROOT / "c_src", tmp_path, MODEL.c_prefix)
    finally:
        check_misra.VARIANTS = old
    open_findings = [f for f in findings if (f["rule"].split()[0], f["file"]) not in devs]
    assert open_findings == [], "\n".join(f"{f['file']}:{f['line']}: {f['rule']} {f['text']}"
                                          for f in open_findings)
    assert any(f["file"] == "src/xcp_hal.c" for f in findings), "the checker saw no XCP file"
