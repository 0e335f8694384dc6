"""Adversarial long runs of a speed controller: valid but hostile input sequences.

Takes a speed-controller `Model`, its builds (`cbuild.Build`, both precisions) and the
configuration; gives `Campaign` statistics: steps run on each side, the worst state
magnitudes per element group, how often the state-health reset fired, and every
violation of the run's properties.

The inputs stay inside their declared ranges (`model.input_ranges`) at every step; what
makes them hostile is their shape. A sequence is `SEGMENTS` pieces, each input drawn
independently per piece by hypothesis strategies (`sequences`):
- held extremes: a range end, zero, or any value of the range, held;
- square waves between two values (range ends favoured), half-period 1 to 4000 samples;
- chirps: a sine sweeping 0.01 to 1000 Hz across the piece (2 kHz sampling);
- random walks, reflected at the range ends;
- for omega_meas also: omega_ref minus an offset at the tuning lock (lock_error, one ulp
  either side, of either sign), held or switching as a square wave, so the lock decision
  of (24) flips as often as possible.
`enable` is 1, 0 or a square wave between them.

Properties checked on every step of every run (C, both precisions, and the Python
reference where it runs):
- every state element is finite;
- the torque command is finite and inside [-torque_max, torque_max], and inside the
  adhesion band of (32) (the clamped band of `adhesion_limit.torque_band`, computed here
  in float64 from the inputs, with a margin of 1e-6 torque_max for the precision) on the
  samples where the PI commands; zero on the samples with an input fault, disabled or
  with a health reset;
- the C equals the Python reference bit for bit on the steps the reference ran.

Search: `run_campaign` runs hypothesis over `sequences` with `target()` on the largest
health index the state reached (`snpi_rbf.health_index`, healthy <= 1; so the search
climbs towards the bounds); a
property failing is shrunk by hypothesis and reported with its shrunk sequence. The
Python reference is slow (about 30 us a step in f64, more in f32): it runs on the first
`reference_steps` steps of every `reference_every`-th example, the C on every step.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..model import Model, input_ranges
from .reference import compare_results, run_reference
from .vectors import VectorSet

#: fewest and most pieces of a sequence
SEGMENTS = (1, 6)
KINDS = ("hold", "square", "chirp", "walk")


@dataclass(frozen=True)
class Piece:
    """One piece of one input: its kind and the numbers that shape it."""
    kind: str
    a: float
    b: float
    period: int = 1
    seed: int = 0


def _piece_values(piece: Piece, n: int, lo: float, hi: float, ts: float) -> np.ndarray:
    k = np.arange(n, dtype=float)
    if piece.kind == "hold":
        v = np.full(n, piece.a)
    elif piece.kind == "square":
        v = np.where((np.arange(n) // max(1, piece.period)) % 2 == 0, piece.a, piece.b)
    elif piece.kind == "chirp":
        f0, f1 = 0.01, 1000.0
        t = k * ts
        dur = max(n * ts, ts)
        phase = 2.0 * math.pi * (f0 * t + 0.5 * (f1 - f0) / dur * t * t)
        mid, amp = 0.5 * (piece.a + piece.b), 0.5 * abs(piece.b - piece.a)
        v = mid + amp * np.sin(phase)
    elif piece.kind == "walk":
        rng = np.random.default_rng(piece.seed)
        step = abs(piece.b - piece.a) * 10.0 ** rng.uniform(-4, -1)
        v = piece.a + np.cumsum(rng.normal(0.0, step, n))
        width = hi - lo                               # reflect into [lo, hi]
        v = np.abs(np.mod(v - lo, 2.0 * width) - width)
        v = hi - v
    else:
        raise ValueError(piece.kind)
    return np.clip(v, lo, hi)


@dataclass(frozen=True)
class Sequence:
    """A hostile input sequence: per input, pieces of the given lengths."""
    lengths: tuple[int, ...]
    pieces: dict            # input name -> tuple of Piece (one per length)
    lock_mode: tuple        # per piece: None, or (offset, period) of omega_meas at the lock

    def rows(self, names: tuple[str, ...], ranges: dict, ts: float, lock_error: float) -> np.ndarray:
        n = sum(self.lengths)
        cols = {}
        for name in names:
            lo, hi = ranges[name]
            parts = [_piece_values(pc, ln, lo, hi, ts)
                     for pc, ln in zip(self.pieces[name], self.lengths)]
            cols[name] = np.concatenate(parts)
        if "omega_meas" in cols:                    # the lock boundary, relative to omega_ref
            start = 0
            lo, hi = ranges["omega_meas"]
            for ln, mode in zip(self.lengths, self.lock_mode):
                if mode is not None:
                    offset, period = mode
                    sign = np.where((np.arange(ln) // max(1, period)) % 2 == 0, 1.0, -1.0)
                    ref = cols["omega_ref"][start:start + ln]
                    cols["omega_meas"][start:start + ln] = np.clip(ref - sign * offset, lo, hi)
                start += ln
        out = np.empty((n, len(names)))
        for i, name in enumerate(names):
            out[:, i] = cols[name]
        return out


def sequences(model: Model, params: dict, total_steps: int):
    """The hypothesis strategy of hostile sequences of `total_steps` steps for `model`."""
    from hypothesis import strategies as st

    ranges = input_ranges(model, params)
    names = tuple(s.name for s in model.inputs)
    lock = float(params["lock_error"]) if "lock_error" in params else 1.0

    def value(name):
        lo, hi = ranges[name]
        special = [lo, hi, 0.0 if lo <= 0.0 <= hi else lo, 0.5 * (lo + hi)]
        return st.one_of(st.sampled_from(special),
                         st.floats(lo, hi, allow_nan=False, allow_infinity=False))

    def piece(name):
        if name == "enable":
            return st.one_of(
                st.builds(Piece, st.just("hold"), st.sampled_from([1.0, 1.0, 0.0]), st.just(0.0)),
                st.builds(Piece, st.just("square"), st.just(1.0), st.just(0.0),
                          st.integers(1, 4000)))
        v = value(name)
        return st.builds(Piece, st.sampled_from(KINDS), v, v, st.integers(1, 4000),
                         st.integers(0, 2 ** 31 - 1))

    lock_offsets = st.sampled_from([lock, math.nextafter(lock, 0.0), math.nextafter(lock, 2 * lock),
                                    float(np.nextafter(np.float32(lock), np.float32(0))),
                                    float(np.nextafter(np.float32(lock), np.float32(10))),
                                    0.5 * lock, 2.0 * lock])
    lock_mode = st.one_of(st.none(), st.tuples(lock_offsets, st.integers(1, 4000)))
    pieces_of = {name: piece(name) for name in names}       # built once, drawn many times
    n_pieces = st.integers(*SEGMENTS)
    cut = st.integers(1, max(1, total_steps - 1))

    @st.composite
    def build(draw):
        k = min(draw(n_pieces), total_steps)
        cuts = sorted(draw(st.lists(cut, min_size=k - 1, max_size=k - 1, unique=True)))
        edges = [0] + cuts + [total_steps]
        lengths = tuple(b - a for a, b in zip(edges, edges[1:]))
        pieces = {name: tuple(draw(pieces_of[name]) for _ in lengths) for name in names}
        modes = tuple(draw(lock_mode) for _ in lengths)
        return Sequence(lengths, pieces, modes)

    return build()


# --------------------------------------------------------------------------- checks
def groups(state_names) -> dict[str, list[int]]:
    """State element columns by group: 'w[3]' -> 'w', 'c[1][2]' -> 'c'."""
    out: dict[str, list[int]] = {}
    for i, name in enumerate(state_names):
        out.setdefault(name.split("[")[0], []).append(i)
    return out


def torque_band(rows: np.ndarray, names, params: dict) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) of the torque command per step, in float64 (adhesion_limit.torque_band)."""
    dom = rows[:, names.index("domega_ref")]
    fx = rows[:, names.index("fx_max")]
    t_max = params["torque_max"]
    inertia = params["j_emulated"] * dom
    adhesion = fx * params["adhesion_lever"]
    hi = np.clip(adhesion - inertia, -t_max, t_max)
    lo = np.clip(-adhesion - inertia, -t_max, t_max)
    return lo, hi


