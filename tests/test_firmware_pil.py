"""Processor-in-the-loop on QEMU of the default model (snpi-rbf): 0 ULP against the
Python reference, metrics, faults, missing tools. Every test runs (a missing tool is a
failure, not a skip). The other models: tests/test_firmware_models.py."""
from __future__ import annotations

import functools
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dynogen.cli import main as cli_main
from dynogen.verify.pil import (DEBIAN_PACKAGES, LIMITS, TARGETS, PilError, build_image,
                                default_c_dirs, run_pil, run_qemu)
from dynogen.verify.vectors import generate_vectors, read_results

GEN_DIR = Path(os.environ.get("DYNOGEN_FW_GEN_DIR") or default_c_dirs()[1])
CONFIGS = [("cortex-m4f", "f32"), ("cortex-m7", "f64"), ("cortex-m7", "f32")]
#: the full default vector set (about 14,000 steps): scenario-like closed-loop runs,
#: every boundary, clamp and bad-value sequence, random points
SCALE = 1.0


@functools.lru_cache(maxsize=None)
def vectors():
    return generate_vectors(scale=SCALE)


@pytest.fixture(scope="module")
def pil_runs(tmp_path_factory):
    cache = {}

    def get(target, precision):
        key = (target, precision)
        if key not in cache:
            out = tmp_path_factory.mktemp(f"pil-{target}-{precision}")
            cache[key] = (run_pil(target, precision, vectors(), out, gen_dir=GEN_DIR), out)
        return cache[key]
    return get


@pytest.mark.parametrize("target,precision", CONFIGS)
def test_bit_identical_to_reference(pil_runs, target, precision):
    report, out = pil_runs(target, precision)
    assert report["run"]["exit_status"] == 0, report.get("problem")
    eq = report["equivalence"]
    assert eq["bit_identical"], eq["summary"]
    assert eq["max_ulp"] == 0 and not eq["problems"]
    n = vectors().n_steps
    assert eq["values_compared"] == n * eq["signals_compared"]
    assert eq["signals_compared"] == 7 + 67          # every output and every state element
    assert report["firmware_metrics"]["steps_run"] == n
    assert report["model"]["name"] == "snpi-rbf" and report["model"]["c_prefix"] == "dynogen_ctrl"
    assert (out / "results.dgr").is_file() and (out / "pil.json").is_file()


@pytest.mark.parametrize("target,precision", CONFIGS)
def test_metrics_present(pil_runs, target, precision):
    report, out = pil_runs(target, precision)
    saved = json.loads((out / "pil.json").read_text())
    assert saved["target"] == target and saved["precision"] == precision
    assert saved["machine"] == TARGETS[target].machine
    ins = saved["instructions_per_step"]
    assert ins["steps_measured"] == vectors().n_steps
    assert 0 < ins["min"] <= ins["mean"] <= ins["max"]
    counts = np.fromfile(out / "insn_counts.bin", dtype="<u4")
    assert counts.size == vectors().n_steps and int(counts.max()) == ins["max"]
    size = saved["code_size"]["controller"]
    assert size[".text"] > 0 and set(size) == {".text", ".rodata", ".data", ".bss"}
    st = saved["stack"]
    assert st["measured_step_peak_bytes"] > 0
    assert st["measured_control_isr_peak_bytes"] > st["measured_step_peak_bytes"]
    assert any(r["function"] == f"dynogen_ctrl_step_{precision}" for r in st["per_function"])
    ram = saved["ram"]
    real = 8 if precision == "f64" else 4
    assert ram["state_bytes"] == 67 * real
    assert ram["instance_bytes"] == ram["state_bytes"] + ram["params_bytes"]
    assert saved["build"]["production_warnings"] == 0


#: targets the SNPI-RBF misses since its state-health index (README, Results: 989
#: instructions and 248 B before it, 1038 and 288 B with it; compiler options tried
#: brought it to 1019 at best), with ceilings at the measured figures: a run that misses
#: by more fails, and one that meets the target again fails too, so this entry is removed
KNOWN_MISSES = {("cortex-m7", "f64"): {"instructions_per_step_max": 1038,
                                       "step_stack_bytes": 288}}


@pytest.mark.parametrize("target,precision", CONFIGS)
def test_issue_targets_are_met(pil_runs, target, precision):
    """<= 1000 instructions per step, <= 256 B of step stack, <= 8 KiB controller .text,
    a production image without warnings: each computed from the run's own figures
    (KNOWN_MISSES: the open misses, each held at its measured figure)."""
    report, _ = pil_runs(target, precision)
    assert report["equivalent"] and report["passed"]
    for name, t in report["targets"].items():
        if t["applies"]:
            assert t["met"] == (t["value"] <= t["limit"]), name
    assert report["targets_met"] == all(t["met"] for t in report["targets"].values() if t["applies"])
    t = report["targets"]
    assert set(t) == {"instructions_per_step_max", "controller_text_bytes", "step_stack_bytes",
                      "production_warnings"}
    assert t["instructions_per_step_max"]["value"] == report["instructions_per_step"]["max"]
    assert t["step_stack_bytes"]["value"] >= report["stack"]["measured_step_peak_bytes"]
    known = KNOWN_MISSES.get((target, precision), {})
    for key, v in t.items():
        assert v["applies"] and (v["met"] != (key in known)), (key, v)
        assert v["met"] or v["value"] <= known[key], (key, v)
    assert report["targets_met"] == (not known)


