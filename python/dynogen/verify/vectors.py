"""Input vector sets of a model and the binary files that carry vectors and results.

Two things live here, both reused by every back-to-back comparison (host C through
cffi, sanitizer runs, Cortex-M through QEMU):

1. `generate_vectors(model, cfg, seed, scale)`: the deterministic (seeded) vector set
   of a model, a list of input sequences (the state is reset at the start of each):
   - a model that brings its own generator (`Model.vectors`) gets that;
   - a model of role "speed-controller": closed-loop-like runs of a dyno against the
     bench model with the model itself in the loop, the boundaries of the speed
     controllers' decisions, bad values in every input, random operating points
     (`speed_vectors`); the columns are the model's input names;
   - any other model: a generic set drawn from the inputs' declared ranges
     (`generic_vectors`): every range end and one ulp beyond it (binary64 and
     binary32), NaN/Inf/+-0/subnormals inserted into running sequences, random
     sequences inside the ranges and across them, resets.
   Same (model, cfg, seed, scale): the same bits.

2. Little-endian binary formats, written and read here, written and read by the
   firmware (firmware_stub/pil/main_pil.c) and the C test programs:

   Vector file (``.dgv``)::

       offset  size  field
       0       8     magic b"DYNGVEC\\0"
       8       4     u32 format version (1)
       12      4     u32 bytes per real: 4 (IEEE binary32) or 8 (IEEE binary64)
       16      4     u32 K, signals per step (the model's inputs, in declaration order;
                     5 for the SNPI-RBF: omega_ref, domega_ref, omega_meas, fx_max, enable)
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

   The firmware and the C runners write L = 0; readers then take the names from the
   model's signal declarations (`reference.declarations(model, params)`).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from ..controller.input_guard import SPEED_CONTROLLER_INPUTS
from ..model import Model
from .ieee import NAN_PATTERNS, exact_difference_pair  # noqa: F401  (re-exported)

VECTOR_MAGIC = b"DYNGVEC\0"
RESULT_MAGIC = b"DYNGRES\0"
TRAILER_MAGIC = b"DYNGEND\0"
FORMAT_VERSION = 1
METRIC_NAME_BYTES = 20

#: the inputs of the speed-controller role, in declaration order (the columns of the
#: default model's vector set)
INPUT_NAMES = tuple(s.name for s in SPEED_CONTROLLER_INPUTS)
#: seed of the default vector sets
SEED = 20241214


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




# --------------------------------------------------------------------------- vector sets

def parts_to_vectors(names: Sequence[str], parts: Sequence[tuple[str, np.ndarray]],
                     seed: int | None) -> VectorSet:
    """A VectorSet from (label, rows) parts whose columns are `names`."""
    data = np.concatenate([np.asarray(rows, dtype=np.float64).reshape(-1, len(names))
                           for _, rows in parts]).astype(np.float64)
    return VectorSet(tuple(names), data, [(label, len(rows)) for label, rows in parts], seed)


def _default_model() -> Model:
    from .. import registry
    return registry.get(registry.DEFAULT)


def generate_vectors(model: Model | None = None, cfg=None, seed: int = SEED,
                     scale: float = 1.0) -> VectorSet:
    """The deterministic vector set of `model` for the bench configuration `cfg`
    (default: the shipped one); see the module docstring for what it holds.

    scale stretches the closed-loop and random sequences (the speed-controller set is
    about 14,000 steps at 1.0; the boundary and bad-value points are always all
    present). Same (model, cfg, seed, scale): the same bits.

    Transitional: called as `generate_vectors(cfg, ...)` or without a model, it gives
    the vector set of the registry's default model.
    """
    from ..config import load_config

    if not isinstance(model, Model):
        if model is not None and cfg is None:        # generate_vectors(cfg, ...)
            cfg = model
        model = _default_model()
    if cfg is None:
        cfg = load_config()
    if not scale > 0.0:
        raise ValueError(f"scale {scale} must be positive")
    names = tuple(s.name for s in model.inputs)
    if model.vectors is not None:
        vs = model.vectors(cfg, seed, scale)
        if not isinstance(vs, VectorSet) or tuple(vs.names) != names:
            raise ValueError(f"model {model.name}: Model.vectors must return a VectorSet "
                             f"with the columns {names}")
        return vs
    if model.role == "speed-controller":
        from .speed_vectors import speed_controller_parts
        parts = speed_controller_parts(model, cfg, seed, scale)
    else:
        from .generic_vectors import generic_parts
        parts = generic_parts(model, cfg, seed, scale)
        if model.drive_parts is not None:
            parts += [(label, np.asarray(rows, dtype=np.float64))
                      for label, rows in model.drive_parts(cfg, seed, scale)]
    return parts_to_vectors(names, parts, seed)
