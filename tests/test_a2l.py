"""The A2L of the firmware (dynogen a2l): clean under a2ltool --check --strict and
pya2ldb's Validator, every address the one an independent pyelftools walk of the
image's symbol table and DWARF gives, a stale A2L caught, the same bytes every time.

The image is the XCP build of the default speed controller on the M4F
(`make -C firmware_stub image VARIANT=xcp`), which writes its A2L next to the ELF."""
from __future__ import annotations

import dataclasses
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from dynogen import registry
from dynogen.config import load_config
from dynogen.config.schema import Controller

ROOT = Path(__file__).resolve().parents[1]
FW = ROOT / "firmware_stub"
GEN = ROOT / "c_src" / "generated"
A2LTOOL = Path(sys.executable).with_name("a2ltool")
FLT_MAX = 3.4028234663852886e38
MODEL = registry.get(registry.DEFAULT)


def build_xcp(build: Path, gen_dir: Path = GEN) -> tuple[Path, Path]:
    """(ELF, A2L) of the XCP build of the default model on the M4F, in `build`."""
    r = subprocess.run(["make", "-s", "--no-print-directory", "-C", str(FW), "image",
                        "VARIANT=xcp", "TARGET=cortex-m4f", f"MODEL={MODEL.c_prefix}",
                        f"BUILD={build}", f"GEN_DIR={gen_dir}", f"PYTHON={sys.executable}"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout + r.stderr
    out = build / MODEL.c_prefix / "cortex-m4f-f32-xcp"
    elf = out / f"{MODEL.c_prefix}-fw-cortex-m4f-f32-xcp.elf"
    return elf, elf.with_suffix(".a2l")


@pytest.fixture(scope="module")
def image(tmp_path_factory):
    if not A2LTOOL.is_file():
        pytest.fail(f"a2ltool missing next to {sys.executable}: pip install -e '.[tools]'")
    elf, a2l = build_xcp(tmp_path_factory.mktemp("xcp-build"))
    assert elf.is_file() and a2l.is_file()
    return elf, a2l


def dynogen(*args: str) -> subprocess.CompletedProcess:
    """`dynogen ARGS` in this process (the CLI's main), its status and output."""
    import contextlib
    import io
    from dynogen.cli import main
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main(list(args))
        except SystemExit as exc:          # argparse
            status = exc.code
    return subprocess.CompletedProcess(list(args), status, out.getvalue(), err.getvalue())


# ------------------------------------------------------------------ the A2L's objects

OBJECT = re.compile(r"/begin (CHARACTERISTIC|MEASUREMENT) (\S+) \"[^\"]*\"\s*(.*?)/end \1", re.S)


def a2l_objects(text: str) -> dict[str, dict]:
    """name -> kind, address, data type or record layout, dims, symbol, limits, mask."""
    out = {}
    for kind, name, body in OBJECT.findall(text):
        words = body.split()
        if kind == "CHARACTERISTIC":       # VALUE|VAL_BLK address layout maxdiff method lo hi
            address, datatype, lo, hi = int(words[1], 16), words[2], words[5], words[6]
        else:                              # datatype method resolution accuracy lo hi
            datatype, lo, hi = words[0], words[4], words[5]
            address = int(re.search(r"ECU_ADDRESS (0x[0-9A-Fa-f]+)", body).group(1), 16)
        dims = re.search(r"MATRIX_DIM ([\d ]+)", body)
        mask = re.search(r"BIT_MASK (0x[0-9A-Fa-f]+)", body)
        out[name] = {"kind": kind, "address": address, "datatype": datatype,
                     "lower": float(lo), "upper": float(hi),
                     "dims": tuple(int(x) for x in dims.group(1).split()) if dims else (),
                     "symbol": re.search(r'SYMBOL_LINK "([^"]+)"', body).group(1),
                     "mask": int(mask.group(1), 16) if mask else 0}
    return out


# --------------------------------------------------- independent walk with pyelftools

def _strip(die):
    while die.tag in ("DW_TAG_typedef", "DW_TAG_const_type", "DW_TAG_volatile_type"):
        die = die.get_DIE_from_attribute("DW_AT_type")
    return die


def _dims(die) -> tuple[tuple[int, ...], object]:
    dims = []
    if die.tag == "DW_TAG_array_type":
        for sub in die.iter_children():
            if sub.tag == "DW_TAG_subrange_type":
                if "DW_AT_count" in sub.attributes:
                    dims.append(sub.attributes["DW_AT_count"].value)
                else:
                    dims.append(sub.attributes["DW_AT_upper_bound"].value + 1)
        die = _strip(die.get_DIE_from_attribute("DW_AT_type"))
    return tuple(dims), die


def elf_layout(elf: Path, paths: set[str]) -> dict[str, tuple[int, tuple[int, ...], str, int]]:
    """path ('control_instance.state.c') -> (address, dims, base type name, size), from
    the symbol table (the root object's address) and the DWARF (member offsets, types)."""
    from elftools.elf.elffile import ELFFile
    roots = {p.split(".")[0] for p in paths}
    out = {}
    with open(elf, "rb") as f:
        ef = ELFFile(f)
        symbols = {s.name: s["st_value"] for s in ef.get_section_by_name(".symtab").iter_symbols()
                   if s["st_info"]["type"] == "STT_OBJECT" and s.name in roots}
        variables = {}
        for cu in ef.get_dwarf_info().iter_CUs():
            for die in cu.iter_DIEs():
                if die.tag != "DW_TAG_variable" or "DW_AT_location" not in die.attributes:
                    continue
                # a definition of an object declared in a header names its declaration
                decl = (die.get_DIE_from_attribute("DW_AT_specification")
                        if "DW_AT_specification" in die.attributes else die)
                name = decl.attributes.get("DW_AT_name")
                if name and name.value.decode() in roots:
                    variables[name.value.decode()] = decl
        assert set(variables) == roots == set(symbols), (roots, set(variables), set(symbols))
        for path in paths:
            root, *members = path.split(".")
            address, die = symbols[root], _strip(variables[root].get_DIE_from_attribute("DW_AT_type"))
            for member in members:
                assert die.tag == "DW_TAG_structure_type", path
                child = next(c for c in die.iter_children() if c.tag == "DW_TAG_member"
                             and c.attributes["DW_AT_name"].value.decode() == member)
                address += child.attributes["DW_AT_data_member_location"].value
                die = _strip(child.get_DIE_from_attribute("DW_AT_type"))
            dims, base = _dims(die)
            out[path] = (address, dims, base.attributes["DW_AT_name"].value.decode(),
                         base.attributes["DW_AT_byte_size"].value)
    return out


A2L_TYPE = {("float", 4): "FLOAT32_IEEE", ("double", 8): "FLOAT64_IEEE",
            ("long unsigned int", 4): "ULONG", ("unsigned int", 4): "ULONG"}


# ------------------------------------------------------------------------------ tests

def test_a2ltool_strict_check_is_clean_and_can_fail(image, tmp_path):
    _, a2l = image
    r = subprocess.run([str(A2LTOOL), str(a2l), "--check", "--strict"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode == 0 and "No problems found" in r.stdout, r.stdout + r.stderr
    # the same check on a broken copy (an object referring to a COMPU_METHOD that does not
    # exist) fails: the check is not a formality
    broken = tmp_path / "broken.a2l"
    broken.write_text(a2l.read_text().replace("CM_N_m_s_per_rad", "CM_missing", 1))
    r = subprocess.run([str(A2LTOOL), str(broken), "--check", "--strict"], capture_output=True,
                       text=True, timeout=60)
    assert r.returncode != 0, r.stdout + r.stderr


PYA2L_SCRIPT = """
import json, sys
from pya2l import import_a2l, model
from pya2l.api.validate import Validator
session = import_a2l(sys.argv[1], in_memory=True, progress_bar=False, loglevel="ERROR")
with open(sys.argv[2], "w") as f:
    json.dump({"diagnostics": [str(d) for d in Validator(session)()],
               "characteristics": [c.name for c in session.query(model.Characteristic)],
               "measurements": [m.name for m in session.query(model.Measurement)],
               "groups": [g.groupName for g in session.query(model.Group)]}, f)
"""


def test_pya2ldb_parses_it_and_its_validator_reports_nothing(image, tmp_path):
    """In a process of its own: pya2ldb installs a global traceback hook and takes
    about 120 MB; a syntax error is only logged, so the objects are counted too."""
    _, a2l = image
    report = tmp_path / "pya2l.json"
    r = subprocess.run([sys.executable, "-c", PYA2L_SCRIPT, str(a2l), str(report)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    got = json.loads(report.read_text())
    assert got["diagnostics"] == []
    objects = a2l_objects(a2l.read_text())
    assert sorted(got["characteristics"] + got["measurements"]) == sorted(objects)
    assert {"parameters", "state", "inputs", "outputs", "status"} <= set(got["groups"])


def test_objects_are_the_models_signals(image):
    _, a2l = image
    objects = a2l_objects(a2l.read_text())
    params = MODEL.params_from_config(load_config())
    iface = MODEL.interface(params)
    chars = sorted(n for n, o in objects.items() if o["kind"] == "CHARACTERISTIC")
    assert chars == sorted(f"params.{s.name}" for s in iface.params)
    expected = ([f"state.{s.name}" for s in iface.state] + [f"inputs.{s.name}" for s in iface.inputs]
                + [f"outputs.{s.name}" for s in iface.outputs]
                + [f"outputs.status.{b.name}" for b in MODEL.status_bits] + ["steps"])
    assert sorted(n for n, o in objects.items() if o["kind"] == "MEASUREMENT") == sorted(expected)
    assert len(objects) >= 20
    for bit in MODEL.status_bits:
        flag = objects[f"outputs.status.{bit.name}"]
        assert flag["mask"] == bit.value and flag["address"] == objects["outputs.status"]["address"]
    text = a2l.read_text()
    assert "ASAP2_VERSION 1 71" in text and "/begin IF_DATA XCP" in text
    for s in iface.params + iface.state:
        if s.ctype == "real" and s.unit != "1":
            assert f'"{s.unit}"' in text, f"no COMPU_METHOD with the unit {s.unit}"


def test_every_address_type_and_dimension_is_the_images(image):
    """Against pyelftools, not a2ltool: the root object's address from the symbol table,
    each member's offset, type and array bounds from the DWARF."""
    elf, a2l = image
    objects = a2l_objects(a2l.read_text())
    layout = elf_layout(elf, {o["symbol"] for o in objects.values()})
    for name, o in objects.items():
        address, dims, base, size = layout[o["symbol"]]
        assert o["address"] == address, name
        assert o["dims"] == dims, name
        datatype = o["datatype"] if o["kind"] == "MEASUREMENT" else o["datatype"][len("RL_"):]
        assert A2L_TYPE[(base, size)] == datatype, (name, base, size)


def test_parameter_limits_are_the_configurations_validated_ranges(image):
    _, a2l = image
    objects = a2l_objects(a2l.read_text())
    spec = {f.name: f.metadata for f in dataclasses.fields(Controller)}
    # the parameter and the entry it is copied from (ts is controller.sample_time)
    for param, entry in (("ts", "sample_time"), ("kp_max", "kp_max"), ("eta", "eta"),
                         ("alpha", "alpha"), ("torque_max", "torque_max")):
        lo, hi = spec[entry]["lo"], spec[entry]["hi"]
        o = objects[f"params.{param}"]
        assert (o["lower"], o["upper"]) == (lo, min(hi, FLT_MAX)), param
    # lock_error is configured in rpm and used in rad/s: the range (0, inf) either way
    assert (objects["params.lock_error"]["lower"], objects["params.lock_error"]["upper"]) == (0.0, FLT_MAX)
    # computed from several entries: no validated range of its own
    o = objects["params.j_emulated"]
    assert (o["lower"], o["upper"]) == (-FLT_MAX, FLT_MAX)


def test_if_data_xcp_states_the_slaves_numbers(image):
    """The numbers of IF_DATA XCP against the #defines of the slave's own header."""
    _, a2l = image
    header = (FW / "src" / "xcp.h").read_text()
    define = {k: v for k, v in re.findall(r"#define (XCP_\w+) \((\d+)u\)", header)}
    protocol = re.search(r"/begin PROTOCOL_LAYER\s+(\S+)((?: \d+){7}) (\d+) (\d+)", a2l.read_text())
    assert (protocol.group(3), protocol.group(4)) == (define["XCP_MAX_CTO"], define["XCP_MAX_DTO"])
    daq = re.search(r"/begin DAQ\s+DYNAMIC (\d+) (\d+) 0 .* (\d+) NO_OVERLOAD_INDICATION",
                    a2l.read_text())
    assert daq.groups() == (define["XCP_MAX_DAQ"], define["XCP_MAX_EVENT_CHANNEL"],
                            str(int(define["XCP_MAX_DTO"]) - 1))
    # one event, the control step, every ts = 500 us: 5 x 100 us
    assert re.search(r'/begin EVENT "control step" "step" 0 DAQ 1 5 5 0', a2l.read_text())
    assert "HEADER_LEN_CTR_WORD NO_CHECKSUM" in a2l.read_text()


def test_output_is_deterministic_and_has_no_a2ltool_banner(image, tmp_path):
    elf, a2l = image
    first, second = tmp_path / "1.a2l", tmp_path / "2.a2l"
    for out in (first, second):
        r = dynogen("a2l", "--elf", str(elf), "--out", str(out))
        assert r.returncode == 0, r.stdout + r.stderr
    assert first.read_bytes() == second.read_bytes() == a2l.read_bytes()
    assert "/* a2ltool" not in first.read_text()
    # 58: the state-health index's six weights, the state `health` and the STATE_RESET bit
    assert re.search(r"(\d+) CHARACTERISTIC/MEASUREMENT objects", r.stdout).group(1) == "58"


def test_a_stale_a2l_is_caught(image, tmp_path):
    """One state member more in the controller struct: rebuilt, every later member moves.
    a2ltool would repair the addresses without a word; `dynogen a2l --check` lists them."""
    elf, a2l = image
    gen = tmp_path / "generated"
    shutil.copytree(GEN, gen)
    header = gen / f"{MODEL.c_prefix}_f32.h"
    text = header.read_text()
    kp = re.search(r"\n(\s*)float32_t kp;[^\n]*\n", text)
    assert kp, "state member kp not found in the generated header"
    header.write_text(text[:kp.end()] + f"{kp.group(1)}float32_t spare;\n" + text[kp.end():])
    new_elf, new_a2l = build_xcp(tmp_path / "build", gen)
    r = dynogen("a2l", "--elf", str(elf), "--check", str(a2l))
    assert r.returncode == 0 and "up to date" in r.stdout, r.stdout + r.stderr
    r = dynogen("a2l", "--elf", str(new_elf), "--check", str(a2l))
    assert r.returncode == 1, r.stdout + r.stderr
    stale = [ln for ln in r.stdout.splitlines() if ln.startswith("stale: ")]
    old, new = a2l_objects(a2l.read_text()), a2l_objects(new_a2l.read_text())
    moved = [n for n in old if old[n]["address"] != new[n]["address"]]
    assert "state.ki" in moved and "state.kp" not in moved and "params.kp_max" not in moved
    assert any(f"0x{new['state.ki']['address']:X}" in ln for ln in stale), stale


def test_bad_input_exits_2_and_writes_nothing(image, tmp_path):
    elf, _ = image
    out = tmp_path / "x.a2l"
    not_elf = tmp_path / "not.elf"
    not_elf.write_text("not an image")
    for args in (["--elf", str(not_elf)], ["--elf", str(tmp_path / "missing.elf")],
                 ["--elf", str(elf), "--model", "pi"]):
        r = dynogen("a2l", *args, "--out", str(out))
        assert r.returncode == 2, (args, r.stdout, r.stderr)
        assert "dynogen a2l:" in r.stderr and not out.exists()
