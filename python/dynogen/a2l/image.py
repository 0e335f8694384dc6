"""What a firmware image holds, from its symbol table: the model, the precision, and
which of the firmware's records it keeps in RAM.

Takes: an ELF image of firmware_stub/ (any variant). Gives: an `Image`.

The firmware names its objects the same in every build (firmware_stub/src): the
controller instance `control_instance` (parameters and state, control_loop.c) in
every image; the XCP build (`VARIANT=xcp`) also keeps the inputs and outputs of the
last control step and the number of steps run (xcp_hal.c) and has the XCP slave
(xcp.c). The model is the registered one whose generated step function
`<c_prefix>_step_<precision>` is linked into the image.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from ..model import Model
from .elf_symbols import STT_FUNC, STT_OBJECT, read_symbols

#: record -> C object of the firmware (firmware_stub/src)
RECORD_SYMBOLS = {
    "instance": "control_instance",      # control_loop.c: parameters and state
    "inputs": "xcp_hal_inputs",          # xcp_hal.c: inputs of the last step
    "outputs": "xcp_hal_outputs",        # xcp_hal.c: outputs of the last step
    "steps": "xcp_hal_steps",            # xcp_hal.c: control steps run since reset
}
#: a function of the XCP slave (xcp.c)
XCP_SYMBOL = "xcp_slave_poll"


class ImageError(ValueError):
    """The image is not a dynogen firmware image of a registered model."""


@dataclass(frozen=True)
class Image:
    path: Path
    model: Model
    precision: str
    records: frozenset[str]
    has_xcp: bool

    def symbol(self, record: str) -> str:
        return RECORD_SYMBOLS[record]


def inspect_image(path: str | Path, models: tuple[Model, ...],
                  model: Model | None = None) -> Image:
    """The Image of `path`; `model` given: the image must run it."""
    symbols = read_symbols(path)
    functions = {s.name for s in symbols if s.kind == STT_FUNC}
    objects = {s.name for s in symbols if s.kind == STT_OBJECT}
    found = [(m, p) for m in models for p in m.precisions
             if f"{m.c_prefix}_step_{p}" in functions]
    if not found:
        raise ImageError(f"{path}: no registered model's step function "
                         "(<c_prefix>_step_<precision>) in the image; registered: "
                         + ", ".join(m.name for m in models))
    if len(found) > 1:
        raise ImageError(f"{path}: several models' step functions in the image: "
                         + ", ".join(f"{m.name} {p}" for m, p in found))
    (m, precision), = found
    if model is not None and model.name != m.name:
        raise ImageError(f"{path} runs model {m.name} ({m.c_prefix}), not {model.name}")
    if RECORD_SYMBOLS["instance"] not in objects:
        raise ImageError(f"{path}: no controller instance {RECORD_SYMBOLS['instance']} "
                         "(not a firmware_stub image)")
    records = frozenset(r for r, sym in RECORD_SYMBOLS.items() if sym in objects)
    return Image(Path(path), m, precision, records, XCP_SYMBOL in functions)
