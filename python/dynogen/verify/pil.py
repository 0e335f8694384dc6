"""Processor-in-the-loop: a generated model on an emulated Cortex-M, bit for bit.

`run_pil` builds the firmware stub (firmware_stub/, arm-none-eabi-gcc) in its PIL
variant for a model (`dynogen.model.Model`; the firmware's `MODEL` make variable is
its C prefix), a target and a precision, plays a vector set through it under QEMU, and
compares every output and state element of every step with the Python reference of
the same model: the target must compute the host's bits (0 ULP).

Every registered model runs (`firmware_vars` gives its make variables). A speed
controller (role "speed-controller": inputs with the measured speed omega_meas, outputs
with torque_cmd and the uint32 status, the sample time ts among the parameters) runs
in the production control loop, its speed from the sensor and the rest from the model
link; any other model (role "model") runs in the PIL build only, every input from the
link, the period from its ts or the configuration's sample time. The vector file
carries exactly the model's inputs, in declaration order.

The firmware runs the production control path: the SysTick interrupt at the
parameters' sample time calls the generated step through the HAL, whose PIL
implementation feeds the vectors and records the results (semihosting files). QEMU
runs with `-icount shift=0,sleep=off`: virtual time advances with the instructions
and jumps over the idle time between ticks, so the run is deterministic and fast.

Metrics (pil.json):
- instructions per controller step, min/mean/max over the vector set, counted
  exactly by a TCG plugin built from firmware_stub/plugin (every executed guest
  instruction from the step's entry to its return into the control-loop tick,
  callees and libgcc helpers included);
- code size of the controller (generated C and dynogen_math) per section, from the
  linker map of the production image, and the libgcc/libc helpers linked in;
- stack per function (.su of -fstack-usage), and the measured worst case by stack
  painting: of the step itself (thread-mode replay of every vector) and of the
  whole control interrupt path (exception frame, handler, tick, step);
- state RAM: sizeof of the instance, state and parameter structs on the target.

The targets of issue 5 (`LIMITS`) apply to every speed controller: each runs in the same
control slot of the same board, so the budget of one step is the same (instructions per
step on the FPU-native configurations, controller .text, step stack, production
warnings). Other models are reported without targets, their code size from the PIL
image (they have no production image).

`check_tools` names the Debian packages when the cross compiler, newlib or QEMU is
missing.
"""
from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model import Model
from .layout import Layout
from .reference import compare_results, run_reference, step_labeler
from .vectors import FormatError, Results, VectorSet, read_results, write_vectors

DEBIAN_PACKAGES = ("gcc-arm-none-eabi", "libnewlib-arm-none-eabi", "qemu-system-arm")

#: PIL image exit status (firmware_stub/pil/pil.h)
PIL_EXIT = {0: "ok", 2: "vector file missing or malformed", 3: "processor fault",
            4: "result file cannot be written", 5: "control timer cannot run at ts"}

#: targets of issue 5
LIMITS = {"instructions_per_step": 1000, "controller_text_bytes": 8192, "stack_bytes": 256,
          "production_warnings": 0}


@dataclass(frozen=True)
class Target:
    name: str
    machine: str
    default_precision: str
    #: precisions with an instruction-count target (software double on the M4F has none)
    timed_precisions: tuple[str, ...]


TARGETS = {
    "cortex-m4f": Target("cortex-m4f", "mps2-an386", "f32", ("f32",)),
    "cortex-m7": Target("cortex-m7", "mps2-an500", "f64", ("f64", "f32")),
}


class PilError(RuntimeError):
    """The PIL run could not be carried out (tools, build, emulator, files)."""


class ToolMissing(PilError):
    """A required program or library is not installed."""


def repo_root() -> Path:
    return Path(__file__).resolve().parents[3]


def firmware_dir() -> Path:
    return repo_root() / "firmware_stub"


def firmware_build_root() -> Path:
    """Where images are built: DYNOGEN_FIRMWARE_BUILD_DIR, else firmware_stub/build (the
    test suite builds into a temporary folder, so a run leaves no image in the tree)."""
    env = os.environ.get("DYNOGEN_FIRMWARE_BUILD_DIR")
    return Path(env) if env else firmware_dir() / "build"


