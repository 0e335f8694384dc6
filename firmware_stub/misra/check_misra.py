"""MISRA C:2012 check of the firmware stub with cppcheck's MISRA addon.

    python firmware_stub/misra/check_misra.py [--model PREFIX[,VAR=VALUE...] ...]
                                              [--gen-dir DIR] [--c-src DIR]

Runs cppcheck 2.10 (`--enable=all`, MISRA addon) over the firmware sources in each
build configuration (production and PIL, f32 and f64; one configuration at a time,
since the variants define the same HAL functions) for each model given by its C
prefix (default dynogen_ctrl) and the firmware Makefile's model variables
(`dynogen.verify.pil.firmware_vars`: ROLE, STATUS, PERIOD_US; a model of ROLE=model has
the PIL build only), with the model's fw_model.h written by the Makefile
(`make model-header`), and with the project's rule-text file
(codegen/misra/rule_texts.txt, the code generation's MISRA gate; or
firmware_stub/misra/rule_texts.txt when that one is absent) so every finding
carries its text. Findings in firmware_stub/ files are checked against the
deviations listed in firmware_stub/MISRA_DEVIATIONS.md (table rows
`| rule | file | reason |`); findings in the generated or hand-written controller C
are the code generation gate's and are not reported here.
Exit status: 0 no finding outside the listed deviations, 1 findings, 2 cannot run.
"""
from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

FW = Path(__file__).resolve().parents[1]
ROOT = FW.parent
import os

#: where Debian's cppcheck package puts the MISRA addon (DYNOGEN_MISRA_ADDON overrides)
ADDON_CANDIDATES = ("/usr/lib/x86_64-linux-gnu/cppcheck/addons/misra.py",
                    "/usr/lib/aarch64-linux-gnu/cppcheck/addons/misra.py",
                    "/usr/lib/cppcheck/addons/misra.py", "/usr/share/cppcheck/addons/misra.py")
ADDON = Path(os.environ.get("DYNOGEN_MISRA_ADDON")
             or next((p for p in ADDON_CANDIDATES if Path(p).is_file()), ADDON_CANDIDATES[0]))
RULE_TEXT_CANDIDATES = (ROOT / "codegen" / "misra" / "rule_texts.txt",
                        FW / "misra" / "rule_texts.txt")
DEVIATIONS = FW / "MISRA_DEVIATIONS.md"

COMMON = ["src/startup.c", "src/cpu.c", "src/control_loop.c", "src/hal_systick.c",
          "src/fault_record.c"]
VARIANTS = {
    "production": COMMON + ["src/main_prod.c", "src/hal_stub.c", "src/fault_prod.c"],
    "pil": COMMON + ["pil/main_pil.c", "pil/hal_pil.c", "pil/fault_pil.c", "pil/semihost.c",
                     "pil/pil_io.c", "pil/stack_probe.c", "pil/fault_report.c",
                     "pil/dyno_record.c", "src/bench_echo.c"],
}


#: linked for speed controllers only (the dyno command and the supervisor's bench)
SPEED_CONTROLLER_ONLY = ("pil/dyno_record.c", "src/bench_echo.c")


def deviations() -> dict[tuple[str, str], str]:
    """(rule, file) -> reason, from the deviations table."""
    out = {}
    if DEVIATIONS.is_file():
        for line in DEVIATIONS.read_text("utf-8").splitlines():
            m = re.match(r"^\|\s*(?:Rule |Dir )?(\d+\.\d+)\s*\|\s*`?([^|`]+?)`?\s*\|\s*([^|]+?)\s*\|", line)
            if m:
                out[(m.group(1), m.group(2).split(":")[0].strip())] = m.group(3)
    return out


def parse_spec(spec: str) -> tuple[str, dict[str, str]]:
    """'dynogen_vcu,ROLE=model,STATUS=0' -> ('dynogen_vcu', {'ROLE': 'model', ...})."""
    prefix, *pairs = spec.split(",")
    make_vars = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or key not in ("ROLE", "STATUS", "PERIOD_US"):
            raise ValueError(f"--model {spec}: expected PREFIX[,ROLE=..][,STATUS=..][,PERIOD_US=..]")
        make_vars[key] = value
    return prefix, make_vars


def model_header(model: str, precision: str, gen_dir: Path, c_src: Path, work: Path,
                 make_vars: dict[str, str] | None = None, variant: str = "pil") -> Path:
    """The folder of fw_model.h for the model and precision, written by the Makefile."""
    extra = [f"{k}={v}" for k, v in (make_vars or {}).items()]
    r = subprocess.run(["make", "-s", "--no-print-directory", "-C", str(FW), "model-header",
                        f"MODEL={model}", f"PRECISION={precision}", f"VARIANT={variant}",
                        f"BUILD={work / 'fw'}", f"GEN_DIR={gen_dir}", f"C_SRC={c_src}", *extra],
                       capture_output=True, text=True)
    lines = r.stdout.strip().splitlines()
    if r.returncode != 0 or not lines or not Path(lines[-1]).is_file():
        raise RuntimeError(f"make model-header MODEL={model} PRECISION={precision} failed:\n"
                           + r.stdout + r.stderr)
    return Path(lines[-1]).parent


