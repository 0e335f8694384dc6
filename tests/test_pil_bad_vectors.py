"""`dynogen pil --vectors` with a bad vector file: truncated, of the wrong length, of a
precision the format does not have, of another model's columns, not a vector file at
all. Each exits 2 with a message naming the file before any firmware is built, prints no
traceback and writes nothing."""
import contextlib
import io
import struct

import numpy as np
import pytest

from dynogen import registry
from dynogen.cli import main
from dynogen.verify.vectors import VectorSet, read_vectors, write_vectors

MODEL = registry.get("snpi-rbf")
NAMES = tuple(s.name for s in MODEL.inputs)


def _good(path, precision="f32", steps=12):
    rng = np.random.default_rng(5)
    vs = VectorSet(NAMES, rng.normal(size=(steps, len(NAMES))), [("a", steps // 2), ("b", steps - steps // 2)])
    write_vectors(path, vs, precision)
    return path.read_bytes()


def _header(raw):
    return list(struct.unpack_from("<6I", raw, 8))


def _with_header(raw, **fields):
    names = ["version", "size", "k", "n", "s", "offset"]
    h = _header(raw)
    for key, value in fields.items():
        h[names.index(key)] = value
    return raw[:8] + struct.pack("<6I", *h) + raw[32:]


def _cases(tmp_path):
    raw = _good(tmp_path / "good.dgv")
    k, n = _header(raw)[2], _header(raw)[3]
    f64 = _good(tmp_path / "good64.dgv", "f64")
    other = VectorSet(("a", "b"), np.zeros((4, 2)), [("x", 4)])
    write_vectors(tmp_path / "other.dgv", other, "f32")
    return {
        "empty": (b"", "not a dynogen vector file"),
        "truncated header": (raw[:20], "not a dynogen vector file"),
        "truncated names": (raw[:40], "names block too short"),
        "truncated data": (raw[:-3], f"expected {len(raw)} for {n} steps"),
        "one step short": (raw[:-4 * k], f"expected {len(raw)} for {n} steps"),
        "longer than its header": (raw + b"\0" * 4 * k, f"expected {len(raw)} for {n} steps"),
        "more steps in the header": (_with_header(raw, n=n + 1), f"for {n + 1} steps"),
        "sequences not adding up": (raw[:32] + struct.pack("<I", 1) + raw[36:], "add up to"),
        "two bytes per real": (_with_header(raw, size=2), "bytes per real is 2: expected 4 or 8"),
        "f64 header on f32 data": (_with_header(raw, size=8), f"for {n} steps"),
        "f32 header on f64 data": (_with_header(f64, size=4), f"for {n} steps"),
        "huge sequence count": (_with_header(raw, s=2 ** 31), "announces more than the file holds"),
        "another model's columns": ((tmp_path / "other.dgv").read_bytes(),
                                    "the file has the columns a, b; model snpi-rbf takes"),
        "version 2": (_with_header(raw, version=2), "format version 2"),
    }


def test_the_good_file_reads_back(tmp_path):
    _good(tmp_path / "v.dgv")
    vs, precision = read_vectors(tmp_path / "v.dgv")
    assert vs.names == NAMES and precision == "f32" and vs.n_steps == 12


CASES = ["empty", "truncated header", "truncated names", "truncated data", "one step short",
         "longer than its header", "more steps in the header", "sequences not adding up",
         "two bytes per real", "f64 header on f32 data", "f32 header on f64 data",
         "huge sequence count", "another model's columns", "version 2"]


def test_every_case_is_tried(tmp_path):
    assert sorted(_cases(tmp_path)) == sorted(CASES)


@pytest.mark.parametrize("case", CASES)
def test_bad_vector_files_exit_2_and_write_nothing(tmp_path, case):
    data, message = _cases(tmp_path)[case]
    work = tmp_path / "work"
    work.mkdir()
    bad = work / "bad.dgv"
    bad.write_bytes(data)
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(["pil", "--target", "cortex-m4f", "--vectors", str(bad), "--out",
                       str(work / "out")])
    text = err.getvalue()
    assert status == 2, text
    assert "Traceback" not in text
    assert text.startswith("dynogen pil: ") and str(bad) in text, text
    assert message in text, text
    assert len(text.strip().splitlines()) == 1, text
    assert sorted(p.name for p in work.iterdir()) == ["bad.dgv"]