@dataclass
class Tally:
    """What one side (C or the Python reference) in one precision saw."""
    steps: int = 0
    resets: int = 0
    reset_runs: int = 0              # sequences in which the reset fired at least once
    nonfinite_state_steps: int = 0
    torque_out_of_limits: int = 0
    torque_out_of_band: int = 0
    torque_not_zero_when_off: int = 0
    worst_abs: dict = field(default_factory=dict)      # group -> max |element|
    worst_norm: dict = field(default_factory=dict)     # group -> max Euclidean norm
    worst_share: float = 0.0          # largest health index stored (healthy: <= 1)
    worst_share_group: str = ""

    def as_dict(self) -> dict:
        return {k: (round(v, 9) if isinstance(v, float) else v) for k, v in self.__dict__.items()}


def check_run(res, rows: np.ndarray, names, params: dict, status_reset: int, tally: Tally) -> dict:
    """Fold one run (`vectors.Results` over `rows`) into `tally`; return its violations and
    its worst share of a bound."""
    st = np.asarray(res.state, dtype=np.float64)
    n = st.shape[0]
    tally.steps += n
    status = res.outputs["status"].astype(np.int64)
    resets = int(np.count_nonzero(status & status_reset))
    tally.resets += resets
    tally.reset_runs += int(resets > 0)
    finite = np.isfinite(st).all(axis=1)
    tally.nonfinite_state_steps += int(np.count_nonzero(~finite))
    torque = np.asarray(res.outputs["torque_cmd"], dtype=np.float64)
    t_max = params["torque_max"]
    with np.errstate(invalid="ignore"):
        out_lim = ~(np.abs(torque) <= t_max)
        lo, hi = torque_band(rows, names, params)
        margin = 1e-6 * t_max
        in_band = (torque >= lo - margin) & (torque <= hi + margin)
    off = (status & 0x18) != 0           # input fault or disabled: must command zero
    # the band of (32) holds where the PI commands (not off, no reset: zero torque there,
    # which a band of one sign, at a large domega_ref, does not contain)
    out_band = ~in_band & ~off & ((status & status_reset) == 0)
    tally.torque_out_of_limits += int(np.count_nonzero(out_lim))
    tally.torque_out_of_band += int(np.count_nonzero(out_band))
    tally.torque_not_zero_when_off += int(np.count_nonzero(off & (torque != 0.0)))
    by_group = groups(res.state_names)
    blocks = {g: st[:, cols] for g, cols in by_group.items()}
    for g, block in blocks.items():
        with np.errstate(over="ignore", invalid="ignore"):
            worst = float(np.max(np.abs(block))) if block.size else 0.0
            norm = float(np.max(np.sqrt(np.sum(block * block, axis=1))))
        tally.worst_abs[g] = max(tally.worst_abs.get(g, 0.0), worst)
        tally.worst_norm[g] = max(tally.worst_norm.get(g, 0.0), norm)
    # the health index of snpi_rbf.health_index (healthy <= 1), as stored with the state
    share = float(np.nanmax(blocks["health"])) if "health" in blocks else 0.0
    share_group = "health index"
    if share > tally.worst_share:
        tally.worst_share, tally.worst_share_group = share, share_group
    return {"nonfinite_state": int(np.count_nonzero(~finite)),
            "torque_out_of_limits": int(np.count_nonzero(out_lim)),
            "torque_out_of_band": int(np.count_nonzero(out_band)),
            "torque_not_zero_when_off": int(np.count_nonzero(off & (torque != 0.0))),
            "resets": resets, "share": share, "share_group": share_group}