def test_enforce_targets_fails_a_missed_target(tmp_path, monkeypatch):
    """--enforce-targets turns a missed target into exit 1: with the instruction limit
    lowered below the measured maximum, the same bit-identical run fails."""
    from dynogen.verify import pil
    monkeypatch.setitem(pil.LIMITS, "instructions_per_step", 100)
    status = cli_main(["pil", "--target", "cortex-m7", "--scale", "0.02", "--enforce-targets",
                       "--c-dir", str(GEN_DIR), "--out", str(tmp_path / "o")])
    report = json.loads((tmp_path / "o" / "pil.json").read_text())
    assert report["equivalent"] and not report["targets_met"]
    assert status == 1 and not report["passed"]
    assert "instructions_per_step_max" in report["problem"]


def test_fault_handler_exits_instead_of_hanging(tmp_path):
    b = build_image("cortex-m7", "f64", "pil", gen_dir=GEN_DIR, fault_test=1)
    run = run_qemu("mps2-an500", b.elf, tmp_path, timeout=30)
    assert not run.timed_out
    assert run.returncode == 3                        # PIL_EXIT_FAULT
    assert "dynogen-fw: FAULT exc=0x00000003" in run.console      # HardFault
    assert "cfsr=0x00010000" in run.console          # UNDEFINSTR usage fault, escalated


def test_production_image_runs_the_control_loop(tmp_path):
    """The production image (no semihosting: it never exits by itself) keeps running
    the step from the SysTick interrupt: no fault, no reset (QEMU runs -no-reboot)."""
    from dynogen.verify.pil import build_plugin, symbols
    b = build_image("cortex-m4f", "f32", "production", gen_dir=GEN_DIR)
    syms = symbols(b.elf)
    entry = syms["dynogen_ctrl_step_f32"][0]
    lo, size = syms["control_loop_tick"]
    plugin = [str(build_plugin()), f"entry={entry:#x}", f"caller_lo={lo:#x}",
              f"caller_hi={lo + size:#x}", "out=c.bin"]
    run = run_qemu("mps2-an386", b.elf, tmp_path, plugin=plugin, timeout=3)
    assert run.timed_out                              # still running: no fault, no reset
    steps = np.fromfile(tmp_path / "c.bin", dtype="<u4")
    assert steps.size > 100                           # the tick ran the step over and over
    # the stub's inputs are zero (enable = 0): every step takes the disabled path,
    # which holds the state and writes the outputs only (about 60 instructions)
    assert steps.min() > 50


def test_hanging_image_is_killed(tmp_path):
    b = build_image("cortex-m4f", "f32", "pil", gen_dir=GEN_DIR, fault_test=2)
    run = run_qemu("mps2-an386", b.elf, tmp_path, timeout=2)
    assert run.timed_out and run.returncode is None and run.seconds < 10


def test_missing_vector_file_is_reported(tmp_path):
    b = build_image("cortex-m4f", "f32", "pil", gen_dir=GEN_DIR)
    run = run_qemu("mps2-an386", b.elf, tmp_path, timeout=30)
    assert run.returncode == 2 and "cannot open vectors.dgv" in run.console


def test_cli_end_to_end(tmp_path, capsys):
    out = tmp_path / "pil"
    status = cli_main(["pil", "--target", "cortex-m7", "--scale", "0.05", "--out", str(out),
                       "--c-dir", str(GEN_DIR)])
    report = json.loads((out / "pil.json").read_text())
    assert status == (0 if report["passed"] else 1)
    assert report["precision"] == "f64"                 # the M7's default
    assert report["equivalence"]["bit_identical"]
    text = capsys.readouterr().out
    assert "instructions/step" in text and "pil.json" in text
    assert report["model"]["name"] == "snpi-rbf"         # the default model
    # the results file reads back with the model's declarations
    from dynogen import registry
    from dynogen.config import load_config
    from dynogen.verify.reference import declarations
    model = registry.get("snpi-rbf")
    outs, _, st, par = declarations(model, model.params_from_config(load_config()))
    res = read_results(out / "results.dgr", outs, st, par)
    assert res.n_steps == report["vectors"]["steps"]


def test_other_configuration_is_detected(tmp_path):
    """The image runs the default parameters it was generated for; a reference from
    another configuration must not pass as equivalent."""
    src = (Path(__file__).resolve().parents[1] / "python" / "dynogen" / "config" /
           "bench.toml").read_text()
    changed = src.replace('eta = { value = 0.8,', 'eta = { value = 0.7,')
    assert changed != src
    cfg_file = tmp_path / "bench.toml"
    cfg_file.write_text(changed)
    status = cli_main(["pil", "--target", "cortex-m4f", "--scale", "0.02", "--config",
                       str(cfg_file), "--c-dir", str(GEN_DIR), "--out", str(tmp_path / "o")])
    report = json.loads((tmp_path / "o" / "pil.json").read_text())
    assert status == 1 and not report["passed"]
    assert any("another configuration" in p for p in report["equivalence"]["problems"])


