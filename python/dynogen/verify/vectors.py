"""Test vectors for the controller and the binary files that carry vectors and results.

Two things live here, both reused by every back-to-back comparison (host C through
cffi, Cortex-M through QEMU):

1. `generate_vectors`: a deterministic (seeded) set of input sequences for the
   controller's `step`, covering
   - the operating ranges of the scenarios: closed-loop-like runs of a dyno
     following DLC-, split-mu- and drive-cycle-like speed references (0 to about
     1000 rad/s), with accelerations, load disturbances, adhesion limits
     fx_max from 0 to about 3000 N and mu drops, speed-sensor quantisation;
   - the boundaries of every decision in the step: |e| exactly at the tuning lock
     threshold `lock_error` and one ulp either side (for f64 and for f32), gains
     driven into their clamps, torque saturation at the dyno limit, the adhesion
     limit active and inactive, `enable` at and around 0.5 and its range ends,
     every input at and just beyond its valid range;
   - bad values in each input: NaN (quiet, signalling, negative), +-Inf, +-0,
     subnormals (f64 and f32), huge magnitudes, inserted into running sequences
     so that state holding and recovery are exercised.
   The controller has state, so the set is a list of sequences; the state is reset
   (init values) at the start of each sequence.

2. Little-endian binary formats, written and read here, written and read by the
   firmware (firmware_stub/pil/main_pil.c) and usable from C harnesses:

   Vector file (``.dgv``)::

       offset  size  field
       0       8     magic b"DYNGVEC\\0"
       8       4     u32 format version (1)
       12      4     u32 bytes per real: 4 (IEEE binary32) or 8 (IEEE binary64)
       16      4     u32 K, signals per step (5 for the SNPI-RBF: omega_ref,
                     domega_ref, omega_meas, fx_max, enable)
       20      4     u32 N, steps in the file
       24      4     u32 S, sequences (state reset at the start of each)
       28      4     u32 data offset D from the start of the file (multiple of 8)
       32      4*S   u32 length of each sequence (they add up to N)
       ...           K signal names, then S sequence labels, each UTF-8 and
                     NUL-terminated; zero padding up to D
       D       N*K*r step records: the K reals of step 0, of step 1, ...

   Result file (``.dgr``)::

       offset  size  field
       0       8     magic b"DYNGRES\\0"
       8       4     u32 format version (1)
       12      4     u32 bytes per real r: 4 or 8
       16      4     u32 O, outputs per step
       20      4     u32 X, state elements per step
       24      4     u32 P, parameter elements
       28      4     u32 N, steps
       32      4     u32 R, bytes per record = (reals among O)*r + 4*(uint32 among O) + X*r
       36      4     u32 L, bytes of the names block (0: no names)
       40      O     output kinds, one byte each: b"f" real, b"u" uint32;
                     zero padding to a multiple of 4
       ...     L     names block: O output names, X state element names, P
                     parameter element names, each UTF-8 and NUL-terminated
                     (padded with zeros to a multiple of 4)
       ...     P*r   parameter values the run used (declaration order, flattened)
       ...     N*R   records, no padding: the O outputs (kind by kind), then the X
                     state elements after the step, all in declaration order,
                     arrays row-major
       ...           optional trailer: magic b"DYNGEND\\0", u32 M, then M entries of
                     (20-byte NUL-padded ASCII name, u32 value): run figures
                     (stack depths, sizes, ...)

   The firmware writes L = 0; readers then take the names from the controller's
   signal declarations (`dynogen.controller.snpi_rbf`).
"""
from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

VECTOR_MAGIC = b"DYNGVEC\0"
RESULT_MAGIC = b"DYNGRES\0"
TRAILER_MAGIC = b"DYNGEND\0"
FORMAT_VERSION = 1
METRIC_NAME_BYTES = 20

INPUT_NAMES = ("omega_ref", "domega_ref", "omega_meas", "fx_max", "enable")


class FormatError(ValueError):
    """A vector or result file is malformed or does not match what was expected."""


def real_dtype(precision: str) -> np.dtype:
    """numpy little-endian dtype of one real for 'f64' or 'f32'."""
    if precision == "f64":
        return np.dtype("<f8")
    if precision == "f32":
        return np.dtype("<f4")
    raise ValueError(f"unknown precision {precision!r}: expected 'f64' or 'f32'")