def resolve_model(model: Model | str | None) -> Model:
    """A Model from a Model, a registered name, or None (the registry's default);
    registry.UnknownModel names the registered ones."""
    from .. import registry
    if isinstance(model, Model):
        return model
    return registry.get(model or registry.DEFAULT)


#: what the firmware stub needs of a model (firmware_stub/src/fw_ctrl.h)
FIRMWARE_INTERFACE = ("input omega_meas (the speed sensor)", "real output torque_cmd",
                      "uint32 output status", "parameter ts (the control period)")


def firmware_check(model: Model, params: dict) -> list[str]:
    """What the model lacks of the production firmware's speed-controller interface
    (empty: none)."""
    iface = model.interface(params)
    outs = {s.name: s for s in iface.outputs}
    missing = []
    if "omega_meas" not in {s.name for s in iface.inputs}:
        missing.append(FIRMWARE_INTERFACE[0])
    if "torque_cmd" not in outs or outs["torque_cmd"].ctype != "real" or outs["torque_cmd"].shape:
        missing.append(FIRMWARE_INTERFACE[1])
    uints = [s.name for s in iface.outputs if s.ctype == "uint32"]
    if uints != ["status"] or outs["status"].shape:
        missing.append(FIRMWARE_INTERFACE[2] + " (and no other uint32 output)")
    if not any(s.name == "ts" and not s.shape for s in iface.params):
        missing.append(FIRMWARE_INTERFACE[3])
    return missing


def firmware_vars(model: Model, params: dict, cfg=None) -> dict[str, str]:
    """The firmware Makefile's model variables (MODEL, ROLE, STATUS, PERIOD_US) for
    `model`; PilError when the firmware cannot run it."""
    from .layout import Layout
    lay = Layout.of(model, params)
    if model.role == "speed-controller":
        missing = firmware_check(model, params)
        if missing:
            raise PilError(f"speed controller {model.name} cannot run in the firmware stub: "
                           f"it lacks the {'; the '.join(missing)}")
        return {"MODEL": model.c_prefix, "ROLE": "speed-controller", "STATUS": "1",
                "PERIOD_US": "0"}
    if lay.u32_outputs not in ((), ("status",)):
        raise PilError(f"model {model.name}: the firmware records one uint32 output named "
                       f"status, not {', '.join(lay.u32_outputs)}")
    if any(s.name == "ts" and not s.shape for s in lay.iface.params):
        period = 0                                  # the model's own ts
    else:
        from ..config import load_config
        ts = (cfg if cfg is not None else load_config()).controller.sample_time
        period = max(1, int(round(ts * 1e6)))
    return {"MODEL": model.c_prefix, "ROLE": "model", "STATUS": "1" if lay.u32_outputs else "0",
            "PERIOD_US": str(period)}


def model_sources(model: Model, precision: str) -> tuple[str, str, str]:
    """(step source, parameter source, header) file names of the model's generated C,
    as codegen.generate.file_names writes them."""
    prefix, sfx = model.c_prefix, "_" + precision
    return (f"{prefix}{sfx}.c", f"{prefix}_params{sfx}.c", f"{prefix}{sfx}.h")


def controller_objects(model: Model, precision: str) -> tuple[str, str, str]:
    """Object files of the controller in a firmware build (the code size counts these)."""
    step_c, params_c, _ = model_sources(model, precision)
    return (step_c[:-2] + ".o", params_c[:-2] + ".o", "dynogen_math.o")


# ------------------------------------------------------------------------- vectors

def model_vectors(model: Model, vectors: VectorSet) -> VectorSet:
    """The vector set with exactly the model's input columns, in declaration order
    (columns reordered if needed); PilError when the columns are not the model's."""
    names = tuple(s.name for s in model.inputs)
    if tuple(vectors.names) == names:
        return vectors
    if sorted(vectors.names) != sorted(names):
        raise PilError(f"the vectors have the columns {', '.join(vectors.names)}; model "
                       f"{model.name} takes {', '.join(names)}")
    idx = [vectors.names.index(n) for n in names]
    return VectorSet(names, vectors.data[:, idx], list(vectors.sequences), vectors.seed)


def default_c_dirs() -> tuple[Path, Path]:
    """(hand-written C folder, generated C folder) of the repository."""
    c_src = repo_root() / "c_src"
    return c_src, c_src / "generated"


