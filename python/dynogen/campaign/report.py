"""`dynogen campaign report DIR`: report.md and figures from a campaign's rows.

Takes the results folder (`store`); gives DIR/report.md and DIR/figures/*.png:
- pass rates: overall, per scenario and controller, per criterion;
- the worst cases of every kept metric (largest value; a case without a value, an
  error or a non-finite figure, comes first), each with the command that re-runs it;
- the metrics' distributions per controller (figures/distributions.png);
- the sensitivity of every metric to every varied value: Spearman's rank correlation
  (Pearson's of the ranks, ties given their mean rank) per controller and scenario,
  over the cases with a finite value (figures/sensitivity.png);
- the cases that failed with an error.
Everything is read from the rows (values, metrics, criteria) and campaign.json.
"""
from __future__ import annotations

import json
import math
import os
import shlex
import shutil
import tempfile
from pathlib import Path

import numpy as np

from .store import Store, _write_atomic

WORST = 5


def ranks(x: np.ndarray) -> np.ndarray:
    """Ranks 1..n, ties given the mean of their ranks."""
    order = np.argsort(x, kind="mergesort")
    r = np.empty(len(x))
    sx = x[order]
    i = 0
    while i < len(x):
        j = i
        while j + 1 < len(x) and sx[j + 1] == sx[i]:
            j += 1
        r[order[i:j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    return r


def spearman(x, y) -> float:
    """Spearman's rank correlation of the pairs with both finite; NaN when fewer than 3
    or when one side is constant."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if len(x) < 3:
        return math.nan
    rx, ry = ranks(x), ranks(y)
    rx -= rx.mean()
    ry -= ry.mean()
    den = math.sqrt(float(np.sum(rx * rx)) * float(np.sum(ry * ry)))
    return float(np.sum(rx * ry)) / den if den > 0 else math.nan


def _num(v) -> float:
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) else math.nan


def _fmt(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        return f"{v:.4g}" if math.isfinite(v) else str(v)
    return str(v)


def _rate(rows) -> str:
    n = len(rows)
    p = sum(1 for r in rows if r["pass"])
    return f"{p}/{n} ({100.0 * p / n:.1f} %)" if n else "0/0"


def write_report(folder: Path) -> Path:
    folder = Path(folder)
    store = Store(folder)
    meta = store.meta()
    rows = [r for _i, r in sorted(store.finished().items())]
    file = meta.get("campaign_file", "CAMPAIGN.toml")
    metrics = list(dict.fromkeys(m for r in rows for m in r["metrics"]))
    keys = list(dict.fromkeys(k for r in rows for k in r["values"]))
    criteria = list(dict.fromkeys(c for r in rows for c in r["criteria"]))
    groups = list(dict.fromkeys((r["scenario"], r["controller"]) for r in rows))
    controllers = list(dict.fromkeys(r["controller"] for r in rows))

    def rerun(r) -> str:
        return (f"dynogen campaign rerun {shlex.quote(file)} --case {r['case']} "
                f"--out out/case-{r['case']}")

    lines = [f"# Campaign {meta['name']}", "",
             f"{len(rows)} of {meta['cases']} cases finished (campaign file `{file}`, digest "
             f"{meta['digest'][:12]}). Pass: {_rate(rows)}.", ""]
    if rows:
        run_s = np.array([r["run_s"] for r in rows])
        lines += [f"Run time per case (on its worker): median {np.median(run_s):.3f} s, "
                  f"max {run_s.max():.3f} s, total {run_s.sum():.1f} s.", ""]
    lines += ["## Pass rates", "", "| scenario | controller | cases | pass |", "|---|---|---|---|"]
    for sc, ctl in groups:
        g = [r for r in rows if r["scenario"] == sc and r["controller"] == ctl]
        lines.append(f"| {sc} | {ctl} | {len(g)} | {_rate(g)} |")
    lines += ["", "Per criterion (cases meeting it, per controller):", "",
              "| criterion | " + " | ".join(controllers) + " |",
              "|---|" + "---|" * len(controllers)]
    for c in criteria:
        cells = []
        for ctl in controllers:
            g = [r for r in rows if r["controller"] == ctl and c in r["criteria"]]
            ok = sum(1 for r in g if r["criteria"][c])
            cells.append(f"{ok}/{len(g)}")
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    lines += ["", "## Worst cases per metric", ""]
    for m in metrics:
        def badness(r):
            v = _num(r["metrics"].get(m))
            return (0, 0.0) if not math.isfinite(v) else (1, -v)
        worst = sorted(rows, key=lambda r: (badness(r), r["case"]))[:WORST]
        lines += [f"### {m}", "", "| case | scenario | controller | " + " | ".join(keys)
                  + f" | {m} | pass | re-run |", "|---" * (len(keys) + 6) + "|"]
        for r in worst:
            lines.append(f"| {r['case']} | {r['scenario']} | {r['controller']} | "
                         + " | ".join(_fmt(r["values"].get(k)) for k in keys)
                         + f" | {_fmt(r['metrics'].get(m))} | {'yes' if r['pass'] else 'no'} | "
                         f"`{rerun(r)}` |")
        lines.append("")
    sens = {}
    if keys:
        lines += ["## Sensitivity (Spearman rank correlation of each metric with each varied value)",
                  "", "Per scenario and controller, over the cases with a finite value; +1: the "
                  "metric grows with the value, -1: it falls, 0: no monotone relation.", ""]
        for sc, ctl in groups:
            g = [r for r in rows if r["scenario"] == sc and r["controller"] == ctl]
            lines += [f"### {sc}, {ctl} ({len(g)} cases)", "",
                      "| metric | " + " | ".join(keys) + " |", "|---|" + "---|" * len(keys)]
            mat = np.full((len(metrics), len(keys)), math.nan)
            for i, m in enumerate(metrics):
                y = [_num(r["metrics"].get(m)) for r in g]
                for j, k in enumerate(keys):
                    mat[i, j] = spearman([_num(r["values"].get(k)) for r in g], y)
                lines.append(f"| {m} | " + " | ".join(
                    "n/a" if not math.isfinite(v) else f"{v:+.2f}" for v in mat[i]) + " |")
            sens[(sc, ctl)] = mat
            lines.append("")
    if len(keys) > 1:
        first = [r for r in rows if (r["scenario"], r["controller"]) == groups[0]]
        lines += ["### Between the varied values", "",
                  f"Over the cases of {groups[0][0]}, {groups[0][1]} ({len(first)}): a large "
                  "value means two values moved together, so the sensitivities above cannot "
                  "tell them apart.", "", "| | " + " | ".join(keys) + " |",
                  "|---|" + "---|" * len(keys)]
        for a in keys:
            xa = [_num(r["values"].get(a)) for r in first]
            lines.append(f"| {a} | " + " | ".join(
                "n/a" if not math.isfinite(v := spearman(xa, [_num(r["values"].get(b)) for r in first]))
                else f"{v:+.2f}" for b in keys) + " |")
        lines.append("")
    errors = [r for r in rows if r.get("error")]
    lines += ["## Cases with an error", ""]
    if errors:
        for r in errors[:50]:
            first = r["error"].splitlines()[0] if r["error"] else ""
            lines.append(f"- case {r['case']} ({r['scenario']}, {r['controller']}): {first} "
                         f"(`{rerun(r)}`)")
        if len(errors) > 50:
            lines.append(f"- ... and {len(errors) - 50} more")
    else:
        lines.append("None.")
    lines += ["", "## Figures", "", "- `figures/distributions.png`: each metric's distribution "
              "per controller", "- `figures/sensitivity.png`: the rank correlations above", ""]
    _figures(folder, rows, metrics, keys, controllers, sens)
    path = folder / "report.md"
    _write_atomic(path, "\n".join(lines))
    return path


def _figures(folder, rows, metrics, keys, controllers, sens) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    tmp = Path(tempfile.mkdtemp(prefix=".figures.", dir=folder))
    try:
        n = max(len(metrics), 1)
        cols = min(3, n)
        nrows = math.ceil(n / cols)
        fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.0 * nrows), squeeze=False)
        for ax, m in zip(axes.flat, metrics):
            for ctl in controllers:
                v = np.array([_num(r["metrics"].get(m)) for r in rows if r["controller"] == ctl])
                v = v[np.isfinite(v)]
                if len(v):
                    ax.hist(v, bins=30, histtype="step", label=ctl)
            ax.set_title(m, fontsize=9)
            ax.set_ylabel("cases", fontsize=8)
            ax.tick_params(labelsize=7)
        for ax in list(axes.flat)[len(metrics):]:
            ax.axis("off")
        axes.flat[0].legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(tmp / "distributions.png", dpi=100)
        plt.close(fig)
        if sens:
            k = len(sens)
            cols = min(4, k)
            nrows = math.ceil(k / cols)
            fig, axes = plt.subplots(nrows, cols, figsize=(1.2 + 1.1 * len(keys) * cols,
                                                           0.9 + 0.35 * len(metrics) * nrows + 1.5),
                                     squeeze=False)
            for ax, ((sc, ctl), mat) in zip(axes.flat, sens.items()):
                im = ax.imshow(np.nan_to_num(mat), vmin=-1, vmax=1, cmap="coolwarm", aspect="auto")
                ax.set_title(f"{sc}, {ctl}", fontsize=8)
                ax.set_xticks(range(len(keys)), [k.split(".")[1] for k in keys], rotation=45,
                              ha="right", fontsize=6)
                ax.set_yticks(range(len(metrics)), metrics, fontsize=6)
            for ax in list(axes.flat)[k:]:
                ax.axis("off")
            fig.colorbar(im, ax=axes.ravel().tolist(), shrink=0.6, label="Spearman rho")
            fig.savefig(tmp / "sensitivity.png", dpi=100, bbox_inches="tight")
            plt.close(fig)
        target = folder / "figures"
        if target.exists():
            shutil.rmtree(target)
        os.rename(tmp, target)
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
