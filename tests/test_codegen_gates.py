"""Quality gates on the committed C (c_src/ and c_src/generated/) of every registered model.

- gcc, clang and arm-none-eabi-gcc (Cortex-M4F f32, Cortex-M7 f64) with -std=c99
  -ffp-contract=off -fno-fast-math and the full warning set as errors; every header
  compiles on its own;
- no heap, stdio, exit/abort or libm symbol in any object, and each model's API linked
  alone (section garbage collection) references nothing outside our code but
  memcpy/memset;
- cppcheck 2.10's MISRA C:2012 addon with the project's rule texts over every model's
  C at once: zero findings (the deviations file lists none);
- negative controls: each gate rejects code that breaks it.
A missing tool fails the test (compilers.ToolMissing), it is never skipped.
"""
from __future__ import annotations

from pathlib import Path

import pytest

from dynogen import registry
from dynogen.codegen import compilers as C
from dynogen.codegen.generate import file_names

MODELS = registry.models()


def _all_sources(precisions):
    return C.controller_sources(precisions, models=MODELS)


def test_every_registered_model_has_committed_c():
    for model in MODELS:
        for p in model.precisions:
            for name in file_names(model, p):
                assert (C.GENERATED / name).is_file(), f"{model.name}: {name} not in c_src/generated"


@pytest.mark.parametrize("name", sorted(C.TARGETS))
def test_compiles_warning_free_and_references_no_forbidden_symbol(name, tmp_path):
    target = C.TARGETS[name]
    objects = C.compile_objects(target, _all_sources(target.precisions), tmp_path,
                                C.include_flags(), C.SECTION_FLAGS)
    for header in [C.C_SRC / h for h in C.HAND_WRITTEN_HEADERS] + \
            [h for m in MODELS for h in C.model_headers(m, target.precisions)]:
        C.check_header(target, header, tmp_path, C.include_flags())
    assert C.check_symbols(target, objects) == []
    def stem(obj):                        # compile_objects names them <target>-<source stem>.o
        return obj.stem[len(target.name) + 1:]
    hand = [o for o in objects if stem(o) in {Path(s).stem for s in C.HAND_WRITTEN_SOURCES}]
    for model in MODELS:
        precs = [p for p in target.precisions if p in model.precisions]
        if not precs:
            continue
        stems = {Path(s).stem for s in C.model_sources(model, precs)}
        own = [o for o in objects if stem(o) in stems]
        roots = [r for p in precs for r in C.api_symbols(model, p)]
        assert C.check_linked(target, hand + own, roots, tmp_path / f"linked-{model.c_prefix}.o") == [], \
            model.name


@pytest.mark.parametrize("model", MODELS, ids=lambda m: m.name)
def test_f32_variant_is_single_precision_only(model):
    if "f32" not in model.precisions:
        return
    for name in file_names(model, "f32"):
        text = (C.GENERATED / name).read_text()
        assert "float64_t" not in text and "double" not in text, name
    for line in (C.GENERATED / file_names(model, "f32")[1]).read_text().splitlines():
        code = line.split("/*")[0]
        for tok in code.replace("(", " ").replace(")", " ").replace(",", " ").replace(";", " ").split():
            if tok[:1].isdigit() and "." in tok:
                assert tok.endswith("f"), f"untyped literal {tok!r} in: {line}"


def test_gates_reject_bad_code(tmp_path):
    host = C.TARGETS["gcc"]
    promo = tmp_path / "promo.c"
    promo.write_text("float f(float x);\nfloat f(float x)\n{\n    return x * 2.5;\n}\n")
    with pytest.raises(C.BuildError, match="double-promotion|conversion"):
        C.compile_objects(host, [promo], tmp_path / "o1")
    libm = tmp_path / "libm.c"
    libm.write_text("#include <math.h>\n#include <stdlib.h>\n"
                    "double f(double x);\ndouble f(double x)\n{\n"
                    "    double *p = (double *)malloc(sizeof(double));\n"
                    "    double r = exp(x) + ((p != NULL) ? 1.0 : 0.0);\n    free(p);\n"
                    "    return r;\n}\n")
    objects = C.compile_objects(host, [libm], tmp_path / "o2", (), C.SECTION_FLAGS)
    problems = " ".join(C.check_symbols(host, objects))
    assert "exp" in problems and "malloc" in problems and "free" in problems
    assert C.check_linked(host, objects, ["f"], tmp_path / "l.o")


def test_misra_addon_zero_findings(tmp_path):
    sources = _all_sources(("f64", "f32"))
    findings = C.run_misra(sources, tmp_path, C.include_flags())
    deviations = {(d["rule"], d["place"]) for d in C.deviations()}
    open_findings = [f for f in findings if (f.rule.replace("misra-c2012-", ""), f.file) not in deviations]
    assert open_findings == [], "\n".join(map(str, open_findings))


def test_misra_gate_finds_violations_with_rule_texts(tmp_path):
    bad = tmp_path / "bad.c"
    bad.write_text("#define UNUSED_MACRO 1\n"
                   "int g(int x);\n"
                   "int g(int x)\n{\n    if (x > 010) {\n        return 1;\n    }\n    return 0;\n}\n")
    findings = C.run_misra([bad], tmp_path / "work")
    rules = {f.rule for f in findings}
    assert {"misra-c2012-7.1", "misra-c2012-15.5", "misra-c2012-2.5"} <= rules, findings
    texts = {f.rule: f.text for f in findings}
    assert texts["misra-c2012-7.1"] == "No octal constants."       # our paraphrase, not a number


def test_rule_text_file_covers_every_rule_the_addon_checks():
    import subprocess
    import sys
    proc = subprocess.run([sys.executable, str(C.misra_addon_path()), f"--rule-texts={C.RULE_TEXTS}",
                           "--verify-rule-texts"], capture_output=True, text=True)
    assert "Rule texts are correct." in proc.stdout, proc.stdout + proc.stderr


def test_deviations_file_is_well_formed():
    text = C.DEVIATIONS.read_text()
    assert "| Rule | Place | Reason |" in text
    for d in C.deviations():
        assert d["reason"] and d["place"] and d["rule"]
    generated = [d for d in C.deviations() if d["place"].startswith("generated")]
    assert generated == [], "target: no deviation in generated code"


def test_flags_are_the_documented_ones():
    assert C.BASE_FLAGS[:4] == ("-std=c99", "-ffp-contract=off", "-fno-fast-math", "-fno-math-errno")
    for flag in ("-Wall", "-Wextra", "-Wpedantic", "-Wconversion", "-Wdouble-promotion", "-Wshadow",
                 "-Wcast-qual", "-Wstrict-prototypes", "-Wmissing-prototypes", "-Werror"):
        assert flag in C.WARNING_FLAGS
    assert set(C.CORTEX_M4F_FLAGS) >= {"-mcpu=cortex-m4", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard"}
    assert set(C.CORTEX_M7_FLAGS) >= {"-mcpu=cortex-m7", "-mfpu=fpv5-d16", "-mfloat-abi=hard"}
    assert Path(C.RULE_TEXTS).is_file()
