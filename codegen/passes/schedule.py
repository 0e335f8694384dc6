"""Scheduling: the order of the statements and stores of each block.

Takes the graph (`SSA.nodes`), the `Body` of `specialise.split_body` and the input
and output layouts. Gives, for each block of `Body.blocks()`, its events in statement
order: ("op", node) for a statement, ("store", key) for a store of a non-output
(state) element, ("load", node) for an input read into its local before a store
overwrites it (only where stores swap state elements). `pressure_schedule` keeps few values live: model-source order, each
statement as late as it is needed, inputs read at their first use, state stored as
soon as computed (and after the element it overwrites has been read), so blocks still
carry the source line and the paper's equations. Reordering independent operations
changes no result: every operation keeps its operands.
"""
from __future__ import annotations

from collections import Counter

from .ir import SSA, CodegenError, Key, Node, postorder, reachable
from .specialise import Block, Body

#: ("op", node id), ("store", output element) or ("load", input node read into its local)
Event = tuple[str, object]


def live_order(ssa: SSA) -> list[int]:
    """Live operation nodes in a topological order grouped by source line."""
    nodes = ssa.nodes
    live: set[int] = set()
    todo = list(ssa.outputs.values())
    while todo:
        i = todo.pop()
        if i in live:
            continue
        live.add(i)
        todo.extend(nodes[i].args)
    ops = [i for i in live if nodes[i].op not in ("input", "const")]

    # sort by discovery order of the source line, then by instruction index; nodes
    # without an origin inherit the latest origin among their operands
    def key(i: int) -> tuple[int, int, int]:
        o = nodes[i].origin
        return (o.seq if o else 0, nodes[i].index, i)
    ops.sort(key=key)
    # verify the order is topological (it is by construction; fail loudly otherwise)
    placed: set[int] = set()
    for i in ops:
        for a in nodes[i].args:
            if nodes[a].op not in ("input", "const") and a not in placed:
                raise CodegenError("internal error: statement order is not topological")
        placed.add(i)
    return ops


def schedule(nodes: list[Node], roots) -> list[int]:
    """Operation nodes reachable from `roots` in statement order.

    The order is that of the model source (source line of discovery, then instruction
    index), so blocks carry the line and the paper's equations; a node is moved down
    only as far as needed to follow its operands (a topological order).
    """
    live = [i for i in reachable(nodes, roots) if nodes[i].op not in ("input", "const")]

    def key(i: int) -> tuple[int, int, int]:
        o = nodes[i].origin
        return (o.seq if o else 0, nodes[i].index, i)
    live.sort(key=key)
    placed: set[int] = set()
    order: list[int] = []
    for i in live:
        for j in postorder(nodes, [i]):
            if j not in placed and nodes[j].op not in ("input", "const"):
                placed.add(j)
                order.append(j)
    return order


def _source_key(nodes: list[Node], i: int) -> tuple[int, int, int]:
    o = nodes[i].origin
    return (o.seq if o else 0, nodes[i].index, i)


