"""Campaign files, case derivation, the results store and the report's statistics
(`dynogen.campaign`), without running the bench."""
from __future__ import annotations

import json
import math
import random
import statistics
import textwrap

import numpy as np
import pytest

from dynogen.cli import main
from dynogen.config import load_config
from dynogen.campaign import cases, executable, report
from dynogen.campaign.spec import CampaignError, parse_campaign
from dynogen.campaign.store import Store

GOOD = """\
[campaign]
name = "t"
scenarios = ["dlc", "split-mu"]
controllers = ["pi", "smc", "snpi-rbf"]
duration = 0.5
[grid]
"tyre.mu_nominal" = [0.3, 0.6]
"vehicle.cg_height" = [0.6, 0.7, 0.8]
[random]
seed = 5
samples = 4
"vehicle.mass" = { distribution = "uniform", low = 1700.0, high = 2600.0 }
"bench.encoder_counts_per_rev" = { distribution = "log-uniform", low = 4096, high = 131072 }
"controller.kp_initial" = { distribution = "normal", mean = 5.0, std = 2.0, low = 1.0, high = 9.0 }
"""


def _parse(text):
    return parse_campaign(textwrap.dedent(text), "c.toml")


def test_cases_cover_every_combination_in_order():
    c = _parse(GOOD)
    assert cases.n_cases(c) == 2 * 3 * (2 * 3 * 4)
    all_cases = cases.all_cases(c)
    # the first cases cover every scenario and controller
    assert [(x.scenario, x.controller) for x in all_cases[:6]] == [
        (s, k) for s in ("dlc", "split-mu") for k in ("pi", "smc", "snpi-rbf")]
    combos = {(dict(x.values)["tyre.mu_nominal"], dict(x.values)["vehicle.cg_height"])
              for x in all_cases}
    assert combos == {(m, h) for m in (0.3, 0.6) for h in (0.6, 0.7, 0.8)}
    keyed = {(x.scenario, x.controller, x.values) for x in all_cases}
    assert len(keyed) == len(all_cases)
    for x in all_cases:
        v = dict(x.values)
        assert 1700.0 <= v["vehicle.mass"] <= 2600.0
        assert isinstance(v["bench.encoder_counts_per_rev"], int)
        assert 4096 <= v["bench.encoder_counts_per_rev"] <= 131072
    # the normal draws of Kp0, clipped to [1, 9]: every case takes one of the 4 samples'
    # values, recomputed here from the documented recipe
    want = {min(9.0, max(1.0, statistics.NormalDist(5.0, 2.0).inv_cdf(
        random.Random(f"5:controller.kp_initial:{k}").random()))) for k in range(4)}
    assert {dict(x.values)["controller.kp_initial"] for x in all_cases} == want
    with pytest.raises(IndexError):
        cases.case(c, cases.n_cases(c))


def test_draws_follow_the_documented_recipe_and_not_the_key_order():
    c = _parse(GOOD)
    # reorder the random keys: every key keeps its draws
    swapped = GOOD.replace('"vehicle.mass" = { distribution = "uniform", low = 1700.0, high = 2600.0 }\n', "")
    swapped += '"vehicle.mass" = { distribution = "uniform", low = 1700.0, high = 2600.0 }\n'
    d = _parse(swapped)
    for i in range(0, cases.n_cases(c), 7):
        assert dict(cases.case(c, i).values) == dict(cases.case(d, i).values)
    # sample 2 of the mass: u from random.Random("5:vehicle.mass:2")
    u = random.Random("5:vehicle.mass:2").random()
    assert dict(cases.variation(c, 2))["vehicle.mass"] == 1700.0 + 900.0 * u
    u = random.Random("5:controller.kp_initial:3").random()
    want = min(9.0, max(1.0, statistics.NormalDist(5.0, 2.0).inv_cdf(u)))
    assert dict(cases.variation(c, 3))["controller.kp_initial"] == want


