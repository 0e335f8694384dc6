"""A model that is no speed controller, known only through its `Model`: the whole
verification (generic vector set, open loop, matrix, coverage, sanitizers, the fault
check of a model without a fault contract) and its report section."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

from dynogen.verify import suite
from dynogen.verify.report import write_report
from dynogen.verify.testing import config

sys.path.insert(0, str(Path(__file__).parent / "data"))
import toy_lowpass  # noqa: E402

TOY = toy_lowpass.MODEL


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    res = suite.verify(config(), (TOY,), quick=True, work_dir=tmp_path_factory.mktemp("work"))
    out = tmp_path_factory.mktemp("report")
    write_report(res, out)
    return res, out


def test_the_toy_is_equivalent_without_a_closed_loop(result):
    res, _ = result
    assert res.equivalent, {k: v for k, v in res.checks.items() if not v}
    md = res.data["models"][TOY.name]
    assert md["role"] == "model" and "closed_loop" not in md
    assert md["vectors"]["generator"].startswith("generic")
    checks = res.model_checks(TOY.name)
    for p in ("f64", "f32"):
        for name in ("open_loop_{}_0_ulp", "compiler_matrix_{}_same_bits", "fault_handling_{}",
                     "decision_coverage_{}", "sanitizers_{}_gcc_clean", "sanitizers_{}_gcc_0_ulp"):
            assert checks[name.format(p)] is True
        assert md["coverage"][p]["selects"] == md["coverage"][p]["selects_both_ways"] >= 3


def test_a_model_without_a_fault_bit_is_checked_bit_for_bit_only(result):
    res, _ = result
    md = res.data["models"][TOY.name]
    for p in ("f64", "f32"):
        fb = md["fault_handling"][p]
        assert fb["contract"] == {} and fb["passed"] and fb["every_input_made_invalid"]
        assert fb["invalid_steps_per_input"]["u"] > 50
        assert "fault_steps_ok" not in fb
    assert "no INPUT_FAULT status bit" in md["fault_behaviour"]


def test_the_report_has_the_toys_section(result):
    _, out = result
    text = (out / "report.md").read_text()
    assert text.startswith("# dynogen verify: EQUIVALENT")
    assert f"## Model {TOY.name}: equivalent" in text
    assert f"### {TOY.name}: open loop" in text and f"### {TOY.name}: closed loop" not in text
    assert (out / f"{TOY.name}_openloop_f64.png").is_file()


def test_a_worker_hands_back_a_model_it_does_not_know():
    """Closed-loop jobs run in fresh processes; a model registered at run time in the
    parent is not in their registry: the job comes back empty and the parent runs it."""
    kind, name, scenario, data = suite._closed_loop_job("python", "no-such-model", "dlc", None, None,
                                                        ("f64",), 0.01, 0.01, False)
    assert (kind, name, scenario, data) == ("python", "no-such-model", "dlc", None)