def _precision_of_size(size: int) -> str:
    if size == 8:
        return "f64"
    if size == 4:
        return "f32"
    raise FormatError(f"bytes per real is {size}: expected 4 or 8")


# --------------------------------------------------------------------------- vector set

@dataclass
class VectorSet:
    """Input sequences for a controller.

    data: (N, K) array, one row per step, columns in `names` order (float64 when
        generated; the file's precision when read back).
    sequences: (label, length) per sequence, lengths adding up to N; the state is
        reset at the start of each.
    """
    names: tuple[str, ...]
    data: np.ndarray
    sequences: list[tuple[str, int]]
    seed: int | None = None

    def __post_init__(self) -> None:
        self.data = np.asarray(self.data)
        if self.data.ndim != 2 or self.data.shape[1] != len(self.names):
            raise ValueError(f"data must be (N, {len(self.names)}), got {self.data.shape}")
        total = sum(n for _, n in self.sequences)
        if total != self.data.shape[0]:
            raise ValueError(f"sequence lengths add up to {total}, data has {self.data.shape[0]} rows")
        if any(n <= 0 for _, n in self.sequences):
            raise ValueError("every sequence needs at least one step")

    @property
    def n_steps(self) -> int:
        return int(self.data.shape[0])

    def starts(self) -> np.ndarray:
        """Index of the first step of each sequence."""
        lengths = np.array([n for _, n in self.sequences], dtype=np.int64)
        return np.concatenate(([0], np.cumsum(lengths)[:-1])).astype(np.int64)

    def reset_mask(self) -> np.ndarray:
        """Boolean per step: True where the state is reset before the step."""
        mask = np.zeros(self.n_steps, dtype=bool)
        mask[self.starts()] = True
        return mask

    def as_precision(self, precision: str) -> np.ndarray:
        """The data rounded to the precision's reals (what a run of that precision sees)."""
        with np.errstate(over="ignore", invalid="ignore"):
            return self.data.astype(real_dtype(precision))

    def column(self, name: str) -> np.ndarray:
        return self.data[:, self.names.index(name)]

    def head(self, n_steps: int) -> "VectorSet":
        """The first sequences whose lengths fit in n_steps (at least one sequence)."""
        seqs, total = [], 0
        for label, n in self.sequences:
            if seqs and total + n > n_steps:
                break
            seqs.append((label, n))
            total += n
        return VectorSet(self.names, self.data[:total].copy(), seqs, self.seed)


def _nul_strings(items: Iterable[str]) -> bytes:
    return b"".join(s.encode("utf-8") + b"\0" for s in items)


def _pad(b: bytes, multiple: int) -> bytes:
    return b + b"\0" * ((-len(b)) % multiple)


def write_vectors(path: str | Path, vectors: VectorSet, precision: str = "f64") -> Path:
    """Write a vector file with reals of `precision` (values rounded to it)."""
    path = Path(path)
    dt = real_dtype(precision)
    k = len(vectors.names)
    n = vectors.n_steps
    s = len(vectors.sequences)
    table = struct.pack(f"<{s}I", *(length for _, length in vectors.sequences))
    names = _nul_strings(vectors.names) + _nul_strings(label for label, _ in vectors.sequences)
    head_len = 32 + len(table) + len(names)
    offset = head_len + ((-head_len) % 8)
    header = VECTOR_MAGIC + struct.pack("<6I", FORMAT_VERSION, dt.itemsize, k, n, s, offset)
    blob = header + table + names
    blob += b"\0" * (offset - len(blob))
    data = np.ascontiguousarray(vectors.as_precision(precision))
    with open(path, "wb") as f:
        f.write(blob)
        f.write(data.tobytes(order="C"))
    return path