def test_distributions_of_many_draws():
    c = _parse("""\
        [campaign]
        name = "d"
        scenarios = ["dlc"]
        controllers = ["pi"]
        [random]
        seed = 1
        samples = 4000
        "vehicle.mass" = { distribution = "uniform", low = 1000.0, high = 3000.0 }
        "tyre.longitudinal_stiffness" = { distribution = "log-uniform", low = 1000.0, high = 100000.0 }
        "vehicle.cg_height" = { distribution = "normal", mean = 0.7, std = 0.1 }
        """)
    vals = [dict(cases.variation(c, v)) for v in range(4000)]
    mass = np.array([v["vehicle.mass"] for v in vals])
    logk = np.log10([v["tyre.longitudinal_stiffness"] for v in vals])
    h = np.array([v["vehicle.cg_height"] for v in vals])
    # uniform on [1000, 3000]: mean 2000, sd 577; the mean of 4000 within 4 standard errors
    assert abs(mass.mean() - 2000.0) < 4 * 577.0 / math.sqrt(4000)
    assert mass.min() >= 1000.0 and mass.max() <= 3000.0
    assert abs(logk.mean() - 4.0) < 4 * (2.0 / math.sqrt(12)) / math.sqrt(4000)
    assert abs(h.mean() - 0.7) < 4 * 0.1 / math.sqrt(4000)
    assert abs(h.std() - 0.1) < 0.01


def test_case_configuration_is_the_base_with_the_values():
    c = _parse(GOOD)
    cs = cases.case(c, 17)
    cfg = cases.case_config(c, cs)
    base = load_config()
    v = dict(cs.values)
    assert cfg.vehicle.mass == v["vehicle.mass"]
    assert cfg.tyre.mu_nominal == v["tyre.mu_nominal"]
    assert cfg.bench.encoder_counts_per_rev == v["bench.encoder_counts_per_rev"]
    assert cfg.controller.kp_initial == v["controller.kp_initial"]
    assert cfg.vehicle.yaw_inertia == base.vehicle.yaw_inertia
    assert cfg.controller.rbf_centres == base.controller.rbf_centres
    assert cfg.controller.ki_max == math.inf
    # derived again: the same text
    assert cases.case_config(c, cases.case(_parse(GOOD), 17)).source_text == cfg.source_text


BAD = [
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\nspeed = 3\n', "campaign.speed"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["nope"]\n', "'nope'"),
    ('[campaign]\nname = "x"\nscenarios = ["moon"]\ncontrollers = ["pi"]\n', "'moon'"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[grid]\n"vehicle.masss" = [1.0]\n',
     "grid.vehicle.masss"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[grid]\n"tyre.mu_nominal" = [0.4, 1.5]\n',
     "tyre.mu_nominal = 1.5"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[set]\n"controller.kp_max" = 10.0\n'
     '[grid]\n"controller.kp_initial" = [5.0, 20.0]\n', "controller.kp_initial = 20.0"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[random]\nsamples = 3\n'
     '"vehicle.mass" = { distribution = "uniform", low = 3000.0, high = 2000.0 }\n', "random.vehicle.mass"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[random]\nsamples = 3\n'
     '"vehicle.mass" = { distribution = "beta", low = 1.0, high = 2.0 }\n', "random.vehicle.mass.distribution"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[random]\n'
     '"vehicle.mass" = { distribution = "uniform", low = 1.0, high = 2.0 }\n', "random.samples"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[lists]\n"vehicle.mass" = [1.0, 2.0]\n'
     '"tyre.mu_nominal" = [0.4]\n', "[lists]"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[grid]\n'
     '"bench.encoder_counts_per_rev" = [4096.5]\n', "grid.bench.encoder_counts_per_rev"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[grid]\n'
     '"controller.rbf_weights" = [1.0]\n', "controller.rbf_weights"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[metrics]\nkeep = ["speed"]\n',
     "metrics.keep"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[criteria]\n'
     'load_error_rms_nm = { below = 1.0 }\n', "criteria.load_error_rms_nm"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\nduration = -1.0\n', "campaign.duration"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\nbase_config = "missing.toml"\n',
     "campaign.base_config"),
    ('[campaign]\nname = "x"\nscenarios = ["dlc"]\ncontrollers = ["pi"]\n[faults]\nencoder = true\n', "[faults]"),
    ('[campaign\nname = "x"\n', "not valid TOML"),
]


