"""The arguments that cover Eva's NaN alarms, read from c_src/EVA_ALARMS.md.

Takes the markdown file; gives `Argument`s. The file's table of arguments (the rows
after a header row `| id | file | kind | predicate | argument |`) names, per row, an
argument id, a glob of the generated C file (e.g. `dynogen_ctrl_f*.c`), Eva's alarm kind
(`is_nan`) and a glob of the alarm's predicate as Frama-C prints it (backslashes
included, e.g. `¬\\is_NaN(\\div_double(*))`). An alarm is covered by the first row it
matches; undefined-behaviour alarms are never covered (`covering` ignores them):
only alarms of a NaN run (`eva.MODES`) of a kind in `eva.FLOAT_KINDS` can be argued.
"""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

from .eva import FLOAT_KINDS, Alarm

HEADER = ("id", "file", "kind", "predicate", "argument")


class ArgumentsError(ValueError):
    """The table of arguments is malformed."""


@dataclass(frozen=True)
class Argument:
    ident: str
    file: str
    kind: str
    predicate: str
    text: str

    def covers(self, file_name: str, alarm: Alarm) -> bool:
        return (alarm.kind == self.kind and fnmatch.fnmatchcase(file_name, self.file)
                and fnmatch.fnmatchcase(alarm.predicate, self.predicate))


def _cells(line: str) -> list[str]:
    body = line.strip()[1:-1] if line.strip().endswith("|") else line.strip()[1:]
    return [c.strip().strip("`").strip() for c in body.split("|")]


def parse(text: str) -> list[Argument]:
    out: list[Argument] = []
    in_table = False
    for number, line in enumerate(text.splitlines(), 1):
        if not line.strip().startswith("|"):
            in_table = False
            continue
        cells = _cells(line)
        if tuple(c.lower() for c in cells) == HEADER:
            in_table = True
            continue
        if not in_table or set("".join(cells)) <= set("-: "):
            continue
        if len(cells) != len(HEADER):
            raise ArgumentsError(f"line {number}: {len(cells)} cells, expected {len(HEADER)}")
        ident, file, kind, predicate, argument = cells
        if kind not in FLOAT_KINDS:
            raise ArgumentsError(f"line {number}: kind {kind!r}: only {FLOAT_KINDS} can be argued")
        if not ident or not argument:
            raise ArgumentsError(f"line {number}: an argument needs an id and a text")
        out.append(Argument(ident, file, kind, predicate, argument))
    return out


def load(path: Path) -> list[Argument]:
    return parse(Path(path).read_text("utf-8")) if Path(path).is_file() else []


def covering(arguments: Sequence[Argument], file_name: str, alarm: Alarm) -> Argument | None:
    if alarm.undefined_behaviour("nan"):
        return None
    for arg in arguments:
        if arg.covers(file_name, alarm):
            return arg
    return None