def read_vectors(path: str | Path) -> tuple[VectorSet, str]:
    """Read a vector file: (VectorSet with data in the file's precision, precision)."""
    raw = Path(path).read_bytes()
    if len(raw) < 32 or raw[:8] != VECTOR_MAGIC:
        raise FormatError(f"{path}: not a dynogen vector file (magic)")
    version, size, k, n, s, offset = struct.unpack_from("<6I", raw, 8)
    if version != FORMAT_VERSION:
        raise FormatError(f"{path}: format version {version}, expected {FORMAT_VERSION}")
    precision = _precision_of_size(size)
    lengths = struct.unpack_from(f"<{s}I", raw, 32)
    strings = raw[32 + 4 * s:offset].split(b"\0")
    if len(strings) < k + s:
        raise FormatError(f"{path}: names block too short")
    names = tuple(x.decode("utf-8") for x in strings[:k])
    labels = [x.decode("utf-8") for x in strings[k:k + s]]
    expected = offset + n * k * size
    if len(raw) != expected:
        raise FormatError(f"{path}: {len(raw)} bytes, expected {expected} for {n} steps")
    data = np.frombuffer(raw, dtype=real_dtype(precision), count=n * k, offset=offset).reshape(n, k)
    return VectorSet(names, data.copy(), list(zip(labels, lengths))), precision


# --------------------------------------------------------------------------- results

@dataclass
class Results:
    """Outputs and state of a controller run, one row per step.

    outputs: name -> (N,) array (reals in the run's precision, status as uint32).
    state: (N, X) array of the state elements after each step, `state_names` order.
    params: (P,) parameter values the run used (may be empty).
    metrics: run figures from the trailer (name -> int).
    """
    precision: str
    output_names: tuple[str, ...]
    output_kinds: tuple[str, ...]          # "f" real, "u" uint32
    state_names: tuple[str, ...]
    outputs: dict[str, np.ndarray]
    state: np.ndarray
    params: np.ndarray = field(default_factory=lambda: np.zeros(0))
    param_names: tuple[str, ...] = ()
    metrics: dict[str, int] = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        return int(self.state.shape[0])

    def record_dtype(self) -> np.dtype:
        return _record_dtype(self.precision, self.output_names, self.output_kinds, self.state_names)

    def signal(self, name: str) -> np.ndarray:
        """An output by name, or a state element as 'state.w[2]'."""
        if name.startswith("state."):
            return self.state[:, self.state_names.index(name[6:])]
        return self.outputs[name]

    def signals(self) -> list[tuple[str, np.ndarray]]:
        """Every output, then every state element as 'state.<element>'."""
        out = [(n, self.outputs[n]) for n in self.output_names]
        out += [(f"state.{n}", self.state[:, i]) for i, n in enumerate(self.state_names)]
        return out


def _record_dtype(precision, output_names, output_kinds, state_names) -> np.dtype:
    real = real_dtype(precision)
    fields = []
    for name, kind in zip(output_names, output_kinds):
        fields.append((f"out.{name}", real if kind == "f" else np.dtype("<u4")))
    fields.append(("state", real, (len(state_names),)))
    return np.dtype(fields)


def write_results(path: str | Path, results: Results, names: bool = True) -> Path:
    """Write a result file (names block included unless names=False)."""
    path = Path(path)
    real = real_dtype(results.precision)
    o, x = len(results.output_names), len(results.state_names)
    params = np.asarray(results.params, dtype=real)
    p = params.size
    rec_dt = results.record_dtype()
    n = results.n_steps
    kinds = _pad("".join(results.output_kinds).encode("ascii"), 4)
    if names:
        param_names = results.param_names or tuple(f"p{i}" for i in range(p))
        block = _pad(_nul_strings(results.output_names) + _nul_strings(results.state_names)
                     + _nul_strings(param_names), 4)
    else:
        block = b""
    header = RESULT_MAGIC + struct.pack("<8I", FORMAT_VERSION, real.itemsize, o, x, p, n,
                                        rec_dt.itemsize, len(block))
    rec = np.zeros(n, dtype=rec_dt)
    for name in results.output_names:
        rec[f"out.{name}"] = results.outputs[name]
    rec["state"] = results.state
    trailer = b""
    if results.metrics:
        trailer = TRAILER_MAGIC + struct.pack("<I", len(results.metrics))
        for key, value in results.metrics.items():
            raw = key.encode("ascii")[:METRIC_NAME_BYTES - 1]
            trailer += raw + b"\0" * (METRIC_NAME_BYTES - len(raw)) + struct.pack("<I", int(value))
    with open(path, "wb") as f:
        f.write(header + kinds + block + params.tobytes() + rec.tobytes() + trailer)
    return path


