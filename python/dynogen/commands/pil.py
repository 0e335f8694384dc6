"""`dynogen pil`: generated models on an emulated Cortex-M, compared bit for bit."""
from __future__ import annotations

import argparse
import json
import struct
import sys
from pathlib import Path

from . import configuration

#: `--target all`: the configurations with an instruction-count target
ALL_CONFIGS = (("cortex-m4f", "f32"), ("cortex-m7", "f64"), ("cortex-m7", "f32"))


def register(sub) -> None:
    p = sub.add_parser(
        "pil", help="processor-in-the-loop run on QEMU (Cortex-M4F / Cortex-M7)",
        description="Build the firmware stub (firmware_stub/) with a generated model in "
                    "its processor-in-the-loop variant, run the model's vector set through "
                    "the control loop under QEMU with semihosting, and compare every output "
                    "and state element of every step with the model's Python reference, "
                    "bit for bit. Writes pil.json (equivalence, instructions per step, code "
                    "size, stack, RAM, targets), the vector and result files, the image and "
                    "its map into --out; with several models or configurations, one folder "
                    "per run (--out/<model>/<target>-<precision>/) and a summary pil.json. "
                    "Exit status: 0 bit-identical and every target met; 1 a mismatch, a "
                    "missed target, a firmware fault or a timeout; 2 the run could not be "
                    "carried out (unknown model, tool missing, build failure, bad arguments).")
    p.add_argument("--model", metavar="NAME", default=None,
                   help="registered model to run, or 'all' (default: snpi-rbf; see `dynogen "
                        "models`). The firmware runs dyno speed controllers")
    p.add_argument("--target", required=True, choices=("cortex-m4f", "cortex-m7", "all"),
                   help="cortex-m4f: QEMU mps2-an386 (single-precision FPU); "
                        "cortex-m7: QEMU mps2-an500 (double-precision FPU); all: M4F f32, "
                        "M7 f64 and M7 f32 (with --precision: that precision on both)")
    p.add_argument("--precision", choices=("f64", "f32"), default=None,
                   help="controller precision (default: f32 on cortex-m4f, f64 on cortex-m7; "
                        "f64 on cortex-m4f runs on software double precision)")
    p.add_argument("--vectors", type=Path, default=None,
                   help="vector file (.dgv, see dynogen.verify.vectors) with the model's input "
                        "columns; values are rounded to the precision. One model only. "
                        "Default: the model's generated set (--seed, --scale)")
    p.add_argument("--seed", type=int, default=20241214,
                   help="seed of the generated vector set (default: %(default)s)")
    p.add_argument("--scale", type=float, default=1.0,
                   help="length factor of the generated set's closed-loop and random sequences "
                        "(default 1.0: about 14,000 steps for a speed controller)")
    p.add_argument("--config", type=Path, default=None,
                   help="bench configuration TOML the reference uses (default: the shipped one); "
                        "the C in --c-dir must have been generated from it; only what "
                        "differs from the shipped one")
    configuration.add_set_argument(p)
    p.add_argument("--c-dir", type=Path, default=None,
                   help="folder of the generated model C (default: c_src/generated)")
    p.add_argument("--timeout", type=float, default=300.0,
                   help="seconds before the emulator is killed (default: %(default)s)")
    p.add_argument("--enforce-targets", action="store_true",
                   help="also fail (exit 1) when a target of issue 5 is missed (instructions per "
                        "step, controller .text, stack, production warnings); by default the "
                        "exit status reflects bit-equivalence and the targets are reported")
    p.add_argument("--out", type=Path, required=True, help="output folder (replaced when complete)")
    p.set_defaults(run=run)


def configurations(target: str, precision: str | None) -> list[tuple[str, str]]:
    """(target, precision) pairs of a --target/--precision choice (no precision: the
    target's default)."""
    from ..verify.pil import TARGETS
    if target != "all":
        return [(target, precision or TARGETS[target].default_precision)]
    if precision is None:
        return list(ALL_CONFIGS)
    return [("cortex-m4f", precision), ("cortex-m7", precision)]


def summary(report: dict, folder: str) -> dict:
    """The figures of one run for the summary pil.json and the table."""
    ins = report.get("instructions_per_step") or {}
    st = report.get("stack") or {}
    size = (report.get("code_size") or {}).get("controller") or {}
    eq = report.get("equivalence") or {}
    return {"model": report["model"]["name"], "target": report["target"],
            "precision": report["precision"], "folder": folder,
            "passed": report.get("passed"), "equivalent": report.get("equivalent", False),
            "targets_met": report.get("targets_met"), "max_ulp": eq.get("max_ulp"),
            "only_nan_encodings_differ": eq.get("only_nan_encodings_differ", False),
            "steps": report["vectors"]["steps"],
            "instructions_per_step": {k: ins.get(k) for k in ("min", "mean", "max")},
            "step_stack_bytes": st.get("measured_step_peak_bytes"),
            "control_isr_stack_bytes": st.get("measured_control_isr_peak_bytes"),
            "controller_text_bytes": size.get(".text"),
            "controller_rodata_bytes": size.get(".rodata"),
            "problem": report.get("problem")}


def _bytes(value) -> str:
    return "-" if value is None else f"{value} B"


