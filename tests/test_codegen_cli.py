"""`dynogen codegen`: options, output, and failure without partial output."""
from __future__ import annotations

import json

import pytest

from dynogen import cli
from dynogen.config import default_config_text

F64 = {"dynogen_ctrl_f64.h", "dynogen_ctrl_f64.c", "dynogen_ctrl_params_f64.c"}
F32 = {"dynogen_ctrl_f32.h", "dynogen_ctrl_f32.c", "dynogen_ctrl_params_f32.c"}


def _names(folder):
    return {p.name for p in folder.iterdir()} if folder.exists() else set()


def test_help_explains_every_option(capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["codegen", "--help"])
    assert exc.value.code == 0
    text = capsys.readouterr().out
    for opt in ("--config", "--precision", "--out", "f64", "f32", "all", "manifest.json",
                "byte-identical", "nothing is written"):
        assert opt in text, opt


def test_codegen_is_a_registered_command():
    assert "codegen" in cli.COMMANDS


def test_writes_one_precision(tmp_path, capsys):
    out = tmp_path / "out" / "nested"
    assert cli.main(["codegen", "--precision", "f32", "--out", str(out)]) == 0
    assert _names(out) == F32 | {"manifest.json"}
    man = json.loads((out / "manifest.json").read_text())
    assert man["precisions"] == ["f32"] and set(man["files"]) == F32
    assert "dynogen_ctrl_step_f32" in capsys.readouterr().out


def test_bad_config_exits_2_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(default_config_text().replace('eta = { value = 0.8,', 'eta = { value = 8.0,'))
    out = tmp_path / "out"
    assert cli.main(["codegen", "--config", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "configuration error" in err and "controller.eta" in err
    assert not out.exists()
    assert cli.main(["codegen", "--config", str(tmp_path / "missing.toml"), "--out", str(out)]) == 2
    assert not out.exists()


def test_unwritable_out_fails_cleanly(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    for target in (blocker / "sub", blocker):
        assert cli.main(["codegen", "--precision", "f64", "--out", str(target)]) == 1
        err = capsys.readouterr().err
        assert "cannot write to" in err and "nothing written" in err
    assert blocker.read_text() == "not a folder"
    assert _names(tmp_path) == {"a_file"}


def test_no_half_written_output(tmp_path, capsys):
    """A target name taken by a folder: the check happens before any file is moved."""
    out = tmp_path / "out"
    (out / "dynogen_ctrl_params_f64.c").mkdir(parents=True)
    (out / "dynogen_ctrl_f64.h").write_text("old")
    assert cli.main(["codegen", "--precision", "f64", "--out", str(out)]) == 1
    assert "not a regular file" in capsys.readouterr().err
    assert (out / "dynogen_ctrl_f64.h").read_text() == "old"
    assert _names(out) == {"dynogen_ctrl_params_f64.c", "dynogen_ctrl_f64.h"}


def test_overwrites_previous_output(tmp_path):
    out = tmp_path / "out"
    assert cli.main(["codegen", "--out", str(out)]) == 0
    first = {n: (out / n).read_bytes() for n in _names(out)}
    (out / "dynogen_ctrl_f64.c").write_text("edited")
    assert cli.main(["codegen", "--out", str(out)]) == 0
    assert {n: (out / n).read_bytes() for n in _names(out)} == first
    assert _names(out) == F64 | F32 | {"manifest.json"}


def test_one_precision_removes_the_other_precisions_stale_files(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["codegen", "--out", str(out)]) == 0
    (out / "notes.txt").write_text("kept")
    capsys.readouterr()
    assert cli.main(["codegen", "--precision", "f64", "--out", str(out)]) == 0
    assert _names(out) == F64 | {"manifest.json", "notes.txt"}
    assert set(json.loads((out / "manifest.json").read_text())["files"]) == F64
    printed = capsys.readouterr().out
    assert all(f"removed {out / name}" in printed for name in F32)


def test_unknown_precision_is_a_usage_error(tmp_path):
    with pytest.raises(SystemExit) as exc:
        cli.main(["codegen", "--precision", "f16", "--out", str(tmp_path / "o")])
    assert exc.value.code == 2
    assert not (tmp_path / "o").exists()
