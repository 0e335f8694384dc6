"""`dynogen pil`: the generated controller on an emulated Cortex-M, compared bit for bit."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ..config import load_config


def register(sub) -> None:
    p = sub.add_parser(
        "pil", help="processor-in-the-loop run on QEMU (Cortex-M4F / Cortex-M7)",
        description="Build the firmware stub (firmware_stub/) with the generated controller in "
                    "its processor-in-the-loop variant, run a vector set through the control "
                    "loop under QEMU with semihosting, and compare every output and state "
                    "element of every step with the Python reference, bit for bit. Writes "
                    "pil.json (equivalence, instructions per step, code size, stack, RAM, "
                    "targets), the vector and result files, the image and its map into --out. "
                    "Exit status: 0 bit-identical and every target met; 1 a mismatch, a "
                    "missed target, a firmware fault or a timeout; 2 the run could not be "
                    "carried out (tool missing, build failure, bad arguments).")
    p.add_argument("--target", required=True, choices=("cortex-m4f", "cortex-m7"),
                   help="cortex-m4f: QEMU mps2-an386 (single-precision FPU); "
                        "cortex-m7: QEMU mps2-an500 (double-precision FPU)")
    p.add_argument("--precision", choices=("f64", "f32"), default=None,
                   help="controller precision (default: f32 on cortex-m4f, f64 on cortex-m7; "
                        "f64 on cortex-m4f runs on software double precision)")
    p.add_argument("--vectors", type=Path, default=None,
                   help="vector file (.dgv, see dynogen.verify.vectors); values are rounded to "
                        "the precision. Default: the generated set (--seed, --scale)")
    p.add_argument("--seed", type=int, default=20241214,
                   help="seed of the generated vector set (default: %(default)s)")
    p.add_argument("--scale", type=float, default=1.0,
                   help="length factor of the generated set's closed-loop and random sequences "
                        "(default 1.0: about 14,000 steps)")
    p.add_argument("--config", type=Path, default=None,
                   help="bench configuration TOML the reference uses (default: the shipped one); "
                        "the C in --c-dir must have been generated from it")
    p.add_argument("--c-dir", type=Path, default=None,
                   help="folder of the generated controller C (default: c_src/generated)")
    p.add_argument("--timeout", type=float, default=300.0,
                   help="seconds before the emulator is killed (default: %(default)s)")
    p.add_argument("--enforce-targets", action="store_true",
                   help="also fail (exit 1) when a target of issue 5 is missed (instructions per "
                        "step, controller .text, stack, production warnings); by default the "
                        "exit status reflects bit-equivalence and the targets are reported")
    p.add_argument("--out", type=Path, required=True, help="output folder (replaced when complete)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from ..verify.pil import PilError, format_report, run_pil
    from ..verify.vectors import FormatError, generate_vectors, read_vectors
    from .output import OutputError, staged_output

    cfg = load_config(args.config)
    if not args.scale > 0.0 or not args.timeout > 0.0:
        print("dynogen pil: --scale and --timeout must be positive", file=sys.stderr)
        return 2
    try:
        if args.vectors is not None:
            vectors, _ = read_vectors(args.vectors)
        else:
            vectors = generate_vectors(cfg, seed=args.seed, scale=args.scale)
    except (OSError, FormatError) as exc:
        print(f"dynogen pil: cannot read the vectors: {exc}", file=sys.stderr)
        return 2
    try:
        with staged_output(args.out) as out:
            report = run_pil(args.target, args.precision, vectors, out, cfg=cfg,
                             gen_dir=args.c_dir, timeout=args.timeout, log=sys.stderr,
                             enforce_targets=args.enforce_targets)
    except PilError as exc:
        print(f"dynogen pil: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        print(f"dynogen pil: {exc}", file=sys.stderr)
        return 2
    print(format_report(report))
    print(f"report written to {args.out / 'pil.json'}")
    return 0 if report["passed"] else 1
