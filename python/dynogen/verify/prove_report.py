"""prove.json and prove.md of a `dynogen prove` run.

Takes the `prove.Proof`s, Frama-C's version and the wall time; gives the JSON document
(per model and precision: alarm counts by kind, before and after the arguments, run
times, what Eva does not prove finite, every alarm) and its markdown rendering.
"""
from __future__ import annotations

from typing import Sequence

from .prove import Proof, summary


def document(proofs: Sequence[Proof], frama_c_version: str, seconds: float,
             arguments_file: str) -> dict:
    rows = [summary(p) for p in proofs]
    return {
        "tool": f"Frama-C {frama_c_version} (Eva)",
        "arguments": arguments_file,
        "seconds": round(seconds, 2),
        "ub_alarms": sum(r["ub_alarms"] for r in rows),
        "nan_alarms_raw": sum(r["nan_alarms_raw"] for r in rows),
        "nan_alarms_after": sum(r["nan_alarms_after"] for r in rows),
        "completed": all(r["completed"] for r in rows),
        "models": rows,
    }


def _kinds(counts: dict) -> str:
    return ", ".join(f"{k} {v}" for k, v in counts.items()) or "-"


def markdown(doc: dict) -> str:
    lines = [
        "# Proof of no run-time error (Frama-C Eva)", "",
        f"{doc['tool']}; {doc['seconds']:.1f} s in all. Arguments: `{doc['arguments']}`.", "",
        "Domains: every state element any finite value; inputs accepted by the guard, or one "
        "input rejected (finite out of range, NaN, +Inf, -Inf) and the others anything. "
        "UB: undefined-behaviour alarms of those runs (NaN and infinities flow as values). "
        "NaN: alarms where a NaN may be produced (accepted inputs), raw and not covered by "
        "an argument (after). Not proven finite: outputs and next-state elements Eva does "
        "not show finite after the step (an over-approximation: in a rejected domain the "
        "other inputs are merged into one abstract value, so what the step computes from "
        "its guarded inputs is bounded less tightly than it is).", "",
        "| model | precision | UB alarms | NaN raw | NaN after | not proven finite (accepted inputs) | Eva s |",
        "|---|---|---:|---:|---:|---|---:|",
    ]
    for r in doc["models"]:
        nf = r["not_finite_accepted"]
        shown = ", ".join(nf[:6]) + (f" and {len(nf) - 6} more" if len(nf) > 6 else "")
        lines.append(f"| {r['model']} | {r['precision']} | {r['ub_alarms']} | "
                     f"{r['nan_alarms_raw']} | {r['nan_alarms_after']} | {shown or 'none'} | "
                     f"{r['seconds']:.1f} |")
    lines += ["", f"Totals: {doc['ub_alarms']} UB alarms, {doc['nan_alarms_raw']} NaN alarms "
              f"raw, {doc['nan_alarms_after']} after the arguments; every run complete: "
              f"{'yes' if doc['completed'] else 'NO'}.", ""]
    for r in doc["models"]:
        lines += [f"## {r['model']} {r['precision']}", "",
                  f"UB alarms by kind: {_kinds(r['ub_alarms_by_kind'])}. NaN alarms raw by "
                  f"kind: {_kinds(r['nan_alarms_raw_by_kind'])}; argued: "
                  f"{_kinds(r['argued'])}.", "",
                  "| run | domain | s | alarms | not proven finite |", "|---|---|---:|---|---|"]
        for run in r["runs"]:
            nf = run["not_finite"]
            shown = ", ".join(nf[:4]) + (f" and {len(nf) - 4} more" if len(nf) > 4 else "")
            lines.append(f"| {run['mode']} | {run['domain']} | {run['seconds']:.1f} | "
                         f"{_kinds(run['alarms'])} | {shown or 'none'} |")
        listed = r["ub_alarm_list"] + [a for a in r["nan_alarm_list"] if a["argument"] is None]
        if listed:
            lines += ["", "Alarms not covered by an argument:", ""]
            lines += [f"- {a['file']}:{a['line']} ({a['function']}) {a['kind']}: "
                      f"`{a['predicate']}`" for a in listed]
        lines.append("")
    return "\n".join(lines)
