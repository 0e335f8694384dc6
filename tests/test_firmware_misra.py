"""MISRA C:2012 (cppcheck addon) over firmware_stub/: no finding outside the listed
deviations, and the deviations list is complete and justified."""
from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from dynogen import registry
from dynogen.config import load_config
from dynogen.verify.pil import default_c_dirs, firmware_vars

ROOT = Path(__file__).resolve().parents[1]
FW = ROOT / "firmware_stub"
GEN_DIR = Path(os.environ.get("DYNOGEN_FW_GEN_DIR") or default_c_dirs()[1])


@pytest.mark.parametrize("name", [registry.DEFAULT, "snpi-rbf-ff"])
def test_firmware_is_misra_clean(tmp_path, name):
    """Built for the default speed controller and for the one with a sixth input (its
    fw_model.h), all four configurations. The firmware's text is the same for every
    speed controller but the names fw_model.h maps (the generated C is the code
    generation's MISRA gate's), so two stand for all; the other models' branches are
    checked below."""
    prefix = registry.get(name).c_prefix
    report = tmp_path / "misra.json"
    r = subprocess.run([sys.executable, str(FW / "misra" / "check_misra.py"), "--gen-dir",
                        str(GEN_DIR), "--model", prefix, "--json", str(report)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 findings" in r.stdout and f"models: {prefix})" in r.stdout


def _spec(model) -> str:
    """check_misra.py's --model argument: the prefix and the Makefile's model variables."""
    make_vars = firmware_vars(model, model.params_from_config(load_config()))
    return ",".join([make_vars.pop("MODEL")] + [f"{k}={v}" for k, v in make_vars.items()])


def test_firmware_is_misra_clean_for_other_models(tmp_path):
    """The PIL build of models that are no speed controllers (no speed sensor, the period
    given by the build, with and without the status output): the toy low-pass of
    tests/data and its variant without status, generated here."""
    import dataclasses
    import importlib.util
    from dynogen.codegen import generate
    spec = importlib.util.spec_from_file_location("toy_lowpass_misra",
                                                  ROOT / "tests" / "data" / "toy_lowpass.py")
    toy = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = toy
    spec.loader.exec_module(toy)

    def step_without_status(state, inputs, p, ops):
        state, out = toy.step(state, inputs, p, ops)
        return state, {"y": out["y"]}
    plain = dataclasses.replace(toy.MODEL, name="toy-plain", c_prefix="toy_plain",
                                outputs=toy.OUTPUTS[:1], status_bits=(), step=step_without_status)
    gen = tmp_path / "c"
    gen.mkdir()
    generate.write_files(generate.generate(load_config(), [toy.MODEL, plain]).files, gen)
    specs = [_spec(toy.MODEL), _spec(plain)]
    assert specs == ["toy_lowpass,ROLE=model,STATUS=1,PERIOD_US=500",
                     "toy_plain,ROLE=model,STATUS=0,PERIOD_US=500"]
    r = subprocess.run([sys.executable, str(FW / "misra" / "check_misra.py"), "--gen-dir",
                        str(gen), *[a for x in specs for a in ("--model", x)]],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 findings" in r.stdout and "models: toy_lowpass, toy_plain)" in r.stdout


def test_deviations_have_rule_place_and_reason():
    text = (FW / "MISRA_DEVIATIONS.md").read_text()
    rows = [ln for ln in text.splitlines()
            if re.match(r"^\|\s*(Rule |Dir )?\d+\.\d+", ln)]
    assert len(rows) >= 2
    for row in rows:
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert len(cells) == 3 and all(cells), row
        for place in cells[1].split(","):
            place = place.split(":")[0].strip("` ")
            assert (FW / place).is_file(), f"deviation names a missing file: {row}"
        assert len(cells[2]) > 40, f"deviation without a real reason: {row}"