def read_results(path: str | Path, output_names: Sequence[str] | None = None,
                 state_names: Sequence[str] | None = None,
                 param_names: Sequence[str] | None = None) -> Results:
    """Read a result file. Names come from the file's names block, else from the
    arguments (which must then match the counts in the header)."""
    raw = Path(path).read_bytes()
    if len(raw) < 40 or raw[:8] != RESULT_MAGIC:
        raise FormatError(f"{path}: not a dynogen result file (magic)")
    version, size, o, x, p, n, rec_bytes, names_len = struct.unpack_from("<8I", raw, 8)
    if version != FORMAT_VERSION:
        raise FormatError(f"{path}: format version {version}, expected {FORMAT_VERSION}")
    precision = _precision_of_size(size)
    pos = 40
    kinds = tuple(chr(c) for c in raw[pos:pos + o])
    if any(k not in "fu" for k in kinds):
        raise FormatError(f"{path}: output kinds {kinds!r}: expected 'f' or 'u' each")
    pos += o + ((-o) % 4)
    if names_len:
        strings = [s.decode("utf-8") for s in raw[pos:pos + names_len].split(b"\0")]
        out_n, st_n, par_n = strings[:o], strings[o:o + x], strings[o + x:o + x + p]
    else:
        out_n, st_n, par_n = output_names, state_names, param_names
        if out_n is None or st_n is None:
            raise FormatError(f"{path}: no names block; pass output_names and state_names")
        if len(out_n) != o or len(st_n) != x:
            raise FormatError(
                f"{path}: the file has {o} outputs and {x} state elements, the declarations "
                f"{len(out_n)} and {len(st_n)}: the C and the model do not match")
        if par_n is not None and len(par_n) != p:
            raise FormatError(f"{path}: the file has {p} parameter elements, the declarations "
                              f"{len(par_n)}: the C and the model do not match")
    pos += names_len
    real = real_dtype(precision)
    params = np.frombuffer(raw, dtype=real, count=p, offset=pos).copy()
    pos += p * size
    rec_dt = _record_dtype(precision, tuple(out_n), kinds, tuple(st_n))
    if rec_dt.itemsize != rec_bytes:
        raise FormatError(f"{path}: record size {rec_bytes} bytes, the layout gives {rec_dt.itemsize}")
    end = pos + n * rec_bytes
    if len(raw) < end:
        raise FormatError(f"{path}: truncated: {n} records of {rec_bytes} bytes expected")
    rec = np.frombuffer(raw, dtype=rec_dt, count=n, offset=pos)
    metrics = {}
    tail = raw[end:]
    if tail:
        if tail[:8] != TRAILER_MAGIC:
            raise FormatError(f"{path}: unexpected bytes after the records")
        (m,) = struct.unpack_from("<I", tail, 8)
        entry = METRIC_NAME_BYTES + 4
        if len(tail) != 12 + m * entry:
            raise FormatError(f"{path}: trailer size does not match its {m} entries")
        for i in range(m):
            off = 12 + i * entry
            name = tail[off:off + METRIC_NAME_BYTES].split(b"\0")[0].decode("ascii")
            (value,) = struct.unpack_from("<I", tail, off + METRIC_NAME_BYTES)
            metrics[name] = value
    outputs = {name: rec[f"out.{name}"].copy() for name in out_n}
    return Results(precision, tuple(out_n), kinds, tuple(st_n), outputs, rec["state"].copy(),
                   params, tuple(par_n or ()), metrics)


# --------------------------------------------------------------------------- generator

#: bit patterns of the NaNs used as bad inputs (IEEE binary64)
NAN_PATTERNS = (
    0x7FF8000000000000,   # default quiet NaN
    0xFFF8000000000000,   # negative quiet NaN
    0x7FF8000000000123,   # quiet NaN with payload
    0x7FF4000000000000,   # signalling NaN (top payload bit survives the f32 conversion)
    0x7FF0000000000001,   # signalling NaN, lowest payload
)


def _f64_from_bits(bits: int) -> float:
    return float(np.array([bits], dtype="<u8").view("<f8")[0])


def _round(x: float, precision: str) -> float:
    """x rounded to the precision, returned as a Python float."""
    if precision == "f32":
        with np.errstate(over="ignore"):
            return float(np.float32(x))
    return float(x)


