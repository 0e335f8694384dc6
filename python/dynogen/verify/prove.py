"""The proof of no run-time error: Frama-C Eva over each model's generated step.

Takes models, precisions, the generated C (`sources.Sources`) and a work folder; gives
one `Proof` per model and precision:
- undefined behaviour: Eva with NaN and infinities as values (`eva.MODES["ub"]`) on
  every domain of `eva_harness.domains` (inputs accepted by the guard; each input
  rejected, the others anything; every state element any finite value). Target: no
  alarm at all (invalid memory access, uninitialised read, integer overflow, shift,
  float-to-integer conversion, downcast).
- NaN: Eva with an alarm wherever a NaN may be produced (`eva.MODES["nan"]`), on the
  accepted inputs and any finite state: the raw list. Each alarm is then matched
  against the arguments of c_src/EVA_ALARMS.md (`arguments`); "after" counts those no
  argument covers.
- which outputs and next-state elements Eva proves finite on each domain (the
  harness's assertions after the step).
Every run keeps its harness, Eva's log and report under the work folder.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Sequence

from ..model import Model
from . import eva, eva_harness
from .eva_arguments import Argument, covering
from .layout import Layout
from .sources import Sources, model_precisions


@dataclass
class Run:
    domain: str
    mode: str
    seconds: float
    completed: bool
    alarms: list[eva.Alarm]
    not_finite: list[str]           # outputs / state elements Eva does not prove finite
    harness: str                    # file name under the run folder


@dataclass
class Proof:
    model: str
    precision: str
    runs: list[Run] = field(default_factory=list)
    argued: dict[tuple, str] = field(default_factory=dict)   # NaN alarm key -> argument id

    @property
    def seconds(self) -> float:
        return sum(r.seconds for r in self.runs)

    @property
    def completed(self) -> bool:
        return all(r.completed for r in self.runs)

    def _unique(self, ub: bool) -> list[eva.Alarm]:
        seen: dict[tuple, eva.Alarm] = {}
        for r in self.runs:
            for a in r.alarms:
                if a.undefined_behaviour(r.mode) == ub:
                    seen.setdefault(a.key(), a)
        return list(seen.values())

    @property
    def ub_alarms(self) -> list[eva.Alarm]:
        """Alarms of undefined behaviour: every alarm of the "ub" runs, and those of the
        NaN run of another kind than a NaN (each location once)."""
        return self._unique(True)

    @property
    def nan_alarms(self) -> list[eva.Alarm]:
        """Alarms of the NaN run where a NaN may be produced (each location once)."""
        return self._unique(False)

    @property
    def nan_after(self) -> list[eva.Alarm]:
        return [a for a in self.nan_alarms if a.key() not in self.argued]


def _count(alarms: Sequence[eva.Alarm]) -> dict[str, int]:
    out: dict[str, int] = {}
    for a in alarms:
        out[a.kind] = out.get(a.kind, 0) + 1
    return dict(sorted(out.items()))


def run_one(lay: Layout, precision: str, params: dict, domain: str, mode: str,
            sources: Sources, work: Path) -> Run:
    harness = eva_harness.render(lay, precision, params, domain)
    folder = work / f"{lay.prefix}_{precision}" / f"{mode}_{domain.replace(':', '_')}"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / harness.file_name).write_text(harness.text, "utf-8")
    files = [folder / harness.file_name, sources.source(lay.model, precision),
             sources.params_source(lay.model, precision)]
    result = eva.run(files, [sources.hand_written, sources.generated], eva.MODES[mode],
                     precision, folder)
    not_finite = [a.signal for a in harness.assertions
                  if not result.assertions.get(a.predicate, "").startswith("Valid")]
    own = [a for a in result.alarms if a.function != "main"]
    harness_alarms = [a for a in result.alarms if a.function == "main"]
    if harness_alarms:
        raise eva.EvaFailed(f"{lay.model.name} {precision} {domain}: alarms in the harness "
                            f"itself: {harness_alarms}")
    return Run(domain, mode, result.seconds, result.completed, own, not_finite,
               str(folder.relative_to(work) / harness.file_name))


def prove(models: Sequence[Model], precisions: Sequence[str], cfg, sources: Sources,
          work: Path, arguments: Sequence[Argument] = (),
          progress: Callable[[str], None] = lambda s: None) -> list[Proof]:
    proofs = []
    for model in models:
        params = model.params_from_config(cfg)
        lay = Layout.of(model, params)
        sources.check(model, model_precisions(model, precisions))
        for precision in model_precisions(model, precisions):
            proof = Proof(model.name, precision)
            plan = [(d, "ub") for d in eva_harness.domains(lay)]
            plan.append((eva_harness.ACCEPTED, "nan"))
            for domain, mode in plan:
                start = time.perf_counter()
                r = run_one(lay, precision, params, domain, mode, sources, work)
                proof.runs.append(r)
                progress(f"{model.name} {precision} {mode} {domain}: "
                         f"{len(r.alarms)} alarm(s), {time.perf_counter() - start:.1f} s")
            file_name = sources.source(model, precision).name
            for a in proof.nan_alarms:
                arg = covering(arguments, file_name, a)
                if arg is not None:
                    proof.argued[a.key()] = arg.ident
            proofs.append(proof)
    return proofs


def summary(proof: Proof) -> dict:
    """The figures of one model and precision (for prove.json)."""
    accepted = [r for r in proof.runs if r.mode == "ub" and r.domain == eva_harness.ACCEPTED]
    return {
        "model": proof.model, "precision": proof.precision,
        "seconds": round(proof.seconds, 2), "completed": proof.completed,
        "ub_alarms": len(proof.ub_alarms), "ub_alarms_by_kind": _count(proof.ub_alarms),
        "nan_alarms_raw": len(proof.nan_alarms),
        "nan_alarms_raw_by_kind": _count(proof.nan_alarms),
        "nan_alarms_after": len(proof.nan_after),
        "argued": {ident: sum(1 for v in proof.argued.values() if v == ident)
                   for ident in sorted(set(proof.argued.values()))},
        "not_finite_accepted": accepted[0].not_finite if accepted else [],
        "runs": [{"domain": r.domain, "mode": r.mode, "seconds": round(r.seconds, 2),
                  "completed": r.completed, "alarms": _count(r.alarms),
                  "not_finite": r.not_finite, "harness": r.harness} for r in proof.runs],
        "ub_alarm_list": [_alarm(a) for a in proof.ub_alarms],
        "nan_alarm_list": [dict(_alarm(a), argument=proof.argued.get(a.key()))
                           for a in proof.nan_alarms],
    }


def _alarm(a: eva.Alarm) -> dict:
    return {"file": a.file, "line": a.line, "function": a.function, "kind": a.kind,
            "status": a.status, "predicate": a.predicate}