def _path_without(folder: Path, *tools: str) -> str:
    """A PATH holding links to everything needed except `tools`."""
    folder.mkdir(parents=True)
    for name in ("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size",
                 "arm-none-eabi-objdump", "qemu-system-arm", "make", "gcc"):
        real = shutil.which(name)
        assert real, f"{name} must be installed for this test"
        if name not in tools:
            (folder / name).symlink_to(real)
    return str(folder)


@pytest.mark.parametrize("missing", [("arm-none-eabi-gcc",), ("qemu-system-arm",),
                                     ("arm-none-eabi-gcc", "qemu-system-arm")])
def test_missing_tool_names_debian_packages(tmp_path, missing):
    env = dict(os.environ, PATH=_path_without(tmp_path / "bin", *missing))
    r = subprocess.run([sys.executable, "-m", "dynogen", "pil", "--target", "cortex-m4f",
                        "--scale", "0.01", "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2, r.stderr
    for tool in missing:
        assert tool in r.stderr
    for pkg in DEBIAN_PACKAGES:
        assert pkg in r.stderr
    assert not (tmp_path / "o").exists()                 # nothing half-written


def test_missing_generated_c(tmp_path):
    with pytest.raises(PilError, match="generate the controller C first"):
        run_pil("cortex-m4f", "f32", vectors().head(10), tmp_path / "o", gen_dir=tmp_path)


def test_limits_are_the_issue_targets():
    assert LIMITS == {"instructions_per_step": 1000, "controller_text_bytes": 8192,
                      "stack_bytes": 256, "production_warnings": 0}


def test_instruction_count_matches_single_step_trace(tmp_path):
    """Cross-check of the plugin: QEMU's own execution log with one instruction per
    translation block gives the same count for every step."""
    import re
    from dynogen.verify.pil import build_plugin, symbols
    from dynogen.verify.vectors import write_vectors
    b = build_image("cortex-m4f", "f32", "pil", gen_dir=GEN_DIR)
    plugin = build_plugin()
    syms = symbols(b.elf)
    entry = syms["dynogen_ctrl_step_f32"][0]
    lo, size = syms["control_loop_tick"]
    from dynogen.verify.vectors import VectorSet
    first = VectorSet(vectors().names, vectors().data[:30], [("first 30 steps", 30)])
    write_vectors(tmp_path / "vectors.dgv", first, "f32")
    cmd = ["qemu-system-arm", "-M", "mps2-an386", "-nographic", "-monitor", "none",
           "-semihosting-config", "enable=on,target=native", "-icount",
           "shift=0,align=off,sleep=off", "-no-reboot", "-kernel", str(b.elf), "-plugin",
           f"{plugin},entry={entry:#x},caller_lo={lo:#x},caller_hi={lo + size:#x},out=c.bin",
           "-singlestep", "-d", "exec,nochain", "-D", "trace.log"]
    r = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    counts = [int(x) for x in np.fromfile(tmp_path / "c.bin", dtype="<u4")]
    pcs = [int(m.group(1), 16) for m in re.finditer(
        r"Trace \S+: \S+ \[[0-9a-f]+/([0-9a-f]+)/", (tmp_path / "trace.log").read_text())]
    traced, active, prev_in, n = [], False, False, 0
    for pc in pcs:
        if active:
            if lo <= pc < lo + size:
                traced.append(n)
                active, prev_in = False, True
            else:
                n += 1
        elif prev_in and pc == entry:
            active, n = True, 1
        else:
            prev_in = lo <= pc < lo + size
    assert len(counts) == 30 and traced == counts


def test_vector_file_option_rounds_to_the_precision(tmp_path):
    """An f64 vector file (as the host back-to-back run writes it) played on the f32
    build: values are rounded to f32 once, for the image and the reference alike."""
    from dynogen.verify.vectors import VectorSet, write_vectors
    v = vectors()
    keep = [i for i, (label, _) in enumerate(v.sequences) if label.startswith("bad values")
            or label.startswith("lock threshold")]
    starts = v.starts()
    rows = np.concatenate([v.data[starts[i]:starts[i] + v.sequences[i][1]] for i in keep])
    subset = VectorSet(v.names, rows, [v.sequences[i] for i in keep])
    path = write_vectors(tmp_path / "set.dgv", subset, "f64")
    status = cli_main(["pil", "--target", "cortex-m7", "--precision", "f32", "--vectors",
                       str(path), "--c-dir", str(GEN_DIR), "--out", str(tmp_path / "o")])
    report = json.loads((tmp_path / "o" / "pil.json").read_text())
    assert report["vectors"]["steps"] == subset.n_steps
    assert report["equivalence"]["bit_identical"], report["equivalence"]["summary"]
    assert status in (0, 1)
