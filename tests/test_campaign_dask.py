"""Campaigns on Dask over loopback (`dynogen campaign`): a 2-worker LocalCluster, a
1-worker cluster given by its scheduler's address, a kill and a resume, a re-run."""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from dynogen.cli import main
from dynogen.config import load_config
from dynogen.campaign import cases, executable
from dynogen.campaign.engine import run_campaign
from dynogen.campaign.runner import run_case, run_cases, table_view, trace_sha256
from dynogen.campaign.spec import load_campaign
from dynogen.campaign.store import Store

CAMPAIGN = """\
[campaign]
name = "loopback"
scenarios = ["dlc"]
controllers = ["pi", "snpi-rbf"]
duration = 2.0
batch_size = 2
[grid]
"tyre.mu_nominal" = [0.3, 0.6]
[random]
seed = 11
samples = 10
"vehicle.mass" = { distribution = "uniform", low = 1700.0, high = 2600.0 }
"bench.encoder_counts_per_rev" = { distribution = "log-uniform", low = 4096, high = 131072 }
"controller.kp_initial" = { distribution = "log-uniform", low = 2.0, high = 12.0 }
[criteria]
paper_targets = true
load_ripple_pp_nm = { max = 3.0 }
"""
N = 40


@pytest.fixture(scope="module")
def campaign_file(tmp_path_factory):
    f = tmp_path_factory.mktemp("campaign") / "loopback.toml"
    f.write_text(CAMPAIGN)
    return f


@pytest.fixture(scope="module")
def two_workers(campaign_file, tmp_path_factory):
    """The uninterrupted run on a LocalCluster of 2 worker processes."""
    out = tmp_path_factory.mktemp("two") / "out"
    camp = load_campaign(campaign_file)
    assert cases.n_cases(camp) == N
    summary = run_campaign(camp, out, workers=2)
    assert summary["ran"] == N and summary["lost"] == 0
    return out, Store(out).finished()


def _table(rows: dict) -> list:
    return [table_view(rows[i]) for i in sorted(rows)]


def test_two_workers_give_every_row(two_workers):
    out, rows = two_workers
    assert sorted(rows) == list(range(N))
    assert len({r["worker"] for r in rows.values()}) == 2          # both workers ran cases
    for r in rows.values():
        assert r["error"] is None
        assert all(np.isfinite(v) for v in r["metrics"].values())
        assert r["pass"] == all(r["criteria"].values())
        assert r["built_on_worker"] is False                     # one executable per controller
    # different values, different traces; the same values and controller in both mu
    # (the DLC's first 2 s drive straight: mu does not act) give the same trace
    shas = {r["trace_sha256"] for r in rows.values()}
    assert len(shas) >= N // 2
    assert (out / "results.csv").read_text().count("\n") == N + 1
    # the results store: whole batch files of at most batch_size rows
    sizes = [len(p.read_text().splitlines()) for p in Store(out).batches()]
    assert sum(sizes) == N and max(sizes) <= 2


def test_one_worker_on_a_given_scheduler_three_cases_a_task_gives_the_same_table(
        two_workers, campaign_file, tmp_path, monkeypatch):
    from dask.distributed import Client, LocalCluster
    _out, rows = two_workers
    cache = tmp_path / "worker-cache"
    monkeypatch.setenv("DYNOGEN_CAMPAIGN_CACHE", str(cache))      # inherited by the workers
    camp = load_campaign(campaign_file)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0") as cluster:
        # first as a worker without the client's build folder: the bytes shipped as task
        # data, written to the worker's cache (then the campaign's snpi-rbf cases run there)
        exe = executable.build_executables(camp)["snpi-rbf"]
        with Client(cluster) as client:
            data = client.scatter([Path(exe.path).read_bytes()], broadcast=True)[0]
            shipped = client.submit(run_cases, camp, [1, 3], "/nonexistent/build/sil", exe.sha256,
                                    exe.harness_sha256, data, pure=False).result()
        summary = run_campaign(camp, tmp_path / "one", scheduler=cluster.scheduler_address,
                               per_task=3)
    assert summary["ran"] == N
    one = Store(tmp_path / "one").finished()
    assert len({r["worker"] for r in one.values()}) == 1
    assert _table(one) == _table(rows)
    assert [table_view(r) for r in shipped] == [table_view(rows[1]), table_view(rows[3])]
    assert (cache / exe.sha256 / "sil").read_bytes() == Path(exe.path).read_bytes()