def format_table(rows: list[dict]) -> str:
    head = ("model", "target", "prec", "0 ULP", "insn/step min/mean/max", "step stack",
            ".text", "passed")
    body = []
    for r in rows:
        i = r["instructions_per_step"]
        insn = (f"{i['min']} / {i['mean']:.0f} / {i['max']}" if i.get("max") is not None
                else "-")
        same = ("yes" if r["equivalent"] else
                "NaN encodings" if r["only_nan_encodings_differ"] else "NO")
        body.append((r["model"], r["target"], r["precision"], same, insn,
                     _bytes(r["step_stack_bytes"]), _bytes(r["controller_text_bytes"]),
                     "yes" if r["passed"] else "NO"))
    widths = [max(len(str(x)) for x in col) for col in zip(head, *body)]
    lines = ["  ".join(str(x).ljust(w) for x, w in zip(row, widths)).rstrip()
             for row in [head] + body]
    return "\n".join(lines)


def _vectors_problem(vs, model) -> str | None:
    """Why a vector file read from --vectors cannot drive `model` (None: it can)."""
    names = tuple(s.name for s in model.inputs)
    if sorted(vs.names) != sorted(names):
        return (f"the file has the columns {', '.join(vs.names) or '(none)'}; model "
                f"{model.name} takes {', '.join(names)}")
    if vs.n_steps == 0:
        return "the file holds no steps"
    return None


def _warn_other_config(c_dir, sha256: str) -> None:
    """Say so when the C was generated from another configuration than the reference's
    (its manifest's config_sha256): its parameters then differ from the reference's."""
    from ..verify.pil import default_c_dirs
    manifest = Path(c_dir or default_c_dirs()[1]) / "manifest.json"
    try:
        generated_from = json.loads(manifest.read_text()).get("config_sha256")
    except (OSError, ValueError, AttributeError):
        return
    if generated_from and generated_from != sha256:
        print(f"dynogen pil: note: the C in {manifest.parent} was generated from another "
              f"configuration (sha256 {generated_from[:12]}..., this run's {sha256[:12]}...): "
              "regenerate it with `dynogen codegen` and the same --config/--set, or the "
              "parameters differ from the reference's", file=sys.stderr)


def _record_config(path: Path, record: dict) -> None:
    """Add the configuration's record to a run's pil.json (written by run_pil)."""
    if path.is_file():
        report = json.loads(path.read_text())
        report["config"] = record
        path.write_text(json.dumps(report, indent=2) + "\n")


def run(args: argparse.Namespace) -> int:
    from .. import registry
    from ..verify.pil import PilError, format_report, run_pil
    from ..verify.vectors import FormatError, generate_vectors, read_vectors
    from .output import OutputError, staged_output

    try:
        models = registry.select(args.model or registry.DEFAULT)
    except registry.UnknownModel as exc:
        print(f"dynogen pil: {exc}", file=sys.stderr)
        return 2
    cfg = configuration.load(args)
    config_record = configuration.record(cfg, args)
    if not args.scale > 0.0 or not args.timeout > 0.0:
        print("dynogen pil: --scale and --timeout must be positive", file=sys.stderr)
        return 2
    if args.vectors is not None and len(models) > 1:
        print("dynogen pil: --vectors holds one model's inputs: name that model with --model",
              file=sys.stderr)
        return 2
    configs = configurations(args.target, args.precision)
    runs = [(m, t, p) for m in models for t, p in configs if p in m.precisions]
    if not runs:
        print("dynogen pil: no model is generated in the precision asked for", file=sys.stderr)
        return 2
    vector_sets = {}
    try:
        for m in models:
            if args.vectors is not None:
                vector_sets[m.name], _ = read_vectors(args.vectors)
            else:
                vector_sets[m.name] = generate_vectors(m, cfg, seed=args.seed, scale=args.scale)
    except (OSError, FormatError, ValueError, struct.error) as exc:
        msg = ("the header announces more than the file holds (truncated?)"
               if isinstance(exc, struct.error) else str(exc))
        if args.vectors is not None and not msg.startswith(str(args.vectors)):
            msg = f"{args.vectors}: {msg}"
        print(f"dynogen pil: cannot read the vectors: {msg}", file=sys.stderr)
        return 2
    if args.vectors is not None:
        problem = _vectors_problem(vector_sets[models[0].name], models[0])
        if problem:
            print(f"dynogen pil: --vectors {args.vectors}: {problem}", file=sys.stderr)
            return 2
    _warn_other_config(args.c_dir, config_record["sha256"])
    single = len(runs) == 1
    reports = []
    try:
        with staged_output(args.out) as out:
            for model, target, precision in runs:
                folder = "." if single else f"{model.name}/{target}-{precision}"
                report = run_pil(target, precision, vector_sets[model.name], out / folder,
                                 cfg=cfg, gen_dir=args.c_dir, timeout=args.timeout,
                                 log=sys.stderr, enforce_targets=args.enforce_targets,
                                 model=model)
                reports.append((report, folder))
                _record_config(out / folder / "pil.json", config_record)
                print(format_report(report))
            if not single:
                rows = [summary(r, f) for r, f in reports]
                (out / "pil.json").write_text(json.dumps({
                    "runs": rows, "passed": all(r["passed"] for r in rows),
                    "equivalent": all(r["equivalent"] for r in rows),
                    "targets_met": all(r["targets_met"] for r in rows),
                    "enforce_targets": args.enforce_targets, "config": config_record},
                    indent=2) + "\n")
    except PilError as exc:
        print(f"dynogen pil: {exc}", file=sys.stderr)
        return 2
    except OutputError as exc:
        print(f"dynogen pil: {exc}", file=sys.stderr)
        return 2
    if not single:
        print(format_table([summary(r, f) for r, f in reports]))
    print(f"report written to {args.out / 'pil.json'}")
    return 0 if all(r["passed"] for r, _ in reports) else 1
