"""`dynogen verify`: exit status, verify.json, report.md and figures; --model; a wrong C
fails it."""
import json
import subprocess
import sys

import pytest

from dynogen import registry
from dynogen.config import load_config
from dynogen.scenarios.simulate import COLUMNS
from dynogen.verify.testing import generated_sources, perturbed_copy

PNG = b"\x89PNG\r\n\x1a\n"
DEFAULT = registry.get(registry.DEFAULT)
CFG = load_config()


def _verify(*args, timeout=600):
    return subprocess.run([sys.executable, "-m", "dynogen", "verify", *map(str, args)],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("verify") / "out"
    proc = _verify("--quick", "--out", out)
    return proc, out


@pytest.fixture(scope="module")
def quick_run_pi(tmp_path_factory):
    out = tmp_path_factory.mktemp("verify-pi") / "out"
    proc = _verify("--model", "pi", "--quick", "--out", out)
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
    assert list(v["models"]) == [DEFAULT.name]                 # the default model
    md = v["models"][DEFAULT.name]
    assert md["c_prefix"] == "dynogen_ctrl" and md["role"] == "speed-controller"
    for p in ("f64", "f32"):
        sig = md["open_loop"][p]["signals"]
        assert {"torque_cmd", "status", "state.kp", "state.c_change[5][2]"} <= set(sig)
        assert all(s["max_ulp"] == 0 and s["first_mismatch"] is None and s["values"] > 0
                   for s in sig.values())
        assert set(md["compiler_matrix"][p]["toolchains"]) == {
            "gcc -O0", "gcc -O2", "gcc -O3", "clang -O0", "clang -O2", "clang -O3"}
        cov = md["coverage"][p]
        assert cov["passed"] and cov["selects_not_covered"] == 0
        assert all("true" in d and "false" in d for d in cov["decisions"])
        assert md["sanitizers"][p]["gcc"]["clean"]
        assert md["fault_handling"][p]["passed"]
    assert set(md["closed_loop"]) == {"dlc", "split-mu", "drive-cycle"}
    for c in md["closed_loop"].values():
        assert c["f64"]["comparison"]["identical"]
        assert c["f32"]["targets_met"] and c["f32"]["paper_targets_met"]
        # the scenario in the SIL executable: the Python run's bits, every column
        assert c["sil"]["f64"]["comparison"]["identical"]
        assert c["sil"]["f64"]["comparison"]["columns_compared"] == len(COLUMNS)
        assert c["sil"]["f64"]["comparison"]["samples"] == round(c["duration_s"] / CFG.controller.sample_time)
        assert c["sil"]["f32"]["targets_met"]
    assert "torque_cmd" in md["f32_vs_f64"]["signals"]
    assert md["ulp_histogram"]
    for name in ("open_loop_f64_0_ulp", "compiler_matrix_f32_same_bits", "fault_handling_f64",
                 "decision_coverage_f32", "sanitizers_f64_gcc_clean", "closed_loop_dlc_f64_identical",
                 "closed_loop_drive-cycle_f32_targets"):
        assert v["checks"][f"{DEFAULT.name}: {name}"] is True


def test_report_and_figures(quick_run):
    _, out = quick_run
    text = (out / "report.md").read_text()
    assert text.startswith("# dynogen verify: EQUIVALENT")
    n = DEFAULT.name
    for heading in (f"## Model {n}: equivalent", f"### {n}: open loop", f"### {n}: compiler matrix",
                    f"### {n}: f32 against f64", f"### {n}: bad input and faults",
                    f"### {n}: decision coverage", f"### {n}: sanitizers", f"### {n}: closed loop",
                    f"### {n}: figures"):
        assert heading in text
    for png in ("openloop_f64", "openloop_f32", "ulp_histogram", "closedloop_dlc",
                "closedloop_split-mu", "closedloop_drive-cycle"):
        assert (out / f"{n}_{png}.png").read_bytes()[:8] == PNG
        assert f"({n}_{png}.png)" in text
    assert not list(out.parent.glob(".out.*"))           # no staging folder left behind


def test_another_model_by_name(quick_run_pi):
    proc, out = quick_run_pi
    assert proc.returncode == 0, proc.stdout + proc.stderr[-3000:]
    v = json.loads((out / "verify.json").read_text())
    assert list(v["models"]) == ["pi"] and v["equivalent"]
    assert all(k.startswith("pi: ") for k in v["checks"])
    md = v["models"]["pi"]
    assert set(md["c_files"]) == {f"dynogen_pi{s}_{p}.{e}" for p in ("f64", "f32")
                                  for s, e in (("", "h"), ("", "c"), ("_params", "c"))}
    assert md["vectors"]["columns"] == [s.name for s in registry.get("pi").inputs]
    assert set(md["closed_loop"]) == {"dlc", "split-mu", "drive-cycle"}
    text = (out / "report.md").read_text()
    assert "## Model pi: equivalent" in text and "snpi" not in text.split("## Model pi")[0].lower()
    assert (out / "pi_closedloop_dlc.png").read_bytes()[:8] == PNG


def test_an_unknown_model_exits_2_naming_the_registered_ones(tmp_path):
    proc = _verify("--model", "no-such-model", "--out", tmp_path / "o")
    assert proc.returncode == 2
    assert "unknown model 'no-such-model'" in proc.stderr
    for m in registry.models():
        assert m.name in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_perturbed_c_is_not_equivalent_and_the_first_mismatch_is_reported(tmp_path):
    src = generated_sources()
    # a coefficient of exp() in (25) a little off (one ULP off is caught too, but seldom
    # changes a closed-loop trace within the quick windows: test_verify_openloop)
    bad = perturbed_copy(src, src.source(DEFAULT, "f64").name, "= 0.16666666666666602 + ",
                         "= 0.16666666 + ", dest=tmp_path / "c")
    out = tmp_path / "out"
    proc = _verify("--quick", "--precision", "f64", "--c-dir", bad.generated, "--out", out)
    assert proc.returncode == 1, proc.stdout + proc.stderr[-2000:]
    assert "NOT EQUIVALENT" in proc.stdout
    v = json.loads((out / "verify.json").read_text())
    assert v["equivalent"] is False
    assert v["checks"][f"{DEFAULT.name}: open_loop_f64_0_ulp"] is False
    md = v["models"][DEFAULT.name]
    wrong = {k: s for k, s in md["open_loop"]["f64"]["signals"].items() if s["mismatches"]}
    assert wrong
    fm = min((s["first_mismatch"] for s in wrong.values()), key=lambda m: m["step"])
    assert {"step", "reference", "got", "reference_bits", "got_bits", "ulp", "where"} <= set(fm)
    assert fm["reference"] != fm["got"]
    text = (out / "report.md").read_text()
    assert text.startswith("# dynogen verify: NOT EQUIVALENT")
    assert f"step {fm['step']}" in text
    # in the loop too, with the first differing sample (the closed-loop workers hand back
    # digests of their traces; a pair that differs is run again for its first mismatch)
    cl = md["closed_loop"]["dlc"]["f64"]["comparison"]
    assert not cl["identical"] and cl["mismatching_columns"]
    assert cl["first_mismatch"]["sample"] >= 0 and cl["first_mismatch"]["column"] in cl["mismatching_columns"]
    assert v["checks"][f"{DEFAULT.name}: closed_loop_dlc_f64_identical"] is False


def test_c_that_does_not_compile_leaves_no_output(tmp_path):
    src = generated_sources()
    init = f"void {DEFAULT.c_prefix}_init_f64"
    bad = perturbed_copy(src, src.source(DEFAULT, "f64").name, init, f"this is not C;\n{init}",
                         dest=tmp_path / "c")
    out = tmp_path / "out"
    proc = _verify("--precision", "f64", "--c-dir", bad.generated, "--out", out)
    assert proc.returncode == 1
    assert "could not be built" in proc.stderr
    assert not out.exists() and not list(tmp_path.glob(".out.*"))


def test_a_c_dir_without_the_models_files_cannot_be_built(tmp_path):
    src = generated_sources()
    only_pi = tmp_path / "c"
    only_pi.mkdir()
    for f in src.model_files(registry.get("pi")):
        (only_pi / f.name).write_bytes(f.read_bytes())
    proc = _verify("--model", "smc", "--quick", "--c-dir", only_pi, "--out", tmp_path / "o")
    assert proc.returncode == 1 and "dynogen_smc_f64.c" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_usage_errors(tmp_path):
    proc = _verify("--c-dir", tmp_path / "missing", "--out", tmp_path / "o")
    assert proc.returncode == 2 and "not a folder" in proc.stderr
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[controller]\nsample_time = { value = -1.0, unit = \"s\" }\n")
    proc = _verify("--config", cfg, "--out", tmp_path / "o2")
    assert proc.returncode == 2 and "configuration error" in proc.stderr
    assert not (tmp_path / "o").exists() and not (tmp_path / "o2").exists()
    help_text = _verify("--help").stdout
    for opt in ("--model", "--config", "--precision", "--c-dir", "--quick", "--out", "exit status"):
        assert opt in help_text
