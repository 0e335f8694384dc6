"""`dynogen verify`: exit status, verify.json, report.md and figures; a wrong C fails it."""
import json
import subprocess
import sys

import pytest

from dynogen.verify.testing import generated_sources, perturbed_copy

PNG = b"\x89PNG\r\n\x1a\n"


def _verify(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "dynogen", "verify", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("verify") / "out"
    proc = _verify("--quick", "--out", out)
    return proc, out


def test_quick_run_is_equivalent_and_prints_the_report_path(quick_run):
    proc, out = quick_run
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    assert proc.stdout.strip().splitlines()[-1] == str(out / "report.md")
    assert "EQUIVALENT" in proc.stdout
    assert "[" in proc.stderr and "closed loop" in proc.stderr        # progress on stderr


def test_verify_json_has_every_figure(quick_run):
    _, out = quick_run
    v = json.loads((out / "verify.json").read_text())
    assert v["equivalent"] is True and all(v["checks"].values())
    assert "generated" in v["c_sources"]["origin"]
    for p in ("f64", "f32"):
        sig = v["open_loop"][p]["signals"]
        assert {"torque_cmd", "status", "state.kp", "state.c_change[5][2]"} <= set(sig)
        assert all(s["max_ulp"] == 0 and s["first_mismatch"] is None and s["values"] > 0
                   for s in sig.values())
        assert set(v["compiler_matrix"][p]["toolchains"]) == {
            "gcc -O0", "gcc -O2", "gcc -O3", "clang -O0", "clang -O2", "clang -O3"}
        cov = v["coverage"][p]
        assert cov["passed"] and cov["selects_not_covered"] == 0
        assert all("true" in d and "false" in d for d in cov["decisions"])
        assert v["sanitizers"][p]["gcc"]["clean"]
        assert v["fault_handling"][p]["passed"]
    assert set(v["closed_loop"]) == {"dlc", "split-mu", "drive-cycle"}
    for c in v["closed_loop"].values():
        assert c["f64"]["comparison"]["identical"]
        assert c["f32"]["targets_met"]
    assert "torque_cmd" in v["f32_vs_f64"]["signals"]
    assert v["ulp_histogram"]


def test_report_and_figures(quick_run):
    _, out = quick_run
    text = (out / "report.md").read_text()
    assert text.startswith("# dynogen verify: EQUIVALENT")
    for heading in ("## Open loop", "## Compiler matrix", "## f32 against f64", "## Bad input and faults",
                    "## Decision coverage", "## Sanitizers", "## Closed loop", "## Figures"):
        assert heading in text
    for png in ("openloop_f64", "openloop_f32", "ulp_histogram", "closedloop_dlc",
                "closedloop_split-mu", "closedloop_drive-cycle"):
        assert (out / f"{png}.png").read_bytes()[:8] == PNG
        assert f"({png}.png)" in text
    assert not list(out.parent.glob(".out.*"))           # no staging folder left behind


def test_a_perturbed_c_is_not_equivalent_and_the_first_mismatch_is_reported(tmp_path):
    bad = perturbed_copy(generated_sources(), "dynogen_ctrl_f64.c", "= 0.16666666666666602 + ",
                         "= 0.16666666666666600 + ", dest=tmp_path / "c")
    out = tmp_path / "out"
    proc = _verify("--quick", "--precision", "f64", "--c-dir", bad.generated, "--out", out)
    assert proc.returncode == 1, proc.stdout + proc.stderr[-2000:]
    assert "NOT EQUIVALENT" in proc.stdout
    v = json.loads((out / "verify.json").read_text())
    assert v["equivalent"] is False
    assert v["checks"]["open_loop_f64_0_ulp"] is False
    wrong = {k: s for k, s in v["open_loop"]["f64"]["signals"].items() if s["mismatches"]}
    assert wrong
    fm = min((s["first_mismatch"] for s in wrong.values()), key=lambda m: m["step"])
    assert {"step", "reference", "got", "reference_bits", "got_bits", "ulp", "where"} <= set(fm)
    assert fm["reference"] != fm["got"]
    text = (out / "report.md").read_text()
    assert text.startswith("# dynogen verify: NOT EQUIVALENT")
    assert f"step {fm['step']}" in text


def test_c_that_does_not_compile_leaves_no_output(tmp_path):
    bad = perturbed_copy(generated_sources(), "dynogen_ctrl_f64.c", "void dynogen_ctrl_init_f64",
                         "this is not C;\nvoid dynogen_ctrl_init_f64", dest=tmp_path / "c")
    out = tmp_path / "out"
    proc = _verify("--precision", "f64", "--c-dir", bad.generated, "--out", out)
    assert proc.returncode == 1
    assert "could not be built" in proc.stderr
    assert not out.exists() and not list(tmp_path.glob(".out.*"))


def test_usage_errors(tmp_path):
    proc = _verify("--c-dir", tmp_path / "missing", "--out", tmp_path / "o")
    assert proc.returncode == 2 and "not a folder" in proc.stderr
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[controller]\nsample_time = { value = -1.0, unit = \"s\" }\n")
    proc = _verify("--config", cfg, "--out", tmp_path / "o2")
    assert proc.returncode == 2 and "configuration error" in proc.stderr
    assert not (tmp_path / "o").exists() and not (tmp_path / "o2").exists()
    help_text = _verify("--help").stdout
    for opt in ("--config", "--precision", "--c-dir", "--quick", "--out", "exit status"):
        assert opt in help_text