def _install_hint() -> str:
    return ("install the Debian packages: apt-get install " + " ".join(DEBIAN_PACKAGES)
            + " (or run `make setup`)")


def check_tools() -> dict[str, str]:
    """Paths of the tools the PIL run needs; ToolMissing names what to install."""
    found, missing = {}, []
    for tool in ("arm-none-eabi-gcc", "arm-none-eabi-nm", "arm-none-eabi-size",
                 "qemu-system-arm", "make", "gcc"):
        path = shutil.which(tool)
        if path is None:
            missing.append(tool)
        else:
            found[tool] = path
    if missing:
        raise ToolMissing(f"{', '.join(missing)} not found on PATH: {_install_hint()}")
    probe = subprocess.run([found["arm-none-eabi-gcc"], "-mcpu=cortex-m4", "-mthumb",
                            "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16",
                            "-print-file-name=libc_nano.a"],
                           capture_output=True, text=True)
    if probe.returncode != 0 or not os.path.isabs(probe.stdout.strip()):
        raise ToolMissing(f"newlib for arm-none-eabi (libc_nano.a) not found: {_install_hint()}")
    return found


def tool_versions(tools: dict[str, str]) -> dict[str, str]:
    out = {}
    for name in ("arm-none-eabi-gcc", "qemu-system-arm"):
        r = subprocess.run([tools[name], "--version"], capture_output=True, text=True)
        out[name] = (r.stdout.splitlines() or ["?"])[0]
    return out


# --------------------------------------------------------------------------- build

@dataclass
class Build:
    elf: Path
    map: Path
    folder: Path
    output: str          # compiler and linker messages (stderr)
    warnings: int