def pressure_schedule(nodes: list[Node], ops, stores, live_out: set[int],
                      loaded: set[int]) -> list[Event]:
    """Order of the statements of one block that keeps few values live at a time.

    `ops` are the operation nodes of the block, `stores` (key, value node, nodes that
    must be read before) its stores, `live_out` the values used after the block and
    `loaded` the inputs already read. A greedy list scheduler: of the statements whose
    operands are computed, the one that adds the fewest live values (its result, minus
    the operands it uses for the last time, plus inputs it reads first and needs again)
    comes next, ties in model-source order; a store comes as soon as its value is
    computed and the state element it overwrites has been read (an input is read into a
    local at its first use). Reordering independent operations does not change any
    result: every operation keeps its operands. Returns events ("op", node) and
    ("store", key).
    """
    opset = set(ops)
    loaded = set(loaded)
    remaining: Counter = Counter()          # users not yet emitted (ops and stores)
    consumers: dict[int, list[int]] = {}
    waiting: dict[int, int] = {}
    for i in opset:
        args = set(nodes[i].args)
        waiting[i] = sum(1 for a in args if a in opset)
        for a in args:
            remaining[a] += 1
            consumers.setdefault(a, []).append(i)
    for _k, v, _after in stores:
        remaining[v] += 1
    done: set[int] = set()
    ready = {i for i in opset if waiting[i] == 0}
    pending = list(stores)
    events: list[Event] = []

    def available(v: int) -> bool:
        return v not in opset or v in done

    def read_done(x: int) -> bool:          # input x read, or nobody left to read it
        return x in loaded or (remaining[x] == 0 and x not in live_out)

    def use(v: int) -> None:
        remaining[v] -= 1
        if nodes[v].op == "input":
            loaded.add(v)

    def flush() -> None:
        progress = True
        while progress:
            progress = False
            for entry in list(pending):
                key, v, after = entry
                if available(v) and all(read_done(x) for x in after if x != v):
                    pending.remove(entry)
                    use(v)
                    events.append(("store", key))
                    progress = True

    def score(i: int) -> int:
        s = 1
        for a in set(nodes[i].args):
            if nodes[a].op == "const":
                continue
            last = remaining[a] == 1 and a not in live_out
            if nodes[a].op == "input" and a not in loaded:
                s += 0 if last else 1
            elif last:
                s -= 1
        return s

    # as-late-as-possible rank in model-source order: a statement ranks with the
    # earliest of its users (a store with its value), so it waits until it is needed
    rank: dict[int, tuple] = {}
    users: dict[int, list] = {}
    for key, v, _after in stores:
        if v in opset:
            users.setdefault(v, []).append(_source_key(nodes, v))
    topo = [i for i in postorder(nodes, sorted(opset)) if i in opset]
    for i in reversed(topo):
        mine = users.get(i, [])
        rank[i] = min(mine) if mine else _source_key(nodes, i)
        for a in set(nodes[i].args):
            if a in opset:
                users.setdefault(a, []).append(rank[i])

    flush()
    while ready:
        # first what frees or keeps the number of live values, then the next needed
        i = min(ready, key=lambda j: (score(j) > 0, rank[j], _source_key(nodes, j)))
        ready.remove(i)
        done.add(i)
        for a in set(nodes[i].args):
            use(a)
        events.append(("op", i))
        for u in consumers.get(i, ()):
            waiting[u] -= 1
            if waiting[u] == 0:
                ready.add(u)
        flush()
    # stores that wait on each other (the next state moves state elements, s1' = s2 while
    # s2 is overwritten), or on an element an output after the block reads: read the
    # element a store overwrites into its local first
    while pending:
        blocked = [x for _k, v, after in pending if available(v)
                   for x in after if x != v and not read_done(x) and nodes[x].op == "input"]
        if not blocked:
            break
        loaded.add(blocked[0])
        events.append(("load", blocked[0]))
        flush()
    if pending or len(done) != len(opset):     # pragma: no cover - cannot happen
        raise CodegenError("internal error: statements left unscheduled")
    return events


def _inputs_read(nodes: list[Node], block: Block) -> set[int]:
    """The inputs a block reads: operands of its statements, values of its stores."""
    used = [a for i in block.ops for a in nodes[i].args]
    used += [block.values[k] for k in block.early] + block.tail
    return {v for v in used if nodes[v].op == "input"}


def schedule_body(nodes: list[Node], body: Body, ins, outs) -> list[list[Event]]:
    """`pressure_schedule` of every block of `body.blocks()`, in that order.

    A state store comes after the reads of the `in` inputs and of the state element it
    overwrites (by the statements, or by an output the block writes at its end); the
    branches start with the inputs the common part has read.
    """
    input_node = {node.ref: k for k, node in enumerate(nodes) if node.op == "input"}
    in_nodes = {k for k, node in enumerate(nodes)
                if node.op == "input" and ins[node.ref[0]][0] not in ("state", "params")}

    def old_value(key: Key) -> int | None:
        """Input node of the element an output overwrites (a state element), if read."""
        role, elems, _sigs = outs[key[0]]
        for k, (r, e_in, _s) in enumerate(ins):
            if r == role and e_in == elems:
                return input_node.get((k, key[1]))
        return None

    def events(block: Block, loaded: set[int]) -> list[Event]:
        stores = []
        live_out = set(block.live_out)
        for key in block.early:
            after = set(in_nodes)
            old = old_value(key)
            if old is not None:
                after.add(old)
                if old in block.tail:        # an output of this block reads the old value
                    live_out.add(old)
            stores.append((key, block.values[key], after))
        return pressure_schedule(nodes, block.ops, stores, live_out, loaded)

    out = [events(body.common, set())]
    if body.hold is not None:
        loaded = _inputs_read(nodes, body.common)
        out += [events(body.hold.branches[v], loaded) for v in (True, False)]
    return out
