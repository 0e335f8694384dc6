"""`dynogen campaign run|rerun|report`: SIL bench runs over parameters, scenarios and
controllers, on Dask (`dynogen.campaign`)."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .output import staged_output


def register(sub) -> None:
    p = sub.add_parser(
        "campaign", help="many SIL runs over parameters, scenarios and controllers (Dask)",
        description="Campaigns of SIL runs: a campaign file (TOML) names the base "
                    "configuration, the scenarios and controllers, the varied values (grids, "
                    "lists, seeded random draws), the metrics to keep and the pass criteria. "
                    "One case is one SIL run; its configuration is derived from the file and "
                    "the case index alone.")
    cs = p.add_subparsers(dest="campaign_command", metavar="ACTION", required=True)
    r = cs.add_parser("run", help="run the campaign's unfinished cases into DIR (resumes)",
                      description="Runs every case DIR has no row of, on a Dask LocalCluster "
                                  "(processes, one per core by default) or on the cluster of "
                                  "--scheduler; rows are written to DIR/results/ in batches, "
                                  "each file atomically; run again on the same DIR to resume.")
    r.add_argument("file", type=Path, help="campaign file (TOML)")
    r.add_argument("--out", type=Path, required=True, help="results folder (made, or resumed)")
    r.add_argument("--scheduler", default=None,
                   help="address of an existing Dask scheduler, e.g. tcp://host:8786")
    r.add_argument("--workers", type=int, default=None,
                   help="worker processes of the LocalCluster (default: one per core)")
    r.add_argument("--cases-per-task", type=int, default=1, metavar="K",
                   help="cases per Dask task (default 1; more divide the scheduler's cost per "
                        "case, and a lost worker loses up to K cases in flight)")
    r.set_defaults(run=_run)
    q = cs.add_parser("rerun", help="run one case alone (the same bits as in the campaign)",
                      description="Runs case N of the campaign in this process and writes "
                                  "row.json (the campaign's row of it), metrics.json, "
                                  "config.toml (the case's bench configuration) and trace.csv.")
    q.add_argument("file", type=Path, help="campaign file (TOML)")
    q.add_argument("--case", type=int, required=True, help="case index")
    q.add_argument("--out", type=Path, required=True, help="output folder (replaced when complete)")
    q.set_defaults(run=_rerun)
    s = cs.add_parser("report", help="report.md and figures of a campaign's results",
                      description="Writes DIR/report.md and DIR/figures/: the worst cases per "
                                  "metric with the command re-running each, pass rates, the "
                                  "metrics' distributions and their rank correlation with each "
                                  "varied value.")
    s.add_argument("dir", type=Path, help="results folder of `dynogen campaign run`")
    s.set_defaults(run=_report)


def _err(msg: str) -> None:
    print(f"dynogen campaign: {msg}", file=sys.stderr)


def _run(args: argparse.Namespace) -> int:
    from ..campaign.engine import run_campaign
    from ..campaign.spec import load_campaign
    if args.workers is not None and args.workers < 1:
        _err(f"--workers {args.workers} must be at least 1")
        return 2
    if args.cases_per_task < 1:
        _err(f"--cases-per-task {args.cases_per_task} must be at least 1")
        return 2
    if args.workers is not None and args.scheduler:
        _err("--workers and --scheduler exclude each other (the cluster has its own workers)")
        return 2
    camp = load_campaign(args.file)
    try:
        summary = run_campaign(camp, args.out, workers=args.workers, scheduler=args.scheduler,
                               per_task=args.cases_per_task)
    except RuntimeError as exc:
        _err(str(exc))
        return 1
    print(f"campaign {camp.name}: {summary['finished']}/{summary['cases']} cases finished "
          f"({summary['finished_before']} before this run), {summary['failed']} failed, "
          f"{summary['wall_s']:.1f} s; results in {args.out}")
    if summary["lost"]:
        _err(f"{summary['lost']} cases raised on their worker and have no row: run again to retry them")
        return 1
    return 0


def _rerun(args: argparse.Namespace) -> int:
    from ..campaign import cases, executable
    from ..campaign.runner import run_case
    from ..campaign.spec import load_campaign
    from ..scenarios.simulate import write_trace_csv
    camp = load_campaign(args.file)
    total = cases.n_cases(camp)
    if not 0 <= args.case < total:
        _err(f"--case {args.case}: the campaign has cases 0..{total - 1}")
        return 2
    cs = cases.case(camp, args.case)
    print(f"rerun: {cs.label}", file=sys.stderr, flush=True)
    exe = executable.build_executables(camp, progress=lambda m: print(f"  {m}", file=sys.stderr))[cs.controller]
    independent, _note = executable.check_code_independent(camp)
    row, trace, metrics, text = run_case(camp, args.case, exe.path, exe.sha256, exe.harness_sha256,
                                         None, not independent, keep_trace=True)
    with staged_output(args.out) as out:
        (out / "row.json").write_text(json.dumps(row, indent=2, sort_keys=True) + "\n")
        if text is not None:
            (out / "config.toml").write_text(text)
        if metrics is not None:
            (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
            write_trace_csv(trace, out / "trace.csv")
    if row["error"]:
        print(f"rerun: case {args.case} failed: {row['error']}")
    else:
        print(f"rerun: case {args.case}: {'pass' if row['pass'] else 'FAIL'}; " + ", ".join(
            f"{k} {v:.4g}" for k, v in row["metrics"].items()))
        print(f"rerun: trace sha256 {row['trace_sha256']}")
    print(f"results written to {args.out}")
    return 1 if row["error"] else 0


def _report(args: argparse.Namespace) -> int:
    from ..campaign.report import write_report
    from ..campaign.spec import CampaignError
    if not (args.dir / "campaign.json").is_file():
        raise CampaignError(f"{args.dir}: not a campaign results folder (no campaign.json)")
    path = write_report(args.dir)
    print(f"report written to {path}")
    return 0