def run(variant: str, precision: str, gen_dir: Path, c_src: Path, work: Path,
        model: str = "dynogen_ctrl", make_vars: dict[str, str] | None = None) -> list[dict]:
    rule_texts = next((p for p in RULE_TEXT_CANDIDATES if p.is_file()), None)
    args = [f"--rule-texts={rule_texts}"] if rule_texts else []
    cfg = work / f"misra-{model}-{variant}-{precision}.json"
    cfg.write_text(json.dumps({"script": str(ADDON), "args": args}))
    build = work / f"build-{model}-{variant}-{precision}"
    build.mkdir(parents=True, exist_ok=True)
    include = model_header(model, precision, gen_dir, c_src, work, make_vars, variant)
    defs = [f"-DFW_PRECISION_{precision.upper()}"]
    if variant == "pil":
        defs += ["-DFW_PIL", "-DFW_FAULT_TEST=0"]
    cmd = ["cppcheck", "--std=c99", "--language=c", "--enable=all", "--inconclusive",
           f"--addon={cfg}", f"--addon-python={sys.executable}", f"--cppcheck-build-dir={build}",
           "--suppress=missingIncludeSystem", "--suppress=unusedFunction", "--quiet",
           "--template={file}|{line}|{id}|{severity}|{message}", "-D__GNUC__", *defs,
           f"-I{include}", f"-I{FW / 'src'}", f"-I{FW / 'pil'}", f"-I{c_src}", f"-I{gen_dir}",
           *[str(FW / s) for s in VARIANTS[variant]
             if (make_vars or {}).get("ROLE") != "model" or s not in SPEED_CONTROLLER_ONLY]]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=work)
    findings = []
    for line in (proc.stdout + proc.stderr).splitlines():
        parts = line.split("|", 4)
        if len(parts) == 5 and parts[1].isdigit():
            path = Path(parts[0]).resolve()
            try:
                rel = path.relative_to(FW).as_posix()
            except ValueError:
                continue            # controller C: the code generation gate's
            rule = parts[2].replace("misra-c2012-", "")
            findings.append({"file": rel, "line": int(parts[1]), "rule": rule,
                             "text": parts[4], "config": f"{model}/{variant}/{precision}"})
        elif line.strip():
            findings.append({"file": "cppcheck", "line": 0, "rule": "output", "text": line.strip(),
                             "config": f"{model}/{variant}/{precision}"})
    return findings


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", action="append", default=None, metavar="PREFIX[,VAR=VALUE]",
                    help="C prefix of a generated model to build the firmware for, with the "
                         "Makefile's ROLE, STATUS, PERIOD_US if not a speed controller (repeat "
                         "for several; default dynogen_ctrl)")
    ap.add_argument("--gen-dir", type=Path, default=ROOT / "c_src" / "generated")
    ap.add_argument("--c-src", type=Path, default=ROOT / "c_src")
    ap.add_argument("--json", type=Path, default=None, help="write all findings here")
    a = ap.parse_args(argv)
    if shutil.which("cppcheck") is None or not ADDON.is_file():
        print("check_misra: cppcheck and its MISRA addon are needed: apt-get install cppcheck",
              file=sys.stderr)
        return 2
    try:
        specs = [parse_spec(x) for x in (a.model or ["dynogen_ctrl"])]
    except ValueError as exc:
        print(f"check_misra: {exc}", file=sys.stderr)
        return 2
    models = [m for m, _ in specs]
    configs = []
    for model, make_vars in specs:
        precisions = [p for p in ("f32", "f64") if (a.gen_dir / f"{model}_{p}.h").is_file()]
        if not precisions:
            print(f"check_misra: {a.gen_dir / (model + '_f64.h')} missing (generated model C)",
                  file=sys.stderr)
            return 2
        variants = ["pil"] if make_vars.get("ROLE") == "model" else list(VARIANTS)
        configs += [(model, make_vars, v, p) for v in variants for p in precisions]
    devs = deviations()
    findings = []
    with tempfile.TemporaryDirectory() as tmp:
        for model, make_vars, variant, precision in configs:
            try:
                findings += run(variant, precision, a.gen_dir.resolve(), a.c_src.resolve(),
                                Path(tmp), model, make_vars)
            except RuntimeError as exc:
                print(f"check_misra: {exc}", file=sys.stderr)
                return 2
    unique = {(f["file"], f["line"], f["rule"]): f for f in findings}
    open_findings, deviated = [], []
    for f in unique.values():
        rule_no = f["rule"].split()[0]
        (deviated if (rule_no, f["file"]) in devs else open_findings).append(f)
    if a.json:
        a.json.write_text(json.dumps({"open": open_findings, "deviated": deviated}, indent=2))
    for f in sorted(deviated, key=lambda f: (f["file"], f["line"])):
        print(f"deviation  {f['file']}:{f['line']}: {f['rule']} {f['text']}")
    for f in sorted(open_findings, key=lambda f: (f["file"], f["line"])):
        print(f"FINDING    {f['file']}:{f['line']}: {f['rule']} {f['text']} [{f['config']}]")
    print(f"{len(open_findings)} findings, {len(deviated)} covered by MISRA_DEVIATIONS.md "
          f"(models: {', '.join(models)})")
    return 1 if open_findings else 0


if __name__ == "__main__":
    raise SystemExit(main())
