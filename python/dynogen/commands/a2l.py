"""`dynogen a2l`: the ASAP2 description of a firmware image, linked to its ELF."""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

HELP = "write the A2L (ASAP2 1.71) of a firmware image, addresses from its ELF"

DESCRIPTION = """\
Describe a firmware image of firmware_stub/ for calibration and measurement tools:
the model's parameters as CHARACTERISTICs (limits from the bench configuration's
validated ranges), its state as MEASUREMENTs, and, where the image keeps them (the
XCP build, `make -C firmware_stub image VARIANT=xcp`), the inputs and outputs of the
last control step, the status word's flags (BIT_MASK) and the step count; units as
COMPU_METHODs, GROUPs per role and the IF_DATA XCP of the firmware's XCP on SxI
slave. The model and precision are those whose generated step is linked into the
image. Addresses, data types and dimensions are filled in from the image's DWARF by
a2ltool (-u --update-mode STRICT: an object the image lacks or a type that differs
fails the run); the same image gives the same bytes.

With --check FILE, nothing is written: FILE is compared with a2ltool's update of it
against the image, and every line that differs (a stale address, type or
dimension) is listed.

exit status: 0 written (or FILE up to date), 1 FILE stale or a2ltool failed,
2 bad arguments, not a firmware image of a registered model, a2ltool missing."""


def register(subparsers) -> None:
    p = subparsers.add_parser("a2l", help=HELP, description=DESCRIPTION,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--elf", type=Path, required=True, metavar="FIRMWARE.elf",
                   help="firmware image (with DWARF: the firmware builds keep -g)")
    p.add_argument("--model", metavar="NAME", default=None,
                   help="registered model the image must run (default: the one it runs)")
    p.add_argument("--config", type=Path, default=None, metavar="FILE",
                   help="bench configuration TOML of the parameter limits (default: the "
                        "shipped one; only what differs from it)")
    from .configuration import add_set_argument
    add_set_argument(p)
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--out", type=Path, metavar="X.a2l", help="A2L file to write")
    group.add_argument("--check", type=Path, metavar="FILE",
                       help="compare an existing A2L with the image instead of writing")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from .. import registry
    from ..a2l import A2lToolError, ImageError, inspect_image, stale_objects, write_a2l
    from ..a2l.elf_symbols import ElfError
    from ..a2l.link import a2ltool
    from .configuration import load

    cfg = load(args)            # a bad --config/--set is refused before any work
    if not args.elf.is_file():
        print(f"dynogen a2l: {args.elf}: no such file", file=sys.stderr)
        return 2
    try:
        a2ltool()
    except A2lToolError as exc:
        print(f"dynogen a2l: {exc}", file=sys.stderr)
        return 2
    model = registry.get(args.model) if args.model else None
    try:
        image = inspect_image(args.elf, registry.models(), model)
    except (ImageError, ElfError) as exc:
        print(f"dynogen a2l: {exc}", file=sys.stderr)
        return 2
    print(f"image {args.elf}: model {image.model.name} ({image.model.c_prefix}), "
          f"{image.precision}, records: {', '.join(sorted(image.records))}"
          f"{', XCP slave' if image.has_xcp else ''}")
    if not image.has_xcp:
        print("note: the image has no XCP slave; the IF_DATA XCP describes the XCP build "
              "(VARIANT=xcp) of this firmware", file=sys.stderr)
    try:
        if args.check is not None:
            if not args.check.is_file():
                print(f"dynogen a2l: {args.check}: no such file", file=sys.stderr)
                return 2
            stale = stale_objects(args.check.read_text(encoding="utf-8"), args.elf)
            for line in stale:
                print(f"stale: {line}")
            print(f"{args.check}: {'up to date' if not stale else f'{len(stale)} stale lines'}")
            return 1 if stale else 0
        _, count = write_a2l(args.elf, args.out, cfg, image.model)
    except (A2lToolError, subprocess.TimeoutExpired) as exc:
        print(f"dynogen a2l: {exc}", file=sys.stderr)
        return 1
    except ValueError as exc:
        print(f"dynogen a2l: {exc}", file=sys.stderr)
        return 2
    print(f"{args.out}: ASAP2 1.71, {count} CHARACTERISTIC/MEASUREMENT objects")
    return 0