@dataclass
class Campaign:
    model: str
    examples: int = 0
    steps_per_example: int = 0
    c: dict = field(default_factory=dict)          # precision -> Tally
    python: dict = field(default_factory=dict)     # precision -> Tally
    reference_mismatches: dict = field(default_factory=dict)  # precision -> count of runs
    failures: list = field(default_factory=list)
    worst_example: dict = field(default_factory=dict)
    seconds: float = 0.0

    def as_dict(self) -> dict:
        return {"model": self.model, "examples": self.examples,
                "steps_per_example": self.steps_per_example,
                "c": {p: t.as_dict() for p, t in self.c.items()},
                "python_reference": {p: t.as_dict() for p, t in self.python.items()},
                "c_vs_python_runs_not_bit_identical": self.reference_mismatches,
                "failures": self.failures, "worst_example": self.worst_example,
                "seconds": round(self.seconds, 1)}

    @property
    def passed(self) -> bool:
        tallies = list(self.c.values()) + list(self.python.values())
        return (not self.failures and not any(self.reference_mismatches.values())
                and all(t.nonfinite_state_steps == 0 and t.torque_out_of_limits == 0
                        and t.torque_out_of_band == 0 and t.torque_not_zero_when_off == 0
                        for t in tallies))


def describe(seq: Sequence) -> dict:
    """A JSON-able description of a sequence (to re-create it)."""
    return {"lengths": list(seq.lengths),
            "pieces": {k: [p.__dict__ for p in v] for k, v in seq.pieces.items()},
            "lock_mode": [list(m) if m else None for m in seq.lock_mode]}


