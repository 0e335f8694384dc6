"""ASAM MDF 4.10 measurement files of the bench loop's traces, written and read by asammdf.

`write_trace_mdf(trace, path, controller, precision)` writes the columns of a
`scenarios.simulate.Trace` (one row per control sample) as one channel group, the rate of
the control sample: its master is the time channel (the trace's `t`, the DVRRT's k ts, in
s) and every other column is a channel named like the CSV column, with the unit and, as
comment, the description of the signal it comes from (`COLUMN_SOURCES`: the output of a
model instance of the schedule, e.g. `T_cmd_l` is `ctrl_l.torque_cmd` of the run's
speed controller) and that source. Types: a uint32 output (the status word) is a uint32
channel; the speed controller's real outputs of an f32 run are float32 channels (the
trace holds them widened to float64, exactly); every other channel is float64. Nothing is
rounded: reading the file back gives the trace's bits (`read_trace_mdf`). The data are
stored uncompressed: deflate (the compression MDF 4.10 has) halves the drive cycle's file
but makes asammdf's channel-by-channel `get` 10-15 times slower.

asammdf writes the save time into the file, so two files of the same run differ in those
bytes: MDF4 outputs are not byte-reproducible (trace.csv is) and are never committed.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from . import __version__, registry
from .scenarios.simulate import COLUMN_SOURCES, COLUMNS, CONTROLLER, SCHEDULE, Trace, write_trace_csv

MDF_VERSION = "4.10"
TIME = "t"
#: the --format choices of the commands that write traces
FORMATS = ("csv", "mf4", "both")
#: trace.csv by default: byte-reproducible, read by any tool, and no optional dependency
DEFAULT_FORMAT = "csv"


class MdfError(RuntimeError):
    """asammdf is missing, or a trace column cannot be stored without loss."""


def asammdf():
    """The asammdf module; MdfError when it is not installed."""
    try:
        import asammdf as module
    except ImportError as exc:
        raise MdfError("asammdf is not installed (pip install '.[tools]'): it writes the "
                       "MDF4 files") from exc
    return module


def column_signals(controller) -> dict:
    """Column -> (the model Signal it comes from, 'instance.signal' of its source, the
    instance's model), for the run's speed controller."""
    models = {inst: model for inst, model, _wiring in SCHEDULE}
    ctrl = registry.get(controller) if isinstance(controller, str) else controller
    out = {}
    for column in COLUMNS:
        ref, _, when = COLUMN_SOURCES[column].partition("@")
        inst, _, signal = ref.partition(".")
        previous = when == "prev"
        name = models[inst]
        model = ctrl if name == CONTROLLER else registry.get(name)
        sig = {s.name: s for s in model.outputs}[signal]
        where = f"{inst}.{signal}" + (" of the previous sample" if previous else "")
        out[column] = (sig, where, model)
    return out


def _samples(column: str, values: np.ndarray, sig, model, ctrl, precision: str) -> np.ndarray:
    values = np.asarray(values, dtype=np.float64)
    if sig.ctype == "uint32":
        as_int = values.astype(np.uint32)
        if not np.array_equal(as_int.astype(np.float64), values):
            raise MdfError(f"column {column}: not a uint32 value throughout")
        return as_int
    if precision == "f32" and model is ctrl:
        with np.errstate(over="ignore", invalid="ignore"):
            single = values.astype(np.float32)
        if not np.array_equal(single.astype(np.float64).view(np.uint64), values.view(np.uint64)):
            raise MdfError(f"column {column}: an f32 output that is not a binary32 value")
        return single
    return values


def write_trace_mdf(trace: Trace, path, controller, precision: str = "f64",
                    title: str = "") -> Path:
    """Write `trace` to `path` as MDF 4.10 (see the module docstring)."""
    mod = asammdf()
    ctrl = registry.get(controller) if isinstance(controller, str) else controller
    signals = column_signals(ctrl)
    time = np.asarray(trace[TIME], dtype=np.float64)
    channels = []
    for column in COLUMNS:
        if column == TIME:
            continue
        sig, where, model = signals[column]
        samples = _samples(column, trace[column], sig, model, ctrl, precision)
        comment = f"{sig.doc or sig.name} ({where}, model {model.name})"
        channels.append(mod.Signal(samples=samples, timestamps=time, name=column,
                                   unit=sig.unit, comment=comment))
    mdf = mod.MDF(version=MDF_VERSION)
    text = title or f"dynogen trace, controller {ctrl.name} ({precision})"
    try:
        mdf.header.comment = f"{text}; written by dynogen {__version__}"
        mdf.append(channels, comment=f"{text}, one sample per {_step(time):g} s",
                   common_timebase=True)
        path = Path(path)
        mdf.save(str(path), overwrite=True)
    finally:
        mdf.close()
    return path


def _step(time: np.ndarray) -> float:
    return float(time[1] - time[0]) if time.size > 1 else 0.0


def read_trace_mdf(path) -> tuple[Trace, dict]:
    """(the trace, column -> (dtype, unit, comment)) of a file `write_trace_mdf` wrote:
    every channel with the samples as stored, `t` the group's time channel."""
    mod = asammdf()
    mdf = mod.MDF(str(path))
    try:
        names = [c for c in COLUMNS if c != TIME]
        columns, meta = {}, {}
        for column, sig in zip(names, mdf.select(names)):     # one pass over the data
            columns[column] = np.asarray(sig.samples)
            meta[column] = (sig.samples.dtype, sig.unit, sig.comment)
            if TIME not in columns:
                columns[TIME] = np.asarray(sig.timestamps, dtype=np.float64)
        return Trace({c: columns[c] for c in COLUMNS}), meta
    finally:
        mdf.close()


def write_traces(trace: Trace, folder: Path, fmt: str, controller, precision: str = "f64",
                 title: str = "") -> list[Path]:
    """trace.csv, trace.mf4 or both into `folder`, as --format asks."""
    if fmt not in FORMATS:
        raise ValueError(f"format {fmt!r}: expected one of {', '.join(FORMATS)}")
    written = []
    if fmt in ("csv", "both"):
        write_trace_csv(trace, folder / "trace.csv")
        written.append(folder / "trace.csv")
    if fmt in ("mf4", "both"):
        written.append(write_trace_mdf(trace, folder / "trace.mf4", controller, precision, title))
    return written


def add_format_argument(parser) -> None:
    """--format of a command that writes a trace."""
    parser.add_argument("--format", choices=FORMATS, default=DEFAULT_FORMAT,
                        help="trace.csv, trace.mf4 (ASAM MDF 4.10, asammdf; not "
                             "byte-reproducible: it holds the save time) or both (default: "
                             f"{DEFAULT_FORMAT}, byte-reproducible and needs no optional "
                             "package)")


def check_format(fmt: str) -> str | None:
    """The reason a --format cannot be written here (asammdf missing), or None."""
    if fmt in ("mf4", "both"):
        try:
            asammdf()
        except MdfError as exc:
            return str(exc)
    return None
