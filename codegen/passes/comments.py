"""Comments from the model source: what each block of statements computes.

Takes the graph (`SSA.nodes`, whose operation nodes carry the model-source chain of
calls that created them), the `Body`, the events of `schedule.schedule_body` and the
output layout. Gives, for every event of every block, the comment lines written before
it (and whether a blank line precedes them): where the model-source chain changes, the
frames that differ from the previous block, each "module.function line N: code" with
the paper's equation tags, and the section comment of the outermost function when it
changes; before the first store of a signal, its role, name and doc. Also the comment
of the hold branches. Every text is safe inside a C block comment (`c_comment_text`).
"""
from __future__ import annotations

import linecache
import re
from dataclasses import dataclass

from ..trace import SOURCE_FILES
from .ir import Node, signal_of
from .specialise import Body

_EQ = re.compile(r"\((\d{1,2})\)(?:\s*-\s*\((\d{1,2})\))?")


def c_comment_text(text: str) -> str:
    """ASCII text safe inside a C block comment (no comment delimiters, no trigraphs)."""
    text = "".join(ch if 32 <= ord(ch) < 127 else "?" for ch in text)
    text = text.replace("*/", "* /").replace("/*", "/ *").replace("//", "/ /")
    while "??" in text:
        text = text.replace("??", "? ?")
    return text.rstrip()


def _source_line(module: str, line: int) -> str:
    return linecache.getline(SOURCE_FILES[module], line).rstrip("\n")


def _section_comment(module: str, line: int) -> str:
    """Nearest full-line comment above `line` inside the same function (or '')."""
    for ln in range(line - 1, 0, -1):
        text = _source_line(module, ln).strip()
        if text.startswith("def ") or text.startswith("class "):
            return ""
        if text.startswith("#"):
            return text.lstrip("#").strip()
    return ""


def equations(text: str) -> list[str]:
    tags = []
    for a, b in _EQ.findall(text):
        if 1 <= int(a) <= 40 and (not b or 1 <= int(b) <= 40):
            tags.append(f"({a})-({b})" if b else f"({a})")
    return tags


def _frames(stack) -> list[tuple[str, str, int]]:
    """The chain of named model functions (comprehension frames folded into their parent)."""
    frames = [f for f in stack if not f[1].startswith("<")]
    return frames or list(stack[:1])


def frame_comment(frame: tuple[str, str, int]) -> str:
    """'(eq) module.function line N: code' for one model-source line."""
    mod, fn, ln = frame
    code, _, note = _source_line(mod, ln).partition("#")
    tags = []
    for t in equations(note):
        if t not in tags:
            tags.append(t)
    head = (" ".join(tags) + " " if tags else "") + f"{mod}.{fn} line {ln}"
    code = code.strip()
    return c_comment_text(f"{head}: {code}" if code else head)


def origin_comments(previous, stack) -> list[str]:
    """Comment lines for a block whose model-source chain is `stack`.

    Comments are hierarchical: only the frames that differ from the previous block are
    printed, outermost first, each with its equation tags; a new section comment of the
    outermost function (e.g. "# single-neuron tuning (24)") is printed when it changes.
    """
    if stack is None:
        return ["generated glue (no model source line)"]
    new = _frames(stack)
    old = _frames(previous) if previous else []
    common = 0
    while common < min(len(new), len(old)) and new[common] == old[common]:
        common += 1
    if common == len(new):          # same chain as before (e.g. the next loop pass)
        common = len(new) - 1
    out = []
    if common == 0:
        mod, _fn, ln = new[0]
        section = _section_comment(mod, ln)
        old_section = _section_comment(old[0][0], old[0][2]) if old else None
        if section and section != old_section:
            out.append("-- " + c_comment_text(section) + " --")
    for depth, frame in enumerate(new[common:], start=common):
        out.append(("> " * depth) + frame_comment(frame))
    return out


def store_title(role: str) -> str:
    """What the stores of an output role write."""
    return "next state" if role == "state" else "outputs"


def signal_note(sig) -> str:
    """'name: doc' of a signal, as comment text."""
    return c_comment_text(f"{sig.name}: {sig.doc}" if sig.doc else sig.name)


#: the comment lines before one event, and whether a blank line precedes them
Note = tuple[bool, list[str]]


@dataclass
class Comments:
    blocks: list[list[Note]]     # per block of `Body.blocks()`, per event
    branches: list[str]          # before the hold branches (their first next-state element)


def _block_notes(nodes: list[Node], events, signals) -> list[Note]:
    notes: list[Note] = []
    last_stack = None
    last_signal = None
    first = True
    for kind, what in events:
        if kind == "load":
            notes.append((False, []))
            continue
        if kind == "store":
            role, sig = signals[what]
            if (what[0], sig.name) != last_signal:
                notes.append((False, [f"{store_title(role)}: {signal_note(sig)}"]))
                last_signal = (what[0], sig.name)
                last_stack = None
            else:
                notes.append((False, []))
            continue
        node = nodes[what]
        stack = node.origin.stack if node.origin else None
        if stack != last_stack or first:
            comments = origin_comments(last_stack, stack)
            last_stack = stack
            last_signal = None
            blank = bool(comments) and not comments[0].startswith(">") and not first
            notes.append((blank, comments))
            first = False
        else:
            notes.append((False, []))
    return notes


def comment_body(nodes: list[Node], body: Body, events: list[list], outs) -> Comments:
    """The comments of every event of every block, and of the hold branches."""
    signals = signal_of(outs)
    blocks = [_block_notes(nodes, ev, signals) for ev in events]
    branches: list[str] = []
    if body.hold is not None:
        origin = nodes[body.hold.first_select].origin
        branches = origin_comments(None, origin.stack if origin else None)
    return Comments(blocks, branches)