def run_campaign(model: Model, builds, params: dict, examples: int, steps_per_example: int,
                 precisions=("f64", "f32"), reference_every: int = 1,
                 reference_steps: int = 2000, derandomize: bool = False,
                 progress=None) -> Campaign:
    """The hypothesis search (module docstring); `builds`: precision -> cbuild.Build;
    `derandomize`: the same examples on every run (for tests)."""
    from hypothesis import HealthCheck, Phase, given, settings, target
    from ..controller.input_guard import STATUS_STATE_RESET

    names = tuple(s.name for s in model.inputs)
    ranges = input_ranges(model, params)
    ts = float(params["ts"])
    lock = float(params.get("lock_error", 1.0))
    camp = Campaign(model.name, steps_per_example=steps_per_example)
    for p in precisions:
        camp.c[p], camp.python[p], camp.reference_mismatches[p] = Tally(), Tally(), 0
    started = time.monotonic()
    best = {"share": -1.0}

    @settings(max_examples=examples, deadline=None, database=None, derandomize=derandomize,
              phases=(Phase.generate, Phase.target, Phase.shrink),
              suppress_health_check=list(HealthCheck), print_blob=False)
    @given(seq=sequences(model, params, steps_per_example))
    def search(seq):
        rows = seq.rows(names, ranges, ts, lock)
        vs = VectorSet(names, rows, [("adversarial", rows.shape[0])])
        index = camp.examples
        camp.examples += 1
        problems, share = [], 0.0
        for p in precisions:
            res = builds[p].run(vs, p, params)
            v = check_run(res, rows, names, params, STATUS_STATE_RESET, camp.c[p])
            share = max(share, v["share"])
            if any(v[k] for k in ("nonfinite_state", "torque_out_of_limits",
                                  "torque_out_of_band", "torque_not_zero_when_off")):
                problems.append(("C", p, v))
            if reference_every and index % reference_every == 0 and reference_steps > 0:
                head = vs.head(rows.shape[0]) if reference_steps >= rows.shape[0] else \
                    VectorSet(names, rows[:reference_steps], [("adversarial", reference_steps)])
                ref = run_reference(model, head, p, params=params)
                rv = check_run(ref, head.data, names, params, STATUS_STATE_RESET, camp.python[p])
                if any(rv[k] for k in ("nonfinite_state", "torque_out_of_limits",
                                       "torque_out_of_band", "torque_not_zero_when_off")):
                    problems.append(("python", p, rv))
                got = res if head.n_steps == rows.shape[0] else builds[p].run(head, p, params)
                if not compare_results(ref, got).equal:
                    camp.reference_mismatches[p] += 1
                    problems.append(("C vs python", p, {"steps": head.n_steps}))
            if v["share"] > best["share"]:
                best.update(share=v["share"], group=v["share_group"], precision=p,
                            resets=v["resets"], sequence=describe(seq))
        target(share, label="largest health index of the state (healthy: <= 1)")
        if progress and camp.examples % 10 == 0:
            progress(f"{model.name}: {camp.examples} examples, "
                     f"{camp.c[precisions[0]].steps} C steps per precision, "
                     f"{time.monotonic() - started:.0f} s")
        if problems:
            camp.failures.append({"example": index, "problems": repr(problems),
                                  "sequence": describe(seq)})
        assert not problems, problems

    try:
        search()
    except AssertionError:
        pass                    # recorded in camp.failures; the last one is the shrunk case
    camp.worst_example = best
    camp.seconds = time.monotonic() - started
    return camp


def first_reset(model: Model, build, params: dict, steps: int, precision: str = "f64",
                max_examples: int = 200, shrink: bool = True):
    """hypothesis.find: the simplest hostile sequence (after shrinking; `shrink=False`:
    the first found) of `steps` steps that makes the health reset fire in the C; None
    when the search finds none."""
    from hypothesis import HealthCheck, Phase, find, settings
    from hypothesis.errors import NoSuchExample
    from ..controller.input_guard import STATUS_STATE_RESET

    names = tuple(s.name for s in model.inputs)
    ranges = input_ranges(model, params)
    ts, lock = float(params["ts"]), float(params.get("lock_error", 1.0))

    def fires(seq) -> bool:
        rows = seq.rows(names, ranges, ts, lock)
        res = build.run(VectorSet(names, rows, [("adversarial", rows.shape[0])]), precision, params)
        return bool(np.any(res.outputs["status"].astype(np.int64) & STATUS_STATE_RESET))

    try:
        seq = find(sequences(model, params, steps), fires,
                   settings=settings(max_examples=max_examples, database=None, deadline=None,
                                     suppress_health_check=list(HealthCheck),
                                     phases=(Phase.generate, Phase.shrink) if shrink
                                     else (Phase.generate,)))
    except NoSuchExample:
        return None
    return seq