@pytest.mark.parametrize("text,key", BAD, ids=[k for _t, k in BAD])
def test_bad_campaign_file_exits_2_naming_the_key(tmp_path, capsys, text, key):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    out = tmp_path / "out"
    assert main(["campaign", "run", str(f), "--out", str(out), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert key in err, err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]
    assert main(["campaign", "rerun", str(f), "--case", "0", "--out", str(out)]) == 2
    assert not out.exists()


def test_bad_options_exit_2(tmp_path, capsys):
    f = tmp_path / "c.toml"
    f.write_text(GOOD)
    out = tmp_path / "out"
    assert main(["campaign", "run", str(f), "--out", str(out), "--workers", "0"]) == 2
    assert main(["campaign", "run", str(f), "--out", str(out), "--workers", "2",
                 "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert main(["campaign", "rerun", str(f), "--case", str(cases.n_cases(_parse(GOOD))),
                 "--out", str(out)]) == 2
    assert "--case" in capsys.readouterr().err
    assert not out.exists()
    assert main(["campaign", "report", str(tmp_path)]) == 2


def test_store_batches_resume_and_refuse_another_campaign(tmp_path):
    c = _parse(GOOD)
    store = Store.open(tmp_path / "r", c)
    rows = [{"case": i, "pass": True, "run_s": 0.1} for i in (3, 1, 2)]
    store.write_batch(rows[:2])
    store.write_batch(rows[2:])
    # a file left by a killed writer (not renamed) is not a batch
    (store.results / ".batch-000003.jsonl.x.tmp").write_text('{"case": 9}\n{"cas')
    assert sorted(Store.open(tmp_path / "r", c).finished()) == [1, 2, 3]
    assert [p.name for p in store.batches()] == ["batch-000001.jsonl", "batch-000002.jsonl"]
    assert json.loads((tmp_path / "r" / "campaign.json").read_text())["cases"] == cases.n_cases(c)
    other = _parse(GOOD.replace("seed = 5", "seed = 6"))
    with pytest.raises(CampaignError, match="another campaign"):
        Store.open(tmp_path / "r", other)
    (tmp_path / "plain").mkdir()
    (tmp_path / "plain" / "x").write_text("")
    with pytest.raises(CampaignError, match="not a campaign folder"):
        Store.open(tmp_path / "plain", c)


def test_executable_shipped_as_bytes_is_checked(tmp_path, monkeypatch):
    monkeypatch.setenv("DYNOGEN_CAMPAIGN_CACHE", str(tmp_path / "cache"))
    monkeypatch.setattr(executable, "_LOCAL", {})
    data = b"\x7fELF not really an executable"
    import hashlib
    sha = hashlib.sha256(data).hexdigest()
    got = executable.local_executable(str(tmp_path / "no-such" / "sil"), sha, data)
    assert got == str(tmp_path / "cache" / sha / "sil")
    assert (tmp_path / "cache" / sha / "sil").read_bytes() == data
    assert (tmp_path / "cache" / sha / "sil").stat().st_mode & 0o100
    with pytest.raises(ValueError, match="sha256"):
        executable.local_executable(str(tmp_path / "no-such"), "0" * 64, data)
    with pytest.raises(FileNotFoundError):
        executable.local_executable(str(tmp_path / "no-such"), "1" * 64, None)


def test_spearman_against_the_textbook_formula():
    rng = np.random.default_rng(3)
    x = rng.normal(size=40)
    y = x + rng.normal(size=40)
    d = report.ranks(x) - report.ranks(y)
    n = len(x)
    assert report.spearman(x, y) == pytest.approx(1.0 - 6.0 * np.sum(d * d) / (n * (n * n - 1)), abs=1e-12)
    assert report.spearman(x, np.exp(3 * x)) == pytest.approx(1.0)
    assert report.spearman(x, -x ** 3) == pytest.approx(-1.0)
    assert list(report.ranks(np.array([3.0, 1.0, 3.0, 2.0]))) == [3.5, 1.0, 3.5, 2.0]
    assert math.isnan(report.spearman([1.0, 2.0], [2.0, 1.0]))
    assert math.isnan(report.spearman([1.0, 1.0, 1.0], [2.0, 1.0, 3.0]))


def test_store_records_the_executables_and_names_a_change(tmp_path):
    store = Store.open(tmp_path / "r", _parse(GOOD))
    assert store.note_executables({"pi": "a" * 64, "smc": "b" * 64}) == {}
    assert store.note_executables({"pi": "a" * 64, "smc": "b" * 64}) == {}
    assert store.note_executables({"pi": "c" * 64, "smc": "b" * 64}) == {"pi": ("a" * 64, "c" * 64)}
    assert json.loads((tmp_path / "r" / "campaign.json").read_text())["executables"]["pi"] == "a" * 64