def _next(x: float, toward: float, precision: str) -> float:
    if precision == "f32":
        return float(np.nextafter(np.float32(x), np.float32(toward)))
    return math.nextafter(x, toward)


def _sub(a: float, b: float, precision: str) -> float:
    if precision == "f32":
        return float(np.float32(a) - np.float32(b))
    return a - b


def exact_difference_pair(y: float, e: float, precision: str, search: int = 64) -> float | None:
    """A reference r (representable in the precision) with fl(r - y) == e exactly,
    or None. y and e must be representable in the precision."""
    r = _round(y + e, precision)
    candidates = [r]
    lo = hi = r
    for _ in range(search):
        lo = _next(lo, -math.inf, precision)
        hi = _next(hi, math.inf, precision)
        candidates += [lo, hi]
    for c in candidates:
        if _sub(c, y, precision) == e:
            return c
    return None


def _bracket(y: float, e: float, precision: str) -> tuple[float, float]:
    """References r_lo, r_hi next to each other with fl(r_lo - y) < e < fl(r_hi - y)
    (or equal): the closest an error at speed y gets to e from either side."""
    r = _round(y + e, precision)
    while _sub(r, y, precision) > e:
        r = _next(r, -math.inf, precision)
    while _sub(r, y, precision) < e:
        r = _next(r, math.inf, precision)
    hi = r
    lo = _next(r, -math.inf, precision)
    return lo, hi


@dataclass(frozen=True)
class _Bench:
    """The bench model of `dynogen.plant.bench`, used to make closed-loop-like sequences."""
    plant: object             # dynogen.plant.params.PlantParams
    ts: float
    inertia: float            # DM + dyno rotor, kg*m^2
    substeps: int
    gear: float
    radius: float
    wheel_load: float         # N, static load of the driven wheel


def _bench_of(cfg) -> _Bench:
    from ..plant.params import plant_params
    ts = cfg.controller.sample_time
    return _Bench(
        plant=plant_params(cfg),
        ts=ts,
        inertia=cfg.bench.dm_inertia + cfg.bench.dyno_inertia,
        substeps=max(1, int(round(ts / cfg.bench.plant_step))),
        gear=cfg.driveline.gear_ratio,
        radius=cfg.vehicle.rolling_radius,
        wheel_load=cfg.vehicle.mass * cfg.vehicle.gravity / 4.0,
    )


def _closed_loop(bench: _Bench, params: dict, omega_ref: np.ndarray, domega_ref: np.ndarray,
                 fx_max: np.ndarray, load: np.ndarray, enable: np.ndarray,
                 omega0: float) -> np.ndarray:
    """Run the float reference controller against the bench model; return the
    controller inputs seen each sample, (N, 5) in INPUT_NAMES order.

    The drive motor supplies inertia * domega_ref + load (the load the dyno must
    take); the bench (shaft, dyno torque lag, encoder) is `dynogen.plant.bench`.
    """
    from ..controller.snpi_rbf import initial_state, params_in, step
    from ..ops import FLOAT64
    from ..plant import bench as bench_model

    ops = FLOAT64
    pp = bench.plant
    p = params_in(params, ops)
    state = initial_state(p, ops)
    n = omega_ref.size
    rows = np.zeros((n, 5))
    b = bench_model.initial_bench_state(omega0)
    counts_prev = bench_model.encoder_count(b.theta_d, pp)
    omega_meas = omega0
    for k in range(n):
        inputs = {"omega_ref": float(omega_ref[k]), "domega_ref": float(domega_ref[k]),
                  "omega_meas": omega_meas, "fx_max": float(fx_max[k]),
                  "enable": float(enable[k])}
        rows[k] = [inputs[name] for name in INPUT_NAMES]
        state, out = step(state, inputs, p, ops)
        torque_dm = bench.inertia * float(domega_ref[k]) + float(load[k])
        for _ in range(bench.substeps):
            b = bench_model.bench_step(b, torque_dm, out["torque_cmd"], pp)
        counts = bench_model.encoder_count(b.theta_d, pp)
        omega_meas = bench_model.measured_speed(counts, counts_prev, pp)
        counts_prev = counts
    return rows


