"""The results store of a campaign: DIR/campaign.json and one JSON-lines file per batch.

Takes the campaign and DIR; gives the finished rows and takes new ones. A batch is
written to a temporary file in DIR/results/, flushed to disk (fsync) and renamed to
batch-<n>.jsonl: a file is whole or absent, so a crash or a kill loses at most the rows
not yet written (the cases in flight and the rows of the open batch, which a SIGTERM or
Ctrl-C writes before the run stops). DIR/campaign.json holds the campaign's name, its
digest (campaign text and base configuration), the number of cases and the sha256 of
the executables of the first run: a run on a DIR of another campaign is refused, a
resume with other executables (the code changed) is warned about. DIR/campaign.toml and DIR/base_config.toml are copies
of what the cases were derived from. `results.csv` (one row per case, sorted) is
written, by temporary file and rename, when the campaign is complete.
"""
from __future__ import annotations

import csv
import json
import os
import re
import tempfile
from pathlib import Path

from . import cases
from .spec import CampaignError

BATCH_RE = re.compile(r"^batch-(\d+)\.jsonl$")


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class Store:
    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.results = self.folder / "results"
        self._next = None

    @classmethod
    def open(cls, folder: Path, camp) -> "Store":
        """The store of `camp` in `folder`, made when absent (whole: staged and renamed)."""
        folder = Path(folder)
        head = {"name": camp.name, "digest": camp.digest, "cases": cases.n_cases(camp),
                "campaign_file": camp.path}
        if folder.exists():
            meta = folder / "campaign.json"
            if not meta.is_file():
                if folder.is_dir() and not any(folder.iterdir()):
                    folder.rmdir()
                else:
                    raise CampaignError(f"--out {folder}: exists and is not a campaign folder "
                                        "(no campaign.json)")
            else:
                old = json.loads(meta.read_text())
                if old.get("digest") != camp.digest:
                    raise CampaignError(
                        f"--out {folder}: holds the results of another campaign "
                        f"({old.get('name')!r}, digest {str(old.get('digest'))[:12]}; this one "
                        f"{camp.digest[:12]}): give another folder")
                return cls(folder)
        parent = folder.resolve().parent
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".partial", dir=parent))
        try:
            (tmp / "results").mkdir()
            (tmp / "campaign.toml").write_text(camp.text)
            (tmp / "base_config.toml").write_text(camp.base_text)
            (tmp / "campaign.json").write_text(json.dumps(head, indent=2) + "\n")
            os.rename(tmp, folder)
        except BaseException:
            import shutil
            shutil.rmtree(tmp, ignore_errors=True)
            raise
        return cls(folder)

    def meta(self) -> dict:
        return json.loads((self.folder / "campaign.json").read_text())

    def note_executables(self, shas: dict[str, str]) -> dict[str, tuple[str, str]]:
        """Record the executables' sha256 per controller at the first run; on a resume,
        the controllers whose executable changed since ({name: (then, now)})."""
        meta = self.meta()
        then = meta.get("executables")
        if then is None:
            meta["executables"] = dict(shas)
            _write_atomic(self.folder / "campaign.json", json.dumps(meta, indent=2) + "\n")
            return {}
        return {c: (then.get(c, "?"), s) for c, s in shas.items() if then.get(c) != s}

    def batches(self) -> list[Path]:
        if not self.results.is_dir():
            return []
        return sorted(p for p in self.results.iterdir() if BATCH_RE.match(p.name))

    def finished(self) -> dict[int, dict]:
        """case index -> row, over every batch file (the first row of a case wins)."""
        rows: dict[int, dict] = {}
        for p in self.batches():
            for line in p.read_text("utf-8").splitlines():
                if line.strip():
                    row = json.loads(line)
                    rows.setdefault(int(row["case"]), row)
        return rows

    def write_batch(self, rows: list[dict]) -> Path | None:
        if not rows:
            return None
        if self._next is None:
            nums = [int(BATCH_RE.match(p.name).group(1)) for p in self.batches()]
            self._next = max(nums, default=0) + 1
        path = self.results / f"batch-{self._next:06d}.jsonl"
        self._next += 1
        _write_atomic(path, "".join(json.dumps(r, sort_keys=True) + "\n" for r in rows))
        return path

    def write_table(self, camp, rows: dict[int, dict]) -> Path:
        """results.csv: one line per case in case order (values, metrics, criteria)."""
        ordered = [rows[i] for i in sorted(rows)]
        crit = []
        for r in ordered:
            for c in r.get("criteria", {}):
                if c not in crit:
                    crit.append(c)
        head = (["case", "scenario", "controller", "precision"] + list(camp.varied)
                + list(camp.metrics) + ["pass"] + crit + ["error", "run_s", "trace_sha256"])
        path = self.folder / "results.csv"
        import io
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(head)
        for r in ordered:
            w.writerow([r["case"], r["scenario"], r["controller"], r["precision"]]
                       + [repr(r["values"].get(k)) for k in camp.varied]
                       + [repr(r["metrics"].get(m)) for m in camp.metrics]
                       + [r["pass"]] + [r["criteria"].get(c, "") for c in crit]
                       + [r.get("error") or "", f"{r['run_s']:.4f}", r.get("trace_sha256") or ""])
        _write_atomic(path, buf.getvalue())
        return path
