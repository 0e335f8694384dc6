"""Campaigns on Dask: cases per second with 1 and 2 workers, overhead per case, a
100 000-case estimate.

    python benchmarks/campaign_bench.py [--cases 96] [--duration 10] [--noop 400] [--per-task 8]
                                        [--repeat 3]

A campaign of --cases DLC cases (SNPI-RBF and PI, random mass, adhesion, initial Kp and
encoder resolution, --duration simulated seconds each) is run into a fresh folder on a
LocalCluster of 1 and of 2 worker processes, and of 2 with --per-task cases a task
(cluster start-up and the executables' lookup excluded: from the first submission to
the last row written; --repeat runs of each, interleaved, the fastest kept: the machine
may be shared). Against it:
- a bare SIL run of one such case in this process (`dynogen.sil.loop.run_sil`: plan, the
  cached build's lookup, the executable, the trace read back) and the executable alone
  (`dynogen.sil.run.run`), and the `dynogen sil --no-plots` command end to end;
- Dask's own cost per task: --noop tasks that return at once, through the same window of
  submissions, on 1 and on 2 workers.
The 100 000-case estimate on 100 workers: the cases' work spread over the workers, or
the scheduler's serial cost per task, whichever is larger, plus start-up:
    wall = max(N c / W, N s / K) + start, K cases a task (1 and 10),
c the case's cost on a worker (the 1-worker campaign's wall per case), s the no-op
task's cost on 2 workers (the scheduler and the client per task; a bound: one
scheduler serves all workers). Finally one case is run by `run_sil` from its own
configuration (a new generation and build) and compared with the campaign's row:
the same trace bits. Figures are from one run on one machine; no load control.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CAMPAIGN = """\
[campaign]
name = "bench"
scenarios = ["dlc"]
controllers = ["snpi-rbf", "pi"]
duration = {duration}
batch_size = 32
[random]
seed = 2
samples = {samples}
"vehicle.mass" = {{ distribution = "uniform", low = 1700.0, high = 2600.0 }}
"tyre.mu_nominal" = {{ distribution = "uniform", low = 0.3, high = 0.9 }}
"controller.kp_initial" = {{ distribution = "log-uniform", low = 2.0, high = 12.0 }}
"bench.encoder_counts_per_rev" = {{ distribution = "log-uniform", low = 4096, high = 131072 }}
"""


def _noop(i):
    return i


def noop_cost(workers: int, n: int) -> float:
    """Seconds per no-op task through a window of submissions, as the engine submits."""
    from dask.distributed import Client, LocalCluster, as_completed
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        client.submit(_noop, -1, pure=False).result()
        window = max(4 * workers, 16)
        queue = iter(range(n))
        t0 = time.perf_counter()
        ac = as_completed([client.submit(_noop, i, pure=False) for _, i in zip(range(window), queue)])
        for fut in ac:
            fut.release()
            nxt = next(queue, None)
            if nxt is not None:
                ac.add(client.submit(_noop, nxt, pure=False))
        return (time.perf_counter() - t0) / n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=96)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--noop", type=int, default=400)
    ap.add_argument("--per-task", type=int, default=8, help="cases per task of the third run")
    ap.add_argument("--repeat", type=int, default=3,
                    help="runs of each engine setting, interleaved (the fastest kept)")
    ap.add_argument("--no-rebuild-check", action="store_true",
                    help="skip the run of one case from its own configuration's build")
    args = ap.parse_args()
    from dynogen.campaign import cases, executable
    from dynogen.campaign.engine import run_campaign
    from dynogen.campaign.spec import load_campaign
    from dynogen.campaign.store import Store
    from dynogen.campaign.runner import trace_sha256
    from dynogen.scenarios.definitions import build_scenario
    from dynogen.sil import run as sil_run
    from dynogen.sil.loop import run_sil

    tmp = Path(tempfile.mkdtemp(prefix="campaign-bench-"))
    f = tmp / "bench.toml"
    f.write_text(CAMPAIGN.format(duration=args.duration, samples=max(1, args.cases // 2)))
    camp = load_campaign(f)
    n = cases.n_cases(camp)
    exes = executable.build_executables(camp)
    executable.check_code_independent(camp)

    # the bare run of case 0 (snpi-rbf), in this process
    cs = cases.case(camp, 0)
    cfg = cases.case_config(camp, cs)
    scenario = build_scenario(cs.scenario, cfg)
    bare, exe_only = [], []
    for _ in range(5):
        t0 = time.perf_counter()
        run_sil(scenario, cs.controller, cfg, duration=args.duration)
        bare.append(time.perf_counter() - t0)
        _m, _s, params, plan = executable.plan_of(camp, cs.controller, cfg, cs.scenario)
        t0 = time.perf_counter()
        sil_run.run(Path(exes[cs.controller].path), plan, params,
                    int(round(args.duration / cfg.controller.sample_time)), cfg.controller.sample_time)
        exe_only.append(time.perf_counter() - t0)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "dynogen", "sil", "--scenario", "dlc", "--duration",
                    str(args.duration), "--no-plots", "--out", str(tmp / "sil")], check=True,
                   capture_output=True)
    sil_cmd = time.perf_counter() - t0

    results = {}
    for rep in range(args.repeat):
        for w, k in ((1, 1), (2, 1), (2, args.per_task)):
            out = tmp / f"w{w}-k{k}-{rep}"
            s = run_campaign(camp, out, workers=w, log=lambda m: None,
                             stream=open("/dev/null", "w"), per_task=k)
            if (w, k) not in results or s["cases_s"] < results[(w, k)][0]["cases_s"]:
                results[(w, k)] = (s, Store(out).finished())
    tables = [[{k: v for k, v in r.items() if k not in ("run_s", "loop_s", "worker")}
               for _i, r in sorted(res[1].items())] for res in results.values()]
    rate = {key: n / res[0]["cases_s"] for key, res in results.items()}
    run_s = [r["run_s"] for r in results[(1, 1)][1].values()]
    per_case_1 = results[(1, 1)][0]["cases_s"] / n
    noop = {w: noop_cost(w, args.noop) for w in (1, 2)}

    k = args.per_task
    print(f"campaign of {n} DLC cases of {args.duration:g} s (snpi-rbf and pi), fastest of "
          f"{args.repeat} runs each; the same table from every kept run: "
          f"{all(t == tables[0] for t in tables)}")
    print(f"  1 worker : {rate[(1, 1)]:.2f} cases/s ({results[(1, 1)][0]['cases_s']:.1f} s)")
    print(f"  2 workers: {rate[(2, 1)]:.2f} cases/s ({results[(2, 1)][0]['cases_s']:.1f} s); "
          f"scaling {rate[(2, 1)] / rate[(1, 1)]:.2f}x")
    print(f"  2 workers, {k} cases a task: {rate[(2, k)]:.2f} cases/s; scaling against 1 worker "
          f"{rate[(2, k)] / rate[(1, 1)]:.2f}x")
    print(f"per case: bare run_sil {statistics.median(bare):.3f} s (median of 5), the executable "
          f"alone {statistics.median(exe_only):.3f} s, `dynogen sil --no-plots` {sil_cmd:.2f} s; "
          f"the case on its worker (run_s) median {statistics.median(run_s):.3f} s; "
          f"campaign wall per case with 1 worker {per_case_1:.3f} s")
    print(f"overhead per case: {per_case_1 - statistics.median(bare):+.3f} s against a bare "
          f"run_sil, {per_case_1 - statistics.median(exe_only):+.3f} s against the executable alone")
    print(f"Dask no-op task: {1e3 * noop[1]:.2f} ms on 1 worker, {1e3 * noop[2]:.2f} ms on 2 workers")
    big, workers, start = 100_000, 100, 10.0
    c = per_case_1
    for kk in (1, 10):
        est = max(big * c / workers, big * noop[2] / kk) + start
        print(f"estimate, {big} cases on {workers} workers, {kk} cases a task: "
              f"max({big} x {c:.3f} s / {workers}, {big} / {kk} x {noop[2] * 1e3:.2f} ms) + "
              f"{start:.0f} s start = {est:.0f} s ({est / 60:.1f} min)")
    if not args.no_rebuild_check:
        row = results[(1, 1)][1][0]
        t0 = time.perf_counter()
        trace, facts = run_sil(scenario, cs.controller, cfg, duration=args.duration)
        print(f"case 0 by run_sil from its own configuration (build {facts['build_key']}, "
              f"{'reused' if facts['build_reused'] else 'built'}, {time.perf_counter() - t0:.1f} s): "
              f"trace sha256 equal to the campaign's: {trace_sha256(trace) == row['trace_sha256']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