def _smooth_profile(rng: np.random.Generator, n: int, ts: float, levels: Sequence[float],
                    accel_max: float) -> tuple[np.ndarray, np.ndarray]:
    """A speed reference through `levels` with accelerations up to accel_max; the
    acceleration is the exact difference quotient of the speed."""
    omega = np.empty(n)
    w = levels[0]
    targets = list(levels[1:]) or [levels[0]]
    seg = max(1, n // len(targets))
    for k in range(n):
        target = targets[min(k // seg, len(targets) - 1)]
        step_max = accel_max * ts
        w = w + float(np.clip(target - w, -step_max, step_max))
        omega[k] = w
    domega = np.diff(omega, prepend=omega[0]) / ts
    return omega, domega


def _scenario_sequences(rng, bench: _Bench, params: dict, scale: float) -> list[tuple[str, np.ndarray]]:
    """Closed-loop-like runs shaped after the three scenarios and a load-step test."""
    ts = bench.ts
    per_mps = bench.gear / bench.radius          # rad/s of the dyno per m/s of the vehicle
    fz = bench.wheel_load
    seqs = []

    def length(base):
        return max(20, int(base * scale))

    # DLC: 20 km/h, lane-change wheel speed swings, mu 0.4, tyre load transfer
    n = length(1200)
    t = np.arange(n) * ts
    v = 20.0 / 3.6
    swing = 0.04 * np.sin(2 * np.pi * 0.5 * t) * (t > 0.1)
    omega_ref = v * per_mps * (1.0 + swing)
    domega = np.diff(omega_ref, prepend=omega_ref[0]) / ts
    fx = 0.4 * fz * (1.0 + 0.3 * np.sin(2 * np.pi * 0.5 * t + 0.3))
    load = -0.3 * fx * bench.radius / bench.gear * (1.0 + 0.2 * rng.standard_normal(n))
    seqs.append(("dlc-like 20 km/h", _closed_loop(bench, params, omega_ref, domega, fx, load,
                                                  np.ones(n), omega_ref[0])))

    # split-mu: mu 0.4 -> 0.03 -> 0.4 with drive torque above the low adhesion (spin-up)
    n = length(1200)
    t = np.arange(n) * ts
    omega_ref = np.full(n, v * per_mps)
    mu = np.where((t > 0.2 * t[-1]) & (t < 0.6 * t[-1]), 0.03, 0.4)
    fx = mu * fz
    load = -np.minimum(0.2 * 0.4 * fz, fx * 1.5) * bench.radius / bench.gear
    load += np.where(mu < 0.1, 8.0, 0.0)     # anti-slip lags: drive torque above the grip
    seqs.append(("split-mu-like mu drop", _closed_loop(bench, params, omega_ref, np.zeros(n), fx,
                                                       load, np.ones(n), omega_ref[0])))

    # drive cycle: accelerations and decelerations up to motorway speed and back
    n = length(2400)
    levels = [0.0, 15 / 3.6 * per_mps, 0.0, 50 / 3.6 * per_mps, 120 / 3.6 * per_mps,
              180 / 3.6 * per_mps, 90 / 3.6 * per_mps, 10.0]
    accel = 3.0 * per_mps                     # 3 m/s^2 at the wheel
    omega_ref, domega = _smooth_profile(rng, n, ts, levels, accel)
    fx = np.clip(0.4 * fz + 600.0 * rng.standard_normal(n).cumsum() / np.sqrt(n), 0.0, 3000.0)
    load = -(0.013 * 2100 * 9.81 / 4 + 0.5 * 1.2 * 0.316 * 2.22 / 4 * (omega_ref / per_mps) ** 2) \
        * bench.radius / bench.gear
    seqs.append(("drive-cycle-like 0-1000 rad/s",
                 _closed_loop(bench, params, omega_ref, domega, fx, load, np.ones(n), 0.0)))

    # load steps at fixed speeds: errors beyond the lock threshold, saturation, recovery
    for w in (0.0, 300.0, 950.0):
        n = length(500)
        k = np.arange(n)
        load = np.where((k // max(1, n // 5)) % 2 == 1, 120.0, -40.0)
        fx = np.where(k < n // 2, 3000.0, 900.0)
        seqs.append((f"load steps at {w:g} rad/s",
                     _closed_loop(bench, params, np.full(n, w), np.zeros(n), fx, load,
                                  np.ones(n), w)))
    return seqs


def _boundary_sequences(params: dict, scale: float) -> list[tuple[str, np.ndarray]]:
    """Points at and around every decision of the step, one per sample, each after a
    short settling run."""
    seqs = []
    fx_nominal = 2000.0

    def seq(label, points, settle=(0.0, 0.0, 0.0, fx_nominal, 1.0), n_settle=8):
        rows = [settle] * n_settle + list(points)
        seqs.append((label, np.array(rows, dtype=float)))

    # tuning lock: |e| exactly at lock_error, and one ulp either side, for each precision
    for precision in ("f64", "f32"):
        lock = _round(params["lock_error"], precision)
        targets = [lock, _next(lock, math.inf, precision), _next(lock, -math.inf, precision)]
        targets += [-x for x in targets]
        points = []
        for y in (0.0, 37.5, 111.8, 733.0):
            y = _round(y, precision)
            for e in targets:
                r = exact_difference_pair(y, e, precision)
                if r is not None:
                    points.append((r, 0.0, y, fx_nominal, 1.0))
                    points.append((y, 0.0, y, fx_nominal, 1.0))
            if y != 0.0:
                # no exact pair at this speed: the two references whose errors
                # bracket +-lock_error most tightly
                for sign in (1.0, -1.0):
                    for r in _bracket(y, sign * lock, precision):
                        points.append((r, 0.0, y, fx_nominal, 1.0))
                        points.append((y, 0.0, y, fx_nominal, 1.0))
        seq(f"lock threshold ({precision})", points, settle=(0.0, 0.0, 0.0, fx_nominal, 1.0))

    # gains into their clamps: an error held just below the lock threshold (kp moves
    # by eta e^2 dy/du per sample, ki by eta e dy/du xi). Held positive, both gains
    # grow (kp into kp_max); then reversed, e and the integral xi have opposite signs
    # and ki falls into ki_min. Operating points and lengths are those where the
    # identified dy/du does so within the run.
    lock = params["lock_error"]
    for y, n_up, n_down in ((200.0, 1500, 600), (400.0, 1500, 600), (50.0, 1000, 0)):
        pts = ([(y + 0.95 * lock, 0.0, y, fx_nominal, 1.0)] * n_up
               + [(y - 0.95 * lock, 0.0, y, fx_nominal, 1.0)] * n_down)
        seq(f"gain drift at {y:g} rad/s, e=+0.95*lock then -0.95*lock", pts, n_settle=0)

    # torque saturation at the dyno limit (adhesion band wider than the dyno limit),
    # adhesion limit active (narrow band) and inactive
    lever = params["adhesion_lever"]
    wide = 1.5 * params["torque_max"] / lever
    pts = []
    for e in (60.0, -60.0, 200.0, -200.0, 0.5, -0.5):
        for fx in (wide, 10 * wide, 3000.0, 500.0, 50.0, 0.0):
            for domega in (0.0, 2000.0, -2000.0):
                pts.append((100.0 + e, domega, 100.0, fx, 1.0))
    seq("saturation and adhesion band", pts, settle=(100.0, 0.0, 100.0, fx_nominal, 1.0))

    # enable and the ends of every valid range
    ol, dl, fl = params["omega_limit"], params["domega_limit"], params["fx_max_limit"]
    pts = []
    for en in (0.0, -0.0, 0.5, math.nextafter(0.5, 1.0), math.nextafter(0.5, 0.0), 1.0,
               math.nextafter(1.0, 2.0), -5e-324, float(np.nextafter(np.float32(0.5), np.float32(1))),
               float(np.nextafter(np.float32(1.0), np.float32(2)))):
        pts.append((10.0, 0.0, 9.0, fx_nominal, en))
    for lim, col in ((ol, 0), (dl, 1), (ol, 2), (fl, 3)):
        for v in (lim, -lim, math.nextafter(lim, math.inf), -math.nextafter(lim, math.inf),
                  float(np.nextafter(np.float32(lim), np.float32(math.inf))), 0.99 * lim):
            row = [10.0, 0.0, 9.0, fx_nominal, 1.0]
            row[col] = v
            pts.append(tuple(row))
            pts.append((10.0, 0.0, 9.0, fx_nominal, 1.0))
    seq("enable and range limits", pts, settle=(10.0, 0.0, 9.0, fx_nominal, 1.0))
    return seqs


def _bad_values() -> list[float]:
    f32_tiny = float(np.float32(1.0e-45))             # smallest f32 subnormal
    vals = [_f64_from_bits(b) for b in NAN_PATTERNS]
    vals += [math.inf, -math.inf, 0.0, -0.0,
             5e-324, -5e-324, 2.2250738585072009e-308, -1.0e-310,   # f64 subnormals
             f32_tiny, -f32_tiny, 1.0e-40, 1.1754942e-38,            # f32 subnormals
             1.0e300, -1.0e300, 1.7976931348623157e308, 3.4028235e38,
             3.5e38, -3.5e38, 1.0e38, 1.0e20, -1.0e20]
    return vals


def _bad_value_sequences(rng, params: dict, scale: float) -> list[tuple[str, np.ndarray]]:
    """Every bad value in every input, inside a running sequence: state must be held
    while the input is bad and the controller recover afterwards."""
    seqs = []
    bad = _bad_values()
    for col, name in enumerate(INPUT_NAMES):
        rows = []
        w = 80.0 + 40.0 * col
        for i, v in enumerate(bad):
            for _ in range(3):                           # normal operation
                rows.append([w + 0.3 * rng.standard_normal(), 5.0, w, 1500.0, 1.0])
            row = [w + 0.3, 5.0, w, 1500.0, 1.0]
            row[col] = v
            rows.append(row)
            if i % 4 == 0:                               # runs of bad values
                rows.append(row)
                rows.append(row)
        rows += [[w, 0.0, w, 1500.0, 1.0]] * 5
        seqs.append((f"bad values in {name}", np.array(rows)))
    # several bad inputs at once
    rows = []
    for v in bad:
        rows.append([v, v, v, v, v])
        rows.append([50.0, 0.0, 49.0, 1000.0, 1.0])
    seqs.append(("bad values in every input", np.array(rows)))
    return seqs


def _random_sequences(rng, params: dict, scale: float) -> list[tuple[str, np.ndarray]]:
    """Independent random points over the operating ranges (state carried along)."""
    n = max(50, int(800 * scale))
    omega = rng.uniform(0.0, 1000.0, n)
    e = rng.normal(0.0, 2.0 * params["lock_error"], n) * rng.choice([1.0, 10.0], n, p=[0.8, 0.2])
    domega = rng.normal(0.0, 300.0, n) * rng.choice([1.0, 10.0], n, p=[0.9, 0.1])
    fx = rng.uniform(0.0, 3000.0, n)
    enable = rng.choice([1.0, 0.0], n, p=[0.95, 0.05])
    rows = np.column_stack([omega + e, domega, omega, fx, enable])
    seqs = [("random operating points", rows)]
    # a slow random walk (states evolving smoothly, no plant)
    n = max(50, int(800 * scale))
    y = 200.0 + np.cumsum(rng.normal(0.0, 0.5, n))
    r = y + rng.normal(0.0, 0.6 * params["lock_error"], n)
    rows = np.column_stack([r, rng.normal(0.0, 20.0, n), y, np.full(n, 2500.0), np.ones(n)])
    seqs.append(("random walk near the lock threshold", rows))
    return seqs


def generate_vectors(cfg=None, seed: int = 20241214, scale: float = 1.0) -> VectorSet:
    """The deterministic vector set for the bench configuration `cfg` (default: the
    shipped one). `scale` stretches the closed-loop and random sequences (1.0: about
    14,000 steps; the boundary and bad-value points are always all present).
    Same (cfg, seed, scale): the same bits."""
    from ..config import load_config
    from ..controller.snpi_rbf import params_from_config

    if cfg is None:
        cfg = load_config()
    if not scale > 0.0:
        raise ValueError(f"scale {scale} must be positive")
    params = params_from_config(cfg)
    rng = np.random.default_rng(seed)
    bench = _bench_of(cfg)
    parts = []
    parts += _scenario_sequences(rng, bench, params, scale)
    parts += _boundary_sequences(params, scale)
    parts += _bad_value_sequences(rng, params, scale)
    parts += _random_sequences(rng, params, scale)
    data = np.concatenate([rows for _, rows in parts]).astype(np.float64)
    return VectorSet(INPUT_NAMES, data, [(label, len(rows)) for label, rows in parts], seed)
