"""Configurations as users write them: a partial file layered over the shipped bench.toml,
`--set SECTION.KEY=VALUE` on the command line, undecodable files refused naming the file,
and the merged configuration with its sha256 in each command's JSON."""
import hashlib
import json
import math
import tomllib

import pytest

from dynogen.cli import build_parser, main
from dynogen.config import ConfigError, default_config_text, load_config, parse_config
from dynogen.config.loader import parse_layered
from dynogen.config.schema import SECTION_TYPES

KP = 'kp_max = { value = 40.0, unit = "N*m*s/rad" }'


def _write(tmp_path, name, data):
    path = tmp_path / name
    (path.write_bytes if isinstance(data, bytes) else path.write_text)(data)
    return path


def test_a_partial_file_changes_only_what_it_gives(tmp_path):
    shipped = load_config()
    cfg = load_config(_write(tmp_path, "part.toml", f"[controller]\n{KP}\n"))
    assert cfg.controller.kp_max == 40.0
    assert cfg.controller.kp_initial == shipped.controller.kp_initial
    assert cfg.vehicle == shipped.vehicle and cfg.bench == shipped.bench
    # the merged text says where the value came from and reads back to the same configuration
    merged = tomllib.loads(cfg.source_text)
    assert merged["controller"]["kp_max"] == {"value": 40.0, "unit": "N*m*s/rad",
                                              "source": str(tmp_path / "part.toml")}
    assert merged["controller"]["kp_min"]["source"] == "Table III"
    assert parse_config(cfg.source_text) == cfg
    again = load_config(_write(tmp_path, "again.toml", cfg.source_text))
    assert again == cfg and again.source_text == cfg.source_text


def test_an_entry_is_replaced_whole_and_keeps_its_checks():
    # a vector entry replaced whole: the new list, not a merge with the shipped one
    cfg = parse_layered('[controller]\nrbf_nodes = { value = 2, unit = "1" }\n'
                        'rbf_base_widths = { value = [1.0, 2.0], unit = "1" }\n'
                        'rbf_weights = { value = [0.5, 0.25], unit = "1" }\n'
                        'rbf_centres = { value = [[0.0, 1.0], [0.0, 1.0], [0.0, 1.0]], unit = "1" }\n',
                        "nodes.toml")
    assert cfg.controller.rbf_base_widths == (1.0, 2.0) and cfg.controller.rbf_nodes == 2
    # the unit is still checked, the cross-key rules still apply, both naming the key
    with pytest.raises(ConfigError, match=r"part\.toml: controller\.kp_max: unit 'N\*m' given"):
        parse_layered('[controller]\nkp_max = { value = 40.0, unit = "N*m" }\n', "part.toml")
    with pytest.raises(ConfigError, match=r"part\.toml: controller\.rbf_base_widths has 6 entries, expected rbf_nodes = 2"):
        parse_layered('[controller]\nrbf_nodes = { value = 2, unit = "1" }\n', "part.toml")
    with pytest.raises(ConfigError, match=r"part\.toml: controller\.kp_max = 40\.0: expected an inline table"):
        parse_layered("[controller]\nkp_max = 40.0\n", "part.toml")
    with pytest.raises(ConfigError, match="exactly one of 'source'"):
        parse_layered('[controller]\nkp_max = { value = 4.0, unit = "N*m*s/rad", source = "a", '
                      'assumed = "b" }\n', "part.toml")


@pytest.mark.parametrize("text, message", [
    ("[tyres]\n", r"part\.toml: unknown section \[tyres\]"),
    ('[controller]\nkp_maxx = { value = 1.0, unit = "1" }\n', r"unknown key controller\.kp_maxx"),
    ("controller = 3\n", r"\[controller\] must be a table"),
])
def test_unknown_names_are_refused_naming_them(text, message):
    with pytest.raises(ConfigError, match=message):
        parse_layered(text, "part.toml")


def test_set_overrides_values_in_the_shipped_unit_after_the_file(tmp_path):
    part = _write(tmp_path, "part.toml", f"[controller]\n{KP}\n")
    cfg = load_config(part, ["controller.kp_max=45", "bench.encoder_counts_per_rev=4096",
                             "controller.rbf_weights=[1, 2, 3, 4, 5, 6]", "controller.kp_max=44.5"])
    assert cfg.controller.kp_max == 44.5                      # the last one given wins
    assert cfg.bench.encoder_counts_per_rev == 4096
    assert cfg.controller.rbf_weights == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0)
    entry = tomllib.loads(cfg.source_text)["controller"]["kp_max"]
    assert entry == {"value": 44.5, "unit": "N*m*s/rad", "source": "--set"}
    assert load_config(None, ["controller.ki_max=inf"]).controller.ki_max == math.inf


