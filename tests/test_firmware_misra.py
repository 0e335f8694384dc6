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
from dynogen.verify.pil import default_c_dirs

ROOT = Path(__file__).resolve().parents[1]
FW = ROOT / "firmware_stub"
GEN_DIR = Path(os.environ.get("DYNOGEN_FW_GEN_DIR") or default_c_dirs()[1])


@pytest.mark.parametrize("name", [m.name for m in registry.speed_controllers()])
def test_firmware_is_misra_clean(tmp_path, name):
    """Built for each registered speed controller (its fw_model.h), all four
    configurations."""
    prefix = registry.get(name).c_prefix
    report = tmp_path / "misra.json"
    r = subprocess.run([sys.executable, str(FW / "misra" / "check_misra.py"), "--gen-dir",
                        str(GEN_DIR), "--model", prefix, "--json", str(report)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "0 findings" in r.stdout and f"models: {prefix})" in r.stdout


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
