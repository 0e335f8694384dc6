"""Bench configuration: the shipped file loads; bad files are refused with a clear message."""
import math
import re
import subprocess
import sys
import tomllib

import pytest

from dynogen.config import ConfigError, default_config_text, load_config, parse_config


def _edit(pattern: str, replacement: str) -> str:
    text = default_config_text()
    new, n = re.subn(pattern, replacement, text, count=1, flags=re.MULTILINE)
    assert n == 1, f"pattern {pattern!r} not found in the default config"
    return new


def test_default_config_holds_the_paper_tables():
    cfg = load_config()
    assert cfg.vehicle.mass == 2100.0 and cfg.vehicle.yaw_inertia == 2549.0
    assert cfg.bench.shaft_stiffness == 14550.0 and cfg.bench.shaft_damping_ratio == 0.005
    assert cfg.controller.kp_initial == 5.0 and cfg.controller.ki_initial == 20.0
    assert cfg.controller.ki_max == math.inf
    assert cfg.controller.rbf_centres[2][5] == -6.1845
    assert len(cfg.controller.rbf_weights) == cfg.controller.rbf_nodes == 6


def test_every_entry_states_a_source_or_an_assumption():
    raw = tomllib.loads(default_config_text())
    entries = [(f"{sec}.{key}", e) for sec, table in raw.items() for key, e in table.items()]
    assert len(entries) > 60
    for name, entry in entries:
        assert ("source" in entry) != ("assumed" in entry), name
        assert entry.get("assumed", "x").strip() and entry.get("source", "x").strip(), name


@pytest.mark.parametrize("pattern, replacement, message", [
    (r"^mass = \{ value = 2100.0", "mass = { value = -5.0", r"vehicle\.mass = -5\.0: expected a value in \(0"),
    (r"^mu_nominal = \{ value = 0.4", "mu_nominal = { value = 1.5", r"tyre\.mu_nominal = 1\.5"),
    (r"^wheelbase = \{ value = 2.624", "wheelbase = { value = 2.7", r"wheelbase = 2\.7 must equal"),
    (r'^mass = \{ value = 2100.0, unit = "kg"', 'mass = { value = 2100.0, unit = "g"', r"unit 'g' given, expected 'kg'"),
    (r"^mass = \{ value = 2100.0", 'mass = { value = "heavy"', r"vehicle\.mass = 'heavy': expected a number"),
    (r"^\[vehicle\]", "[vehicle]\nmas = { value = 1.0, unit = \"kg\", source = \"typo\" }", r"unknown key vehicle\.mas"),
    (r"^mass = .*$", "", r"vehicle\.mass is missing"),
    (r"^rbf_weights = \{ value = \[-0.5646, ", "rbf_weights = { value = [", r"rbf_weights has 5 entries, expected rbf_nodes = 6"),
    (r"^kp_initial = \{ value = 5.0", "kp_initial = { value = 60.0", r"kp_initial = 60\.0 must lie in \[kp_min, kp_max\]"),
    (r"^sample_time = \{ value = 0.0005", "sample_time = { value = 0.00055", r"whole multiple of bench\.plant_step"),
    (r"^encoder_counts_per_rev = \{ value = 131072", "encoder_counts_per_rev = { value = 1.5", r"expected an integer"),
    (r'^eta = \{ value = 0.8, unit = "1", source = "Table III \(neuron learning rate\)" \}', 'eta = { value = 0.8, unit = "1" }', r"exactly one of 'source'"),
])
def test_bad_values_are_refused_naming_key_value_and_expectation(pattern, replacement, message):
    with pytest.raises(ConfigError, match=message):
        parse_config(_edit(pattern, replacement), "bad.toml")


def test_unknown_section_and_broken_toml():
    with pytest.raises(ConfigError, match=r"unknown section \[tyres\]"):
        parse_config(default_config_text() + "\n[tyres]\n", "bad.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        parse_config("[vehicle\nmass = 1", "bad.toml")


def test_cli_bad_config_exits_2_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(_edit(r"^mu_nominal = \{ value = 0.4", "mu_nominal = { value = 0.0"))
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "dynogen", "simulate", "--scenario", "dlc",
                           "--config", str(bad), "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "tyre.mu_nominal = 0.0" in proc.stderr
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [bad]
