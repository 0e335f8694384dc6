"""`dynogen prove`: Frama-C Eva over the generated steps.

Eva must find each kind of run-time error in deliberately faulty C (tests/data/eva_faults.c)
and in a generated step with a fault put in, and find none in the generated PI step
(the whole `make prove` runs every model). frama-c missing is a failure, not a skip.
"""
from __future__ import annotations

import math
import re
import shutil
from pathlib import Path

import pytest

from dynogen import registry
from dynogen.cli import main
from dynogen.config import load_config
from dynogen.verify import eva, eva_arguments, eva_harness, prove
from dynogen.verify.layout import Layout
from dynogen.verify.sources import C_SRC, GENERATED, find_sources, model_files

DATA = Path(__file__).parent / "data"


def test_frama_c_installed():
    assert shutil.which("frama-c"), "frama-c missing: install frama-c-base (make setup)"
    assert re.match(r"\d+\.\d+", eva.version()), eva.version()      # e.g. "25.0-beta (Manganese)"


def test_eva_finds_each_kind_in_faulty_code(tmp_path):
    result = eva.run([DATA / "eva_faults.c"], [C_SRC], eva.MODES["ub"], "f64", tmp_path)
    assert result.completed
    found = {(a.function, a.kind) for a in result.alarms}
    assert found == {
        ("dynogen_test_index", "index_bound"),
        ("dynogen_pow2i_nonpos_inline_f64", "is_nan_or_infinite"),   # NaN to uint32_t
        ("dynogen_test_uninitialised", "initialization"),
        ("dynogen_test_status_wrap", "unsigned_overflow"),
        ("dynogen_test_shift", "shift"),
    }
    # in a run where NaN is a value, the conversion guard is undefined behaviour
    assert all(a.undefined_behaviour("ub") for a in result.alarms)


def _pi():
    model = registry.get("pi")
    params = model.params_from_config(load_config())
    return model, params, Layout.of(model, params)


def test_harness_domains_cover_accepted_and_each_rejected_input():
    model, params, lay = _pi()
    assert eva_harness.domains(lay) == ["accepted"] + [f"rejected:{n}" for n in lay.input_names]
    text = eva_harness.render(lay, "f64", params, "rejected:fx_max").text
    # fx_max's declared range is [0, fx_max_limit]: what the guard rejects, case by case
    limit = params["fx_max_limit"]
    assert limit > 0.0
    assert "in.fx_max = Frama_C_double_interval(-DBL_MAX, -5.0e-324);" in text
    assert f"in.fx_max = Frama_C_double_interval({math.nextafter(limit, math.inf)!r}, DBL_MAX);" in text
    for special in ("(float64_t)NAN", "(float64_t)INFINITY", "-(float64_t)INFINITY"):
        assert f"in.fx_max = {special};" in text
    # the other inputs take anything, merged; the rejected one is assigned last
    assert text.count("/*@ slevel merge; */") == len(lay.input_names) - 1
    assert text.rindex("in.fx_max =") > max(text.rindex(f"in.{n} =") for n in lay.input_names
                                            if n != "fx_max")
    accepted = eva_harness.render(lay, "f32", params, "accepted").text
    assert "in.enable = Frama_C_float_interval(0.0f, 1.0f);" in accepted
    assert "NAN" not in accepted.split("int main")[1]
    assert accepted.count("= dynogen_eva_any_finite();") == len(lay.state_elements)


def test_f32_rejected_cases_are_the_float32_neighbours():
    cases = eva_harness.rejected_cases(0.0, 1.0, "f32")
    exprs = [c["expr"] for c in cases]
    assert exprs[0] == "Frama_C_float_interval(-FLT_MAX, -1.0e-45f)"    # -2^-149
    assert exprs[1] == "Frama_C_float_interval(1.0000001f, FLT_MAX)"    # 1 + 2^-23
    assert [c["label"] for c in cases[2:]] == ["NaN", "+Inf", "-Inf"]
    # an input without a range: only the special values are rejected
    assert [c["label"] for c in eva_harness.rejected_cases(-math.inf, math.inf, "f64")] == \
        ["NaN", "+Inf", "-Inf"]


def test_generated_pi_step_has_no_undefined_behaviour(tmp_path):
    model, _, _ = _pi()
    [proof] = prove.prove([model], ["f64"], load_config(), find_sources(), tmp_path)
    assert proof.completed
    assert [r.domain for r in proof.runs if r.mode == "ub"] == eva_harness.domains(_pi()[2])
    assert proof.ub_alarms == []
    # the torque command is finite whatever the inputs (NaN and Inf included) and state
    for r in proof.runs:
        assert "out.torque_cmd" not in r.not_finite, r.domain
    summary = prove.summary(proof)
    assert summary["ub_alarms"] == 0 and summary["completed"]