def test_resume_after_a_kill_gives_the_same_table(two_workers, campaign_file, tmp_path):
    _out, rows = two_workers
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "dynogen", "campaign", "run", str(campaign_file),
                             "--out", str(out), "--workers", "2"], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not list((out / "results").glob("batch-*.jsonl")) if out.exists() else True:
            assert proc.poll() is None, proc.stderr.read().decode()
            assert time.monotonic() < deadline, "no batch written in 120 s"
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)           # the run, its cluster and workers at once
        proc.wait()
    before = Store(out).finished()
    assert 0 < len(before) < N, f"the kill came at {len(before)} of {N} cases"
    summary = run_campaign(load_campaign(campaign_file), out, workers=2)
    assert summary["finished_before"] == len(before)
    assert summary["ran"] == N - len(before)
    after = Store(out).finished()
    assert _table(after) == _table(rows)
    for i, r in before.items():                        # finished rows were not run again
        assert after[i]["run_s"] == r["run_s"]


def test_rerun_of_one_case_is_bit_identical(two_workers, campaign_file, tmp_path):
    _out, rows = two_workers
    k = 13
    out = tmp_path / "case"
    assert main(["campaign", "rerun", str(campaign_file), "--case", str(k), "--out", str(out)]) == 0
    row = json.loads((out / "row.json").read_text())
    assert table_view(row) == table_view(rows[k])
    trace = np.loadtxt(out / "trace.csv", delimiter=",", skiprows=1)
    assert trace.shape[0] == 4000                      # 2 s at 0.5 ms
    # the case's configuration as written, in a plain run of the executable: the same bits
    camp = load_campaign(campaign_file)
    cfg = load_config(out / "config.toml")
    assert cfg.vehicle.mass == rows[k]["values"]["vehicle.mass"]
    exe = executable.build_executables(camp)[rows[k]["controller"]]
    row2, trace2, _m, _t = run_case(camp, k, "/nonexistent/sil", exe.sha256, exe.harness_sha256,
                                    Path(exe.path).read_bytes(), keep_trace=True)
    assert row2["trace_sha256"] == rows[k]["trace_sha256"] == trace_sha256(trace2)


def test_sigterm_writes_the_open_batch_and_stops_the_workers(campaign_file, tmp_path):
    out = tmp_path / "term"
    proc = subprocess.Popen([sys.executable, "-m", "dynogen", "campaign", "run", str(campaign_file),
                             "--out", str(out), "--workers", "2"], start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 120
        while not list((out / "results").glob("batch-*.jsonl")) if out.exists() else True:
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline, "no batch written in 120 s"
            time.sleep(0.01)
        proc.send_signal(signal.SIGTERM)
        err = proc.communicate(timeout=30)[1]
        left = True                                    # a process of the run's group still there?
        for _ in range(50):
            try:
                os.killpg(proc.pid, 0)
            except ProcessLookupError:
                left = False
                break
            time.sleep(0.1)
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)        # whatever is left of the group
        except ProcessLookupError:
            pass
    assert proc.returncode == 130, err
    assert "stopped (SIGTERM)" in err
    written = int(err.split("stopped (SIGTERM): ")[1].split(" rows")[0])
    assert len(Store(out).finished()) == written > 0
    assert not left, "worker processes outlived the run by 5 s"


def test_report_names_the_worst_cases_and_how_to_rerun_them(two_workers, capsys):
    out, rows = two_workers
    assert main(["campaign", "report", str(out)]) == 0
    text = (out / "report.md").read_text()
    for part in ("## Pass rates", "## Worst cases per metric", "## Sensitivity", "### dlc, pi",
                 "### Between the varied values", "## Cases with an error"):
        assert part in text, part
    # the worst load ripple of the rows, first in its table, with its re-run command
    worst = max(rows.values(), key=lambda r: r["metrics"]["load_ripple_pp_nm"])
    table = text.split("### load_ripple_pp_nm")[1].split("\n### ")[0]
    first = [ln for ln in table.splitlines() if ln.startswith("| ") and ln[2].isdigit()][0]
    assert first.startswith(f"| {worst['case']} | dlc | {worst['controller']} |")
    assert f"--case {worst['case']} --out" in first
    passed = sum(r["pass"] for r in rows.values())
    assert f"Pass: {passed}/{N} " in text
    for name in ("distributions.png", "sensitivity.png"):
        assert (out / "figures" / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