@pytest.mark.parametrize("item, message", [
    ("controller.kp_max=-1", r"--set controller\.kp_max=-1: controller\.kp_max = -1\.0: expected a value in \[0\.0"),
    ("controller.kp_max=nan", r"controller\.kp_max = nan: expected a number"),
    ("controller.kp_max=abc", r"--set controller\.kp_max=abc: 'abc' is not one TOML value"),
    ("controller.kp_max", r"expected SECTION\.KEY=VALUE"),
    ("kp_max=1", r"expected SECTION\.KEY=VALUE"),
    ("controller.kpmax=1", r"unknown key controller\.kpmax"),
    ("control.kp_max=1", r"unknown section \[control\]"),
    ("controller.kp_max=1\nx = 2", r"is not one TOML value"),
    ('controller.kp_max={ value = 1, unit = "1" }', r"not a table"),
    ("bench.encoder_counts_per_rev=1.5", r"bench\.encoder_counts_per_rev = 1\.5: expected an integer"),
    ("controller.kp_initial=60", r"--set: controller\.kp_initial = 60\.0 must lie in \[kp_min, kp_max\]"),
])
def test_bad_set_values_are_refused_naming_the_key(item, message):
    with pytest.raises(ConfigError, match=message):
        load_config(None, [item])


def test_source_text_is_the_file_when_it_gives_everything():
    assert load_config().source_text == default_config_text()
    full = default_config_text().replace("value = 2100.0", "value = 2000.0")
    cfg = parse_layered(full, "full.toml")
    assert cfg.source_text == full and cfg.vehicle.mass == 2000.0


@pytest.mark.parametrize("data, message", [
    (b"\xff\xfe\x00\x01", "starts with a UTF-16 LE byte-order mark"),
    (b"\xef\xbb\xbf[controller]\n", "starts with a UTF-8 byte-order mark"),
    (b"[controller]\n# caf\xe9\n", r"not UTF-8 text: byte 0xe9 at offset 18 \(line 2\)"),
    (b"[controller\n", r"not valid TOML: .*line 1.*: \[controller"),
    (b"[controller]\n[controller]\n", r"not valid TOML: Cannot declare \('controller',\) twice .*: \[controller\]"),
])
def test_undecodable_files_are_refused_naming_the_file(tmp_path, data, message):
    path = _write(tmp_path, "bad.toml", data)
    with pytest.raises(ConfigError, match=message) as err:
        load_config(path)
    assert str(err.value).startswith(f"{path}: ")


def test_every_command_with_config_takes_set():
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    with_config = {name for name, p in sub.choices.items()
                   if any("--config" in a.option_strings for a in p._actions)}
    assert {"models", "simulate", "codegen", "verify", "pil", "sil", "fmu", "a2l"} <= with_config
    for name in with_config:
        opts = {o for a in sub.choices[name]._actions for o in a.option_strings}
        assert "--set" in opts, name


def test_cli_non_utf8_config_exits_2_without_traceback(tmp_path, capsys):
    bad = _write(tmp_path, "bin.toml", b"\xff\xfe\x00\x01")
    assert main(["simulate", "--scenario", "dlc", "--config", str(bad), "--out",
                 str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert f"{bad}: starts with a UTF-16 LE byte-order mark" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bin.toml"]


def test_cli_set_out_of_range_exits_2_writing_nothing(tmp_path, capsys):
    assert main(["simulate", "--scenario", "dlc", "--duration", "0.05", "--no-plots",
                 "--set", "controller.kp_max=-1", "--out", str(tmp_path / "o")]) == 2
    assert "controller.kp_max = -1.0" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_simulate_records_the_merged_configuration_and_its_hash(tmp_path):
    part = _write(tmp_path, "part.toml", f"[controller]\n{KP}\n")
    out = tmp_path / "o"
    assert main(["simulate", "--scenario", "dlc", "--duration", "0.05", "--no-plots", "--config",
                 str(part), "--set", "controller.kp_initial=4", "--out", str(out)]) == 0
    rec = json.loads((out / "metrics.json").read_text())["config"]
    assert rec["file"] == str(part) and rec["set"] == ["controller.kp_initial=4"]
    assert rec["sha256"] == hashlib.sha256(rec["toml"].encode()).hexdigest()
    cfg = parse_config(rec["toml"])                 # a complete configuration on its own
    assert cfg.controller.kp_max == 40.0 and cfg.controller.kp_initial == 4.0
    assert rec["sha256"] == hashlib.sha256(load_config(part, ["controller.kp_initial=4"])
                                           .source_text.encode()).hexdigest()


def test_pil_notes_c_generated_from_another_configuration(tmp_path, capsys):
    from dynogen.commands import configuration, pil
    cfg = load_config(None, ["controller.kp_initial=4"])
    sha = configuration.sha256(cfg)
    (tmp_path / "manifest.json").write_text(json.dumps({"config_sha256": sha}))
    pil._warn_other_config(tmp_path, sha)
    assert capsys.readouterr().err == ""
    pil._warn_other_config(tmp_path, configuration.sha256(load_config()))
    assert "was generated from another configuration" in capsys.readouterr().err