def build_image(target: str, precision: str, variant: str, build_root: Path | None = None,
                c_src: Path | None = None, gen_dir: Path | None = None,
                fault_test: int = 0, model: Model | str | None = None, cfg=None,
                slow: tuple[int, int, int] | None = None) -> Build:
    """Build one firmware image of `model` (default: the registry's default model) with
    the firmware Makefile (`firmware_vars`: MODEL=<C prefix>, ROLE, ...); PilError on
    failure. cfg: the configuration (a model without ts takes its control period from
    it; the overrun trip count, controller.overrun_trip_count, is the firmware's
    OVERRUN_TRIP). slow: (SLOW_LOOPS, SLOW_FROM, SLOW_RUN) of a PIL test build whose
    step is slowed down by a busy loop (firmware_stub/Makefile)."""
    tgt = TARGETS[target]
    model = resolve_model(model)
    if cfg is None:
        from ..config import load_config
        cfg = load_config()
    make_vars = firmware_vars(model, model.params_from_config(cfg), cfg)
    c_src0, gen0 = default_c_dirs()
    c_src = Path(c_src or c_src0).resolve()
    gen_dir = Path(gen_dir or gen0).resolve()
    build_root = Path(build_root or firmware_build_root()).resolve()
    for f in [gen_dir / name for name in model_sources(model, precision)] + [
            c_src / "dynogen_math.c", c_src / "dynogen_types.h"]:
        if not f.is_file():
            raise PilError(f"{f} is missing: generate the controller C first "
                           f"(dynogen codegen --model {model.name} --out {gen_dir})")
    cmd = ["make", "--no-print-directory", f"-j{min(4, os.cpu_count() or 1)}",
           "-C", str(firmware_dir()), "image", *[f"{k}={v}" for k, v in make_vars.items()],
           f"TARGET={tgt.name}", f"PRECISION={precision}", f"VARIANT={variant}",
           f"FAULT_TEST={fault_test}", f"BUILD={build_root}", f"C_SRC={c_src}",
           f"GEN_DIR={gen_dir}", f"OVERRUN_TRIP={cfg.controller.overrun_trip_count}"]
    if slow:
        cmd += [f"SLOW_LOOPS={slow[0]}", f"SLOW_FROM={slow[1]}", f"SLOW_RUN={slow[2]}"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        tail = "\n".join((r.stdout + r.stderr).strip().splitlines()[-25:])
        raise PilError(f"firmware build failed ({model.name}, {target} {precision} {variant}):"
                       f"\n{tail}")
    suffix = f"-fault{fault_test}" if fault_test else ""
    if slow and slow[0]:
        suffix += f"-slow{slow[0]}-{slow[1]}-{slow[2]}"
    folder = build_root / model.c_prefix / f"{tgt.name}-{precision}-{variant}{suffix}"
    name = f"{model.c_prefix}-fw-{tgt.name}-{precision}-{variant}{suffix}"
    warnings = len(re.findall(r"\bwarning\b", r.stderr, flags=re.IGNORECASE))
    return Build(folder / f"{name}.elf", folder / f"{name}.map", folder, r.stderr, warnings)


def build_plugin(build_root: Path | None = None) -> Path:
    """Build the instruction-count plugin (host shared object)."""
    build_root = Path(build_root or firmware_build_root()).resolve()
    cmd = ["make", "--no-print-directory", "-C", str(firmware_dir()), "plugin",
           f"BUILD={build_root}"]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        raise PilError("QEMU plugin build failed:\n" + (r.stdout + r.stderr)[-3000:])
    return build_root / "plugin" / "libdynogen_insn.so"


def symbols(elf: Path) -> dict[str, tuple[int, int]]:
    """name -> (address without the Thumb bit, size) of the defined symbols."""
    r = subprocess.run(["arm-none-eabi-nm", "-S", "--defined-only", str(elf)],
                       capture_output=True, text=True, check=True)
    out = {}
    for line in r.stdout.splitlines():
        parts = line.split()
        if len(parts) == 4:
            out[parts[3]] = (int(parts[0], 16) & ~1, int(parts[1], 16))
    return out


# --------------------------------------------------------------------------- sizes

_SECTION_KINDS = (".text", ".rodata", ".data", ".bss")


def _kind(section: str) -> str | None:
    for k in _SECTION_KINDS:
        if section == k or section.startswith(k + "."):
            return k
    if section.startswith("COMMON"):
        return ".bss"
    return None


def map_input_sections(map_file: Path) -> list[tuple[str, int, str]]:
    """(input section, size, object) of every section linked into the image."""
    text = map_file.read_text(errors="replace")
    start = text.find("Linker script and memory map")
    lines = text[start:].splitlines() if start >= 0 else []
    out = []
    pending = None
    for line in lines:
        if pending is not None:
            m = re.match(r"^\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$", line)
            if m:
                out.append((pending, int(m.group(2), 16), m.group(3).strip()))
            pending = None
            continue
        m = re.match(r"^ (\.\S+|COMMON)\s+0x([0-9a-f]+)\s+0x([0-9a-f]+)\s+(\S.*)$", line)
        if m:
            out.append((m.group(1), int(m.group(3), 16), m.group(4).strip()))
            continue
        m = re.match(r"^ (\.\S+|COMMON)$", line)
        if m:
            pending = m.group(1)
    return out


def code_size(map_file: Path, precision: str, model: Model | str | None = None) -> dict:
    """Sizes per section kind of the controller objects and of the library helpers."""
    controller = {k: 0 for k in _SECTION_KINDS}
    per_object: dict[str, dict[str, int]] = {}
    helpers: dict[str, int] = {}
    ctrl_objs = controller_objects(resolve_model(model), precision)
    for section, size, obj in map_input_sections(map_file):
        kind = _kind(section)
        if kind is None or size == 0:
            continue
        base = os.path.basename(obj)
        if base in ctrl_objs and "/ctrl/" in obj.replace(os.sep, "/"):
            controller[kind] += size
            per_object.setdefault(base, {k: 0 for k in _SECTION_KINDS})[kind] += size
        elif ".a(" in obj and kind == ".text":
            member = obj[obj.rindex("(") + 1:].rstrip(")")
            lib = os.path.basename(obj[:obj.rindex("(")])
            helpers[f"{lib}({member})"] = helpers.get(f"{lib}({member})", 0) + size
    return {"controller": controller, "controller_objects": per_object,
            "library_text": dict(sorted(helpers.items())),
            "library_text_total": sum(helpers.values())}


def elf_size(elf: Path) -> dict:
    r = subprocess.run(["arm-none-eabi-size", str(elf)], capture_output=True, text=True, check=True)
    vals = r.stdout.splitlines()[1].split()
    return {"text": int(vals[0]), "data": int(vals[1]), "bss": int(vals[2])}


def stack_usage(folder: Path) -> list[dict]:
    """Per-function stack frames from the .su files of a build folder."""
    rows = []
    for su in sorted(folder.rglob("*.su")):
        for line in su.read_text().splitlines():
            parts = line.split("\t")
            if len(parts) != 3:
                continue
            loc, size, qual = parts
            func = loc.rsplit(":", 1)[-1]
            rows.append({"function": func, "bytes": int(size), "qualifier": qual,
                         "object": su.with_suffix(".o").name})
    return rows


# --------------------------------------------------------------------------- run

@dataclass
class QemuRun:
    returncode: int | None
    console: str
    seconds: float
    timed_out: bool


def run_qemu(machine: str, elf: Path, cwd: Path, plugin: list[str] | None = None,
             timeout: float = 300.0, icount_shift: int = 0, reboot: bool = False) -> QemuRun:
    """Run an image with semihosting in `cwd`; kill it after `timeout` seconds.

    icount_shift: each instruction takes 2**shift ns of virtual time (0: 1 ns, the
    figures' runs; the timer sees instructions at that rate). reboot: a system reset
    restarts the image (RAM kept) instead of ending the emulator (-no-reboot)."""
    cmd = ["qemu-system-arm", "-M", machine, "-nographic", "-monitor", "none",
           "-semihosting-config", "enable=on,target=native",
           "-icount", f"shift={int(icount_shift)},align=off,sleep=off",
           *([] if reboot else ["-no-reboot"]), "-kernel", str(elf)]
    if plugin:
        cmd += ["-plugin", ",".join(plugin)]
    t0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=cwd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, errors="replace")
    try:
        out, _ = proc.communicate(timeout=timeout)
        return QemuRun(proc.returncode, out, time.monotonic() - t0, False)
    except subprocess.TimeoutExpired:
        # SIGTERM first: QEMU shuts down cleanly and the plugin writes its counts
        proc.terminate()
        try:
            out, _ = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
        return QemuRun(None, out or "", time.monotonic() - t0, True)


