"""Adding a model is one Python module plus one registry entry: a toy low-pass written
outside the project goes through codegen, the strict compiler gates, MISRA and verify.

The module (tests/data/toy_lowpass.py, the README's recipe) is copied into a temporary
folder and registered through DYNOGEN_MODELS, so no file of the project knows of it.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from dynogen.codegen import compilers as C

TOY = Path(__file__).parent / "data" / "toy_lowpass.py"


@pytest.fixture(scope="module")
def toy(tmp_path_factory):
    """(environment with the toy registered, folder of its generated C)."""
    root = tmp_path_factory.mktemp("toy")
    shutil.copy(TOY, root / "my_lowpass.py")
    env = dict(os.environ, PYTHONPATH=str(root), DYNOGEN_MODELS="my_lowpass:MODEL")
    out = root / "c"
    proc = subprocess.run([sys.executable, "-m", "dynogen", "codegen", "--model", "toy-lowpass",
                           "--out", str(out)], env=env, capture_output=True, text=True,
                          timeout=120, cwd=root)
    assert proc.returncode == 0, proc.stderr
    return env, root, out


def _cli(env, cwd, *args, timeout=600):
    return subprocess.run([sys.executable, "-m", "dynogen", *args], env=env, capture_output=True,
                          text=True, timeout=timeout, cwd=cwd)


def test_the_registered_toy_is_listed(toy):
    env, root, _ = toy
    proc = _cli(env, root, "models", "--json")
    assert proc.returncode == 0, proc.stderr
    models = {m["name"]: m for m in json.loads(proc.stdout)}
    assert "snpi-rbf" in models and "toy-lowpass" in models
    assert [s["name"] for s in models["toy-lowpass"]["inputs"]] == ["u"]


def test_the_toy_is_unknown_without_its_entry(tmp_path):
    env = {k: v for k, v in os.environ.items() if k != "DYNOGEN_MODELS"}
    proc = _cli(env, tmp_path, "codegen", "--model", "toy-lowpass", "--out", str(tmp_path / "c"))
    assert proc.returncode == 2 and "unknown model 'toy-lowpass'" in proc.stderr
    assert not (tmp_path / "c").exists()


def test_codegen_writes_the_toy_files(toy):
    _, _, out = toy
    names = {p.name for p in out.iterdir()}
    assert names == {f"toy_lowpass{s}_{p}.{e}" for p in ("f64", "f32")
                     for s, e in (("", "h"), ("", "c"), ("_params", "c"))} | {"manifest.json"}
    man = json.loads((out / "manifest.json").read_text())
    assert list(man["models"]) == ["toy-lowpass"]
    assert "my_lowpass.py" in man["models"]["toy-lowpass"]["model_sources"]
    text = (out / "toy_lowpass_f64.c").read_text()
    assert "my_lowpass.step line" in text and "#define" not in text


@pytest.mark.parametrize("target", ["gcc", "clang", "cortex-m4f", "cortex-m7"])
def test_strict_compilers_accept_the_toy(toy, tmp_path, target):
    _, _, out = toy
    t = C.TARGETS[target]
    sources = [C.C_SRC / name for name in C.HAND_WRITTEN_SOURCES] + sorted(out.glob("*.c"))
    objects = C.compile_objects(t, sources, tmp_path, C.include_flags(out))   # -Werror
    assert C.check_symbols(t, objects) == []
    for header in sorted(out.glob("*.h")):
        C.check_header(t, header, tmp_path, C.include_flags(out))


def test_misra_finds_nothing_in_the_toy(toy, tmp_path):
    _, _, out = toy
    sources = [C.C_SRC / name for name in C.HAND_WRITTEN_SOURCES] + sorted(out.glob("*.c"))
    findings = C.run_misra(sources, tmp_path, C.include_flags(out))
    assert findings == [], "\n".join(map(str, findings))


def test_verify_finds_the_toy_bit_identical(toy):
    env, root, out = toy
    proc = _cli(env, root, "verify", "--model", "toy-lowpass", "--quick", "--c-dir", str(out),
                "--out", str(root / "verify"))
    assert proc.returncode == 0, proc.stdout + proc.stderr
    report = json.loads((root / "verify" / "verify.json").read_text())
    text = json.dumps(report)
    assert "toy-lowpass" in text
    assert "EQUIVALENT" in (root / "verify" / "report.md").read_text()
