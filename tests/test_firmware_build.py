"""Firmware stub images build warning-free; production has no semihosting and no stdio."""
from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

from dynogen import registry
from dynogen.verify.pil import build_image, default_c_dirs, symbols

CONFIGS = [("cortex-m4f", "f32"), ("cortex-m7", "f64"), ("cortex-m7", "f32")]
GEN_DIR = Path(os.environ.get("DYNOGEN_FW_GEN_DIR") or default_c_dirs()[1])

#: symbols a production image must not contain: semihosting, stdio, heap, exit
FORBIDDEN = re.compile(r"^(sh_\w+|fw_cpu_semihost\w*|printf|puts|putchar|fwrite|fputs|"
                       r"_write|_read|_open|_close|_sbrk|malloc|free|exit|_exit|"
                       r"initialise_monitor_handles)$")


def _disassembly(elf: Path) -> str:
    return subprocess.run(["arm-none-eabi-objdump", "-d", str(elf)], capture_output=True,
                          text=True, check=True).stdout


@pytest.mark.parametrize("target,precision", CONFIGS + [("cortex-m4f", "f64")])
def test_production_image(target, precision):
    b = build_image(target, precision, "production", gen_dir=GEN_DIR)
    assert b.elf.is_file() and b.map.is_file()
    assert b.warnings == 0 and "warning" not in b.output.lower(), b.output
    nm = subprocess.run(["arm-none-eabi-nm", "--defined-only", str(b.elf)], capture_output=True,
                        text=True, check=True).stdout
    undefined = subprocess.run(["arm-none-eabi-nm", "-u", str(b.elf)], capture_output=True,
                               text=True, check=True).stdout
    names = {line.split()[-1] for line in nm.splitlines() if line.strip()}
    assert not [n for n in names if FORBIDDEN.match(n)]
    assert not undefined.strip()
    assert "bkpt" not in _disassembly(b.elf)          # no semihosting trap anywhere
    for needed in ("Reset_Handler", "SysTick_Handler", "HardFault_Handler", "control_loop_tick",
                   f"dynogen_ctrl_step_{precision}", f"dynogen_ctrl_default_params_{precision}"):
        assert needed in names
    sus = list(b.folder.rglob("*.su"))
    assert any(p.name == f"dynogen_ctrl_{precision}.su" for p in sus)


@pytest.mark.parametrize("variant", ["production", "pil"])
@pytest.mark.parametrize("name", [m.name for m in registry.speed_controllers()])
def test_every_speed_controller_builds(name, variant):
    """Each registered speed controller's image: warning-free, its own step linked and
    called from the control loop, no other model's code in it."""
    model = registry.get(name)
    b = build_image("cortex-m7", "f32", variant, gen_dir=GEN_DIR, model=model)
    assert b.warnings == 0 and "warning" not in b.output.lower(), b.output
    assert b.folder.parent.name == model.c_prefix and model.c_prefix in b.elf.name
    syms = symbols(b.elf)
    prefixes = {m.c_prefix for m in registry.models()}
    for fn in ("step", "init", "in_from_values", "default_params"):
        assert f"{model.c_prefix}_{fn}_f32" in syms, fn
    # the safety supervisor runs after every speed controller (firmware_stub/README.md)
    supervisor = registry.get("supervisor").c_prefix
    for other in prefixes - {model.c_prefix, supervisor}:
        assert not [s for s in syms if s.startswith(other + "_")], other
    calls = _disassembly(b.elf)
    tick = calls[calls.index("<control_loop_tick>:"):]
    tick = tick[:tick.index("\n\n")]
    assert f"<{model.c_prefix}_step_f32>" in tick
    assert f"<{model.c_prefix}_in_from_values_f32>" in tick
    assert f"<{supervisor}_step_f32>" in tick


@pytest.mark.parametrize("target,precision", CONFIGS)
def test_pil_image(target, precision):
    b = build_image(target, precision, "pil", gen_dir=GEN_DIR)
    assert b.warnings == 0 and "warning" not in b.output.lower(), b.output
    assert "bkpt\t0x00ab" in _disassembly(b.elf)     # semihosting only here


def test_vector_table_and_fpu_enable_first():
    """Word 0 is the initial SP (top of the stack region), word 1 the reset handler;
    the reset handler writes CPACR before it calls anything."""
    b = build_image("cortex-m4f", "f32", "production", gen_dir=GEN_DIR)
    words = subprocess.run(["arm-none-eabi-objdump", "-s", "-j", ".vectors", str(b.elf)],
                           capture_output=True, text=True, check=True).stdout
    first = [ln for ln in words.splitlines() if ln.strip().startswith("0000 ")][0].split()
    sp = int.from_bytes(bytes.fromhex(first[1]), "little")
    reset = int.from_bytes(bytes.fromhex(first[2]), "little")
    syms = {ln.split()[-1]: int(ln.split()[0], 16) for ln in subprocess.run(
        ["arm-none-eabi-nm", str(b.elf)], capture_output=True, text=True,
        check=True).stdout.splitlines() if len(ln.split()) == 3}
    assert 0x20000000 < sp <= 0x20400000 and sp % 8 == 0
    assert reset == syms["Reset_Handler"] | 1                 # Thumb bit set
    dis = _disassembly(b.elf)
    body = dis[dis.index("<Reset_Handler>:"):]
    body = body[:body.index("\n\n")]
    first_call = body.index("\tbl")
    assert ".word\t0xe000ed88" in body                        # CPACR address
    assert "#15728640" in body[:first_call]                    # |= 0x00F00000: CP10, CP11 on
    assert not re.search(r"\tv[a-z]", body)                    # no FP instruction in here
    assert "memcpy" not in body and "memset" not in body       # init loops stay loops


def test_bad_configuration_is_refused(tmp_path):
    fw = str(Path(__file__).resolve().parents[1] / "firmware_stub")
    r = subprocess.run(["make", "-C", fw, "image", "TARGET=cortex-m3"], capture_output=True,
                       text=True)
    assert r.returncode != 0 and "TARGET must be cortex-m4f or cortex-m7" in r.stdout + r.stderr
    r = subprocess.run(["make", "-C", fw, "image", "MODEL=no_such_model", f"BUILD={tmp_path}"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "missing" in r.stderr and "no_such_model_f32.c" in r.stderr