def _no_comma(p: Path, what: str) -> str:
    s = str(p)
    if "," in s:
        raise PilError(f"{what} path {s!r} contains a comma, which QEMU's option syntax cannot take")
    return s


def _instruction_stats(counts: np.ndarray) -> dict:
    return {"min": int(counts.min()), "mean": round(float(counts.mean()), 2),
            "max": int(counts.max()), "steps_measured": int(counts.size),
            "method": "QEMU TCG plugin (firmware_stub/plugin/insn_count.c): every executed "
                      "guest instruction from the step's entry to its return into "
                      "control_loop_tick, callees and library helpers included"}


def _sequence_instruction_stats(vectors: VectorSet, counts: np.ndarray) -> dict:
    out = {}
    for (label, n), start in zip(vectors.sequences, vectors.starts()):
        c = counts[start:start + n]
        out[label] = {"min": int(c.min()), "mean": round(float(c.mean()), 1), "max": int(c.max())}
    return out


def _target(value, limit, applies=True, note=None) -> dict:
    d = {"value": value, "limit": limit, "applies": applies,
         "met": (value is not None and value <= limit) if applies else None}
    if note:
        d["note"] = note
    return d


def run_pil(target: str, precision: str | None, vectors: VectorSet, out_dir: Path,
            cfg=None, c_src: Path | None = None, gen_dir: Path | None = None,
            build_root: Path | None = None, timeout: float = 300.0,
            log=None, enforce_targets: bool = False, model: Model | str | None = None) -> dict:
    """Build, run and compare one model on one target; write pil.json and the run files
    into out_dir.

    model: a Model or a registered name (default: the registry's default, snpi-rbf).
    vectors: the model's inputs (columns reordered to the declaration order if needed).
    Returns the pil.json dict; `report["equivalent"]` is True when every output and state
    element is bit-identical to the reference, `report["targets_met"]` when every
    applicable target is met; `report["passed"]` requires equivalence, and the targets
    too when `enforce_targets` is set.
    Raises ToolMissing / PilError when the run cannot be carried out (registry.UnknownModel
    for an unknown model name).
    """
    from ..config import load_config

    def say(msg):
        if log is not None:
            print(msg, file=log, flush=True)

    model = resolve_model(model)
    if target not in TARGETS:
        raise PilError(f"unknown target {target!r}: expected one of {', '.join(TARGETS)}")
    tgt = TARGETS[target]
    precision = precision or tgt.default_precision
    if precision not in ("f32", "f64"):
        raise PilError(f"unknown precision {precision!r}: expected f32 or f64")
    if precision not in model.precisions:
        raise PilError(f"model {model.name} is generated in {', '.join(model.precisions)} "
                       f"only, not {precision}")
    cfg = cfg if cfg is not None else load_config()
    params = model.params_from_config(cfg)
    speed = firmware_vars(model, params, cfg)["ROLE"] == "speed-controller"
    vectors = model_vectors(model, vectors)
    tools = check_tools()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)

    say(f"building the firmware ({model.name}, {target}, {precision}) ...")
    # the production image is a speed controller's; another model has the PIL image only
    prod = build_image(target, precision, "production", build_root, c_src, gen_dir,
                       model=model, cfg=cfg) if speed else None
    pil = build_image(target, precision, "pil", build_root, c_src, gen_dir, model=model, cfg=cfg)
    sized = prod or pil
    plugin = build_plugin(build_root)
    syms = symbols(pil.elf)
    step_name = f"{model.c_prefix}_step_{precision}"
    for name in (step_name, "control_loop_tick"):
        if name not in syms:
            raise PilError(f"symbol {name} not found in {pil.elf}")
    entry = syms[step_name][0]
    caller_lo, caller_size = syms["control_loop_tick"]

    write_vectors(out_dir / "vectors.dgv", vectors, precision)
    for stale in ("results.dgr", "insn_counts.bin"):
        (out_dir / stale).unlink(missing_ok=True)
    plugin_args = [_no_comma(plugin, "plugin"), f"entry={entry:#x}", f"caller_lo={caller_lo:#x}",
                   f"caller_hi={caller_lo + caller_size:#x}", "out=insn_counts.bin"]
    _no_comma(pil.elf, "image")
    say(f"running {vectors.n_steps} steps under qemu-system-arm -M {tgt.machine} ...")
    run = run_qemu(tgt.machine, pil.elf, out_dir, plugin_args, timeout)
    (out_dir / "qemu-console.txt").write_text(run.console)
    shutil.copy2(pil.elf, out_dir / pil.elf.name)
    shutil.copy2(pil.map, out_dir / pil.map.name)

    report = {
        "model": {"name": model.name, "c_prefix": model.c_prefix, "role": model.role,
                  "inputs": [s.name for s in model.inputs]},
        "target": target, "machine": tgt.machine, "precision": precision,
        "tools": tool_versions(tools),
        "vectors": {"steps": vectors.n_steps, "sequences": len(vectors.sequences),
                    "seed": vectors.seed, "columns": list(vectors.names)},
        "run": {"qemu_seconds": round(run.seconds, 2), "exit_status": run.returncode,
                "timed_out": run.timed_out},
        "images": {"pil": pil.elf.name, "production": prod.elf.name if prod else None},
    }

    def finish(passed: bool, problem: str | None = None) -> dict:
        report["passed"] = passed
        if problem:
            report["problem"] = problem
        (out_dir / "pil.json").write_text(json.dumps(report, indent=2) + "\n")
        return report

    if run.timed_out:
        return finish(False, f"the PIL image did not finish within {timeout:g} s (killed); "
                             f"console: {run.console.strip()[-500:]}")
    if run.returncode != 0:
        what = PIL_EXIT.get(run.returncode, "unexpected exit status")
        return finish(False, f"the PIL image exited with status {run.returncode} ({what}); "
                             f"console: {run.console.strip()[-800:]}")

    try:
        got = read_firmware_results(out_dir / "results.dgr", model, params)
    except (OSError, FormatError) as exc:
        return finish(False, f"the result file cannot be read with the declarations of "
                             f"{model.name}: {exc}")
    say(f"running the Python reference of {model.name} ({precision}) ...")
    ref = run_reference(model, vectors, precision, params=params)
    cmp = compare_results(ref, got, step_labeler(vectors))
    if any("parameter values" in p for p in cmp.problems):
        cmp.problems.append("the image was built from C generated for another configuration: "
                            f"regenerate it (dynogen codegen --model {model.name} --config ... "
                            "--out DIR) and pass --c-dir DIR")
    report["equivalence"] = {
        "bit_identical": cmp.equal, "max_ulp": cmp.max_ulp, "problems": cmp.problems,
        "values_compared": sum(s.values for s in cmp.signals),
        "signals_compared": len(cmp.signals),
        "mismatching_signals": {s.name: s.as_dict() for s in cmp.mismatching()},
        "summary": cmp.summary(),
    }
    nan_only = not cmp.equal and not cmp.problems and nan_encoding_only(ref, got)
    report["equivalence"]["only_nan_encodings_differ"] = nan_only
    if nan_only:
        report["equivalence"]["note"] = NAN_ENCODING_NOTE

    counts_file = out_dir / "insn_counts.bin"
    counts = np.fromfile(counts_file, dtype="<u4") if counts_file.exists() else np.zeros(0, "<u4")
    if counts.size != vectors.n_steps:
        report["instructions_per_step"] = {"error": f"{counts.size} steps counted, "
                                                    f"{vectors.n_steps} run"}
        insn_max = None
    else:
        report["instructions_per_step"] = _instruction_stats(counts)
        report["instructions_per_step"]["per_sequence"] = _sequence_instruction_stats(vectors, counts)
        insn_max = int(counts.max())

    sizes = code_size(sized.map, precision, model)
    report["code_size"] = {
        "controller": sizes["controller"], "controller_objects": sizes["controller_objects"],
        "library_text": sizes["library_text"], "library_text_total": sizes["library_text_total"],
        "source": "linker map of the production image (after --gc-sections)" if prod else
                  "linker map of the PIL image (after --gc-sections; no production image for a "
                  "model that is not a speed controller: the flat views count too)",
        "production_image": elf_size(prod.elf) if prod else None, "pil_image": elf_size(pil.elf),
    }
    su_prod = stack_usage(sized.folder)
    objs = controller_objects(model, precision)
    su_ctrl = [r for r in su_prod if r["object"] in objs]
    step_frame = next((r["bytes"] for r in su_ctrl if r["function"] == step_name), None)
    math_frames = [r["bytes"] for r in su_ctrl
                   if r["object"] == "dynogen_math.o" and r["function"].endswith(precision)]
    m = got.metrics
    report["stack"] = {
        "measured_step_peak_bytes": m.get("step_stack_peak"),
        "measured_control_isr_peak_bytes": m.get("isr_stack_peak"),
        "static_step_bound_bytes": (step_frame + max(math_frames, default=0))
        if step_frame is not None else None,
        "stack_region_bytes": m.get("stack_bytes"),
        "per_function": su_prod,
        "method": "measured: stack painting; the step replayed over every vector from thread "
                  "mode (depth below the caller's SP: the step and all it calls), and the "
                  "control interrupt (exception frame, SysTick_Handler, tick, step) relative to "
                  "the interrupted main loop. static: .su frame of the step plus the deepest "
                  "dynogen_math helper (library helpers have no .su)",
    }
    report["ram"] = {"instance_bytes": m.get("instance_bytes"), "state_bytes": m.get("state_bytes"),
                     "params_bytes": m.get("params_bytes")}
    report["build"] = {"production_warnings": prod.warnings if prod else None,
                       "pil_warnings": pil.warnings,
                       "production_messages": prod.output.strip()[-2000:] if prod else ""}
    timed = precision in tgt.timed_precisions
    note = None if speed else "not a speed controller: the issue's targets are the speed " \
                              "controllers'"
    report["targets"] = {
        "instructions_per_step_max": _target(
            insn_max, LIMITS["instructions_per_step"], timed and speed,
            note or (None if timed else "software double precision on the M4F: no target")),
        "controller_text_bytes": _target(sizes["controller"][".text"],
                                         LIMITS["controller_text_bytes"], speed, note),
        "step_stack_bytes": _target(m.get("step_stack_peak"), LIMITS["stack_bytes"], speed,
                                    note),
        "production_warnings": _target(prod.warnings if prod else None,
                                       LIMITS["production_warnings"], speed, note),
    }
    report["firmware_metrics"] = m
    targets_met = all(t["met"] for t in report["targets"].values() if t["applies"])
    report["equivalent"] = bool(cmp.equal)
    report["targets_met"] = bool(targets_met)
    problem = None
    if not cmp.equal:
        problem = "not bit-identical to the Python reference:\n" + cmp.summary()
        if nan_only:
            problem += "\n" + NAN_ENCODING_NOTE
    elif not targets_met and enforce_targets:
        problem = "targets missed: " + ", ".join(
            f"{k} {t['value']} > {t['limit']}" for k, t in report["targets"].items()
            if t["applies"] and not t["met"])
    return finish(cmp.equal and (targets_met or not enforce_targets), problem)


