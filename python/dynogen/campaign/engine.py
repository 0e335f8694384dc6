"""The campaign on Dask: a LocalCluster by default, an existing scheduler when given.

Takes the campaign, DIR and the engine's options; runs every case DIR has no row of
and writes the rows (`store`). Steps, in order:
1. the store of DIR (made, or checked to be this campaign's) and its finished cases:
   a resumed campaign runs only the others;
2. the executables built once on the client (`executable.build_executables`) and the
   check that the varied values change only the parameter file;
3. the cluster: without `scheduler` a `LocalCluster` of `workers` processes (default:
   one per core), one thread each, on the loopback interface; with it a `Client` of
   that scheduler (the workers must have this dynogen installed: checked first);
4. the campaign and each executable's bytes scattered to every worker once, then the
   cases submitted as tasks of `per_task` cases (default 1; more cases per task divide
   the scheduler's cost per case) in a window of a few tasks per worker (a 100 000-case
   campaign never holds 100 000 futures) and their rows written in batches as they finish;
5. on SIGTERM or Ctrl-C: the rows finished so far written, the cluster closed.
A task that raises (a worker lost) leaves no row: its cases run again on the next `run`.
"""
from __future__ import annotations

import importlib.util
import logging
import os
import signal
import sys
import time
from pathlib import Path

from .. import __version__
from . import cases, executable
from .progress import Progress
from .runner import run_cases
from .store import Store

FLUSH_S = 2.0           # rows wait at most this long before their batch is written


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _worker_facts():
    import dynogen
    return {"dynogen": dynogen.__version__, "pid": os.getpid()}


class _Stop(Exception):
    pass


def _on_term(signum, frame):
    raise _Stop(signal.Signals(signum).name)


def chunks(camp, todo: list[int], per_task: int) -> list[list[int]]:
    """The cases to run as tasks of `per_task` cases of one controller, in case order of
    their first case."""
    by_ctl: dict[str, list[int]] = {}
    for i in todo:
        by_ctl.setdefault(cases.case(camp, i).controller, []).append(i)
    out = [ids[k:k + per_task] for ids in by_ctl.values() for k in range(0, len(ids), per_task)]
    return sorted(out, key=lambda c: c[0])


def run_campaign(camp, out: Path, workers: int | None = None, scheduler: str | None = None,
                 log=None, stream=None, per_task: int = 1) -> dict:
    """Run the campaign's unfinished cases into `out`; the summary (counts, wall time)."""
    log = log or (lambda msg: print(f"campaign: {msg}", file=sys.stderr, flush=True))
    t_start = time.perf_counter()
    store = Store.open(out, camp)
    total = cases.n_cases(camp)
    done = store.finished()
    todo = [i for i in range(total) if i not in done]
    failed0 = sum(1 for r in done.values() if not r["pass"])
    log(f"{camp.name}: {total} cases ({len(camp.scenarios)} scenarios x {len(camp.controllers)} "
        f"controllers x {cases.n_variations(camp)} variations), {len(done)} finished in {out}, "
        f"{len(todo)} to run")
    summary = {"cases": total, "finished_before": len(done), "ran": 0, "lost": 0}
    if todo:
        summary.update(_run_todo(camp, store, todo, done, workers, scheduler, log, stream,
                                 failed0, per_task))
        done = store.finished()
    summary["finished"] = len(done)
    summary["failed"] = sum(1 for r in done.values() if not r["pass"])
    summary["wall_s"] = time.perf_counter() - t_start
    if len(done) == total:
        path = store.write_table(camp, done)
        log(f"complete: {total} cases, {summary['failed']} failed; {path}")
    return summary


