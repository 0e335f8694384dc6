"""The intermediate representation shared by the passes.

Takes nothing (it is the data the passes exchange). Gives `Node` (one operation,
constant or input value), `SSA` (the nodes and the value of every output element),
the graph walks `postorder` and `reachable`, the signal layout helpers
`element_lists` and `signal_of`, and `CodegenError`, the error of every pass.
"""
from __future__ import annotations

from dataclasses import dataclass

from dynogen import signals as sigmod

from ..trace import Origin


class CodegenError(RuntimeError):
    """The traced graph cannot be emitted as portable C (names the operation)."""


#: output element (output index, element index)
Key = tuple[int, int]


@dataclass
class Node:
    op: str                      # input, const, bin, cmp, logic, not, neg, select, pow2i, sqrt
    args: tuple[int, ...] = ()
    sym: str = ""                # C operator for bin/cmp/logic
    value: float = 0.0           # const
    ref: tuple[int, int] = (0, 0)  # input: (input index, element)
    index: int = 0               # instruction index (ordering key)
    origin: Origin | None = None
    kind: str = "real"           # real | bool | uint
    text: str = ""               # const: C spelling of a named integer constant


@dataclass
class SSA:
    nodes: list[Node]
    outputs: dict[Key, int]       # (output index, element) -> node id


def postorder(nodes: list[Node], roots) -> list[int]:
    """Nodes reachable from `roots`, every node after its operands (iterative DFS)."""
    out: list[int] = []
    seen: set[int] = set()
    for root in roots:
        if root in seen:
            continue
        stack = [(root, False)]
        while stack:
            i, expanded = stack.pop()
            if expanded:
                out.append(i)
                continue
            if i in seen:
                continue
            seen.add(i)
            stack.append((i, True))
            for a in reversed(nodes[i].args):
                if a not in seen:
                    stack.append((a, False))
    return out


def reachable(nodes: list[Node], roots) -> set[int]:
    return set(postorder(nodes, roots))


def is_operation(node: Node) -> bool:
    """A node computed by a statement (not an input or a constant)."""
    return node.op not in ("input", "const")


def element_lists(signals_by_role):
    """(role, element names, signals) of each input or output of a traced function."""
    return [(role, list(sigmod.element_names(sigs)), sigs) for role, sigs in signals_by_role]


def signal_of(outs) -> dict[Key, tuple[str, object]]:
    """(role, signal) of every output element of `outs` (from `element_lists`)."""
    out: dict[Key, tuple[str, object]] = {}
    for o, (role, _elems, sigs) in enumerate(outs):
        pos = 0
        for sig in sigs:
            for e in range(sig.size):
                out[(o, pos + e)] = (role, sig)
            pos += sig.size
    return out