#: why a run can differ in NaNs only (see nan_encoding_only)
NAN_ENCODING_NOTE = (
    "every difference is a NaN against a NaN with other bits: a NaN the step creates by an "
    "invalid operation (inf - inf, 0 * inf, ...) is the FPU's default NaN, with the sign "
    "bit set on x86 (where the reference runs) and clear on the Cortex-M; an input NaN "
    "propagates unchanged on both. A model that never computes with a non-finite value "
    "(the speed controllers' input guard) has none")


def nan_encoding_only(reference: Results, got: Results) -> bool:
    """True when every differing value is a NaN in both runs (other sign or payload)."""
    from .reference import bits_equal
    for (_, ref), (_, val) in zip(reference.signals(), got.signals()):
        if ref.dtype.kind != "f":
            if not np.array_equal(ref, val):
                return False
            continue
        bad = ~bits_equal(ref, val)
        if bad.any() and not (np.isnan(ref[bad]) & np.isnan(val[bad])).all():
            return False
    return True


def read_firmware_results(path: Path, model: Model, params: dict) -> Results:
    """Read the firmware's result file (no names block) with the model's declarations.

    The firmware packs the real outputs in declaration order (the generated out_values
    view), then the status (if any); the result is returned in the model's declaration
    order. FormatError when the counts or kinds differ from the model's."""
    lay = Layout.of(model, params)
    reals, u32 = lay.real_outputs, lay.u32_outputs
    got = read_results(path, reals + u32, lay.state_elements, lay.param_elements)
    if tuple(got.output_kinds) != ("f",) * len(reals) + ("u",) * len(u32):
        raise FormatError(f"{path}: output kinds {''.join(got.output_kinds)}, the model "
                          f"{model.name} packs {'f' * len(reals) + 'u' * len(u32)}")
    return Results(got.precision, lay.output_names, lay.output_kinds, got.state_names,
                   got.outputs, got.state, got.params, got.param_names, got.metrics)