def _run_todo(camp, store, todo, done, workers, scheduler, log, stream, failed0,
              per_task) -> dict:
    exes = executable.build_executables(camp, progress=log)
    for e in exes.values():
        log(f"executable of {e.controller} ({e.precision}): {e.path} "
            f"({'reused' if e.reused else 'built'}, sha256 {e.sha256[:16]})")
    changed = store.note_executables({c: e.sha256 for c, e in exes.items()})
    for c, (then, now) in changed.items():
        log(f"WARNING: the executable of {c} changed since the first rows of {store.folder} "
            f"(sha256 {then[:16]} -> {now[:16]}): the rows before and after may differ")
    independent, note = executable.check_code_independent(camp, progress=log)
    build_each = not independent
    log(note)
    from dask.distributed import Client, LocalCluster, as_completed

    old_term = signal.signal(signal.SIGTERM, _on_term)
    cluster = client = None
    buffer: list[dict] = []
    prog = Progress(cases.n_cases(camp), len(done), failed0, stream=stream)
    result = {"ran": 0, "lost": 0}
    try:
        if scheduler:
            client = Client(scheduler, timeout="15s")
            n_workers = len(client.scheduler_info(n_workers=-1)["workers"]) \
                if _takes_n_workers(client) else len(client.scheduler_info()["workers"])
            log(f"scheduler {scheduler}: {n_workers} workers")
        else:
            n_workers = workers or default_workers()
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=":0",
                                   silence_logs=logging.ERROR)
            client = Client(cluster)
            log(f"LocalCluster: {n_workers} worker processes at {cluster.scheduler_address}")
        if importlib.util.find_spec("bokeh") or scheduler:
            log(f"Dask dashboard: {client.dashboard_link}")
        else:
            log("no Dask dashboard (it needs bokeh: pip install 'bokeh>=3.1')")
        try:
            facts = client.run(_worker_facts)
        except Exception as exc:           # a worker that cannot import dynogen
            raise RuntimeError(f"the workers cannot run dynogen's tasks: {exc!r}") from exc
        wrong = {w: f["dynogen"] for w, f in facts.items() if f["dynogen"] != __version__}
        if wrong:
            raise RuntimeError(f"workers run another dynogen: {wrong} (client {__version__})")
        camp_f = client.scatter([camp], broadcast=True)[0]
        data_f = {c: client.scatter([Path(e.path).read_bytes()], broadcast=True)[0]
                  for c, e in exes.items()}
        window = max(4 * max(n_workers, 1), 16)
        queue = iter(chunks(camp, todo, per_task))

        def submit(chunk):
            e = exes[cases.case(camp, chunk[0]).controller]
            return client.submit(run_cases, camp_f, chunk, e.path, e.sha256, e.harness_sha256,
                                 data_f[e.controller], build_each,
                                 key=f"cases-{camp.digest[:10]}-{chunk[0]}-{len(chunk)}", pure=False)

        t_submit = time.perf_counter()
        first = [submit(c) for _, c in zip(range(window), queue)]
        pending = as_completed(first, with_results=True, raise_errors=False)
        last_flush = time.perf_counter()
        for fut, rows in pending:
            if fut.status == "error":
                n_lost = int(fut.key.rsplit("-", 1)[1])
                result["lost"] += n_lost
                log(f"{fut.key}: {fut.exception()!r} ({n_lost} cases without a row; they run "
                    "again on the next run)")
                for _ in range(n_lost):
                    prog.update(None, force=True)
            else:
                for row in rows:
                    buffer.append(row)
                    result["ran"] += 1
                    prog.update(row["pass"])
            fut.release()
            nxt = next(queue, None)
            if nxt is not None:
                pending.add(submit(nxt))
            if len(buffer) >= camp.batch_size or time.perf_counter() - last_flush > FLUSH_S:
                store.write_batch(buffer)
                buffer = []
                last_flush = time.perf_counter()
        store.write_batch(buffer)
        buffer = []
        result["cases_s"] = time.perf_counter() - t_submit
        result["workers"] = n_workers
        prog.finish()
    except (_Stop, KeyboardInterrupt) as exc:
        store.write_batch(buffer)
        prog.finish()
        log(f"stopped ({exc or 'interrupt'}): {result['ran']} rows written this run; "
            f"`dynogen campaign run` on the same --out resumes")
        raise KeyboardInterrupt from None
    finally:
        signal.signal(signal.SIGTERM, old_term)
        if client is not None:
            try:
                client.close(timeout=5)
            except Exception:
                pass
        if cluster is not None:
            try:
                cluster.close(timeout=5)
            except Exception:
                pass
    return result


def _takes_n_workers(client) -> bool:
    import inspect
    return "n_workers" in inspect.signature(client.scheduler_info).parameters
