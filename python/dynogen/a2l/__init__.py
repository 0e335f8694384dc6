"""ASAP2 (A2L) description of a firmware image, for calibration and measurement tools.

    image = inspect_image(elf, registry.models())     image.py: model, precision, records
    context = describe(image, cfg)                    describe.py: the objects (+ limits.py)
    text = link(context, elf)                         link.py: template + a2ltool STRICT update

The description comes from the model's signal declarations and the configuration's
validated ranges; every address, data type and dimension from the image's DWARF,
through a2ltool. `write_a2l` does all three; `stale_objects` tells whether an A2L
still describes an image.
"""
from __future__ import annotations

from pathlib import Path

from .describe import describe, object_count
from .image import Image, ImageError, inspect_image
from .link import A2lToolError, link, stale_objects

__all__ = ["A2lToolError", "Image", "ImageError", "a2l_text", "describe", "inspect_image",
           "link", "object_count", "stale_objects", "write_a2l"]


def a2l_text(elf: str | Path, cfg, model=None) -> tuple[str, Image, int]:
    """(A2L text, image, number of CHARACTERISTICs and MEASUREMENTs) of an image."""
    from .. import registry
    image = inspect_image(elf, registry.models(), model)
    context = describe(image, cfg)
    return link(context, Path(elf)), image, object_count(context)


def write_a2l(elf: str | Path, out: str | Path, cfg, model=None) -> tuple[Image, int]:
    """Write the image's A2L to `out` (whole or not at all)."""
    text, image, count = a2l_text(elf, cfg, model)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.partial")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(out)
    return image, count