def test_generated_snpi_rbf_exp_needs_no_argument(tmp_path):
    """The SNPI-RBF's Gaussians (25) call the clamp-free 2^k (a float-to-integer
    conversion and a table index) after exp_neg's select maps any argument, NaN
    included, into [0, 50]: Eva must see through that select (inlined selects, the
    equality domain) and report nothing, while every state element is any finite value."""
    model = registry.get("snpi-rbf")
    params = model.params_from_config(load_config())
    source = (GENERATED / model_files(model, "f32")[1]).read_text()
    assert "dynogen_pow2i_nonpos_inline_f32(" in source
    run = prove.run_one(Layout.of(model, params), "f32", params, "accepted", "ub",
                        find_sources(), tmp_path)
    assert run.completed
    assert run.alarms == []
    assert "out.torque_cmd" not in run.not_finite


def test_fault_put_into_a_generated_step_is_found(tmp_path):
    """The status word's flags summed with the SATURATED flag replaced by the largest
    uint32: with ADHESION_LIMITED also set (both are, when the adhesion limit clamps) the
    sum wraps, and Eva must say so on the generated code's own lines."""
    model, params, lay = _pi()
    folder = tmp_path / "c"
    folder.mkdir()
    for name in model_files(model, "f64"):
        shutil.copy(GENERATED / name, folder / name)
    source = folder / model_files(model, "f64")[1]
    text = source.read_text()
    assert text.count("DYNOGEN_STATUS_SATURATED, 0u)") == 1
    source.write_text(text.replace("DYNOGEN_STATUS_SATURATED, 0u)", "4294967295u, 0u)"))
    run = prove.run_one(lay, "f64", params, "accepted", "ub", find_sources(folder),
                        tmp_path / "work")
    assert run.completed
    assert {(a.file, a.kind) for a in run.alarms} == {(source.name, "unsigned_overflow")}


TABLE = """\
Some text.

| id | file | kind | predicate | argument |
|---|---|---|---|---|
| rbf-width | `dynogen_ctrl_f*.c` | is_nan | `¬\\is_NaN(\\div_*(*, st_b_*))` | b >= b_min |
| any-mul | `dynogen_pi_f64.c` | is_nan | `¬\\is_NaN(\\mul_double(*))` | because |
"""


def test_arguments_table_parses_and_covers():
    args = eva_arguments.parse(TABLE)
    assert [a.ident for a in args] == ["rbf-width", "any-mul"]
    div = eva.Alarm("x", 3, "f", "is_nan", "Unknown", "¬\\is_NaN(\\div_float(t1, st_b_2))")
    assert eva_arguments.covering(args, "dynogen_ctrl_f32.c", div).ident == "rbf-width"
    assert eva_arguments.covering(args, "dynogen_pi_f64.c", div) is None
    other = eva.Alarm("x", 3, "f", "is_nan", "Unknown", "¬\\is_NaN(\\div_float(t1, t2))")
    assert eva_arguments.covering(args, "dynogen_ctrl_f32.c", other) is None
    ub = eva.Alarm("x", 3, "f", "index_bound", "Unknown", "j < 129")
    assert eva_arguments.covering(args, "dynogen_ctrl_f32.c", ub) is None
    with pytest.raises(eva_arguments.ArgumentsError):
        eva_arguments.parse(TABLE.replace("| is_nan | `¬\\is_NaN(\\mul", "| index_bound | `¬\\is_NaN(\\mul"))
    with pytest.raises(eva_arguments.ArgumentsError):
        eva_arguments.parse(TABLE + "| x | y | is_nan |\n")


def test_committed_arguments_name_generated_files():
    args = eva_arguments.load(C_SRC / "EVA_ALARMS.md")
    assert args, "c_src/EVA_ALARMS.md has no table of arguments"
    files = [p.name for p in GENERATED.glob("*.c")]
    for a in args:
        assert any(Path(f).match(a.file) for f in files), a


def test_prove_bad_model_exits_2_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["prove", "--model", "no-such-model", "--out", str(out)]) == 2
    assert not out.exists() and list(tmp_path.iterdir()) == []
    assert main(["prove", "--model", "pi", "--c-dir", str(tmp_path / "nope"),
                 "--out", str(out)]) == 2
    assert not out.exists()
    assert "dynogen prove" in capsys.readouterr().err