def format_report(report: dict) -> str:
    """A few lines for the terminal."""
    name = report.get("model", {}).get("name", "?")
    lines = [f"PIL {name} on {report['target']} ({report['machine']}) {report['precision']}: "
             f"{report['vectors']['steps']} steps"]
    eq = report.get("equivalence")
    if eq:
        lines.append(f"  equivalence: {eq['summary'].splitlines()[0] if eq['summary'] else ''}")
    ins = report.get("instructions_per_step")
    if ins and "min" in ins:
        lines.append(f"  instructions/step: min {ins['min']}, mean {ins['mean']}, max {ins['max']}")
    cs = report.get("code_size")
    if cs:
        c = cs["controller"]
        lines.append(f"  controller size: .text {c['.text']} .rodata {c['.rodata']} "
                     f".data {c['.data']} .bss {c['.bss']} bytes "
                     f"(+ {cs['library_text_total']} bytes library .text in the image)")
    st = report.get("stack")
    if st:
        lines.append(f"  stack: step {st['measured_step_peak_bytes']} B measured "
                     f"(static bound {st['static_step_bound_bytes']} B), control ISR path "
                     f"{st['measured_control_isr_peak_bytes']} B")
    ram = report.get("ram")
    if ram:
        lines.append(f"  RAM: instance {ram['instance_bytes']} B (state {ram['state_bytes']} B, "
                     f"params {ram['params_bytes']} B)")
    for name, t in report.get("targets", {}).items():
        if t["applies"]:
            lines.append(f"  target {name}: {t['value']} <= {t['limit']}: "
                         f"{'met' if t['met'] else 'MISSED'}")
    lines.append("  PASSED" if report.get("passed") else
                 "  FAILED: " + str(report.get("problem", "")))
    return "\n".join(lines)
