"""The vector table of the firmware's XCP build: the model's own vector set as C data.

    python -m dynogen.a2l.vector_table --prefix dynogen_ctrl --precision f32 --out xcp_vectors.c

Takes: a registered model (by C prefix), a precision and a row count. Gives: the C
file of `xcp_vector_set` (firmware_stub/src/xcp_vectors.h): the first rows of
`dynogen.verify.vectors.generate_vectors(model)`, each input rounded to the
precision and stored as its bit pattern (NaN payloads kept), written from
templates/xcp_vectors.c.j2. `table_rows` gives the same rows to a Python reference.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import jinja2
import numpy as np

from .. import __version__

#: rows in the table by default: 4.1 s of control steps at 2 kHz before it repeats
DEFAULT_ROWS = 8192
WORDS = {"f32": (np.float32, np.uint32, "u", 8), "f64": (np.float64, np.uint64, "ull", 16)}


def table_rows(model, precision: str, rows: int = DEFAULT_ROWS) -> np.ndarray:
    """(rows, inputs) array in the precision's dtype: the rows the firmware plays."""
    from ..verify.vectors import generate_vectors
    vs = generate_vectors(model)
    real = WORDS[precision][0]
    data = np.asarray(vs.data[:rows], dtype=np.float64).astype(real)
    if rows <= 0 or data.shape[0] == 0:
        raise ValueError(f"rows {rows}: at least one row")
    return data


def render(model, precision: str, rows: int = DEFAULT_ROWS) -> str:
    data = table_rows(model, precision, rows)
    _, word, suffix, digits = WORDS[precision]
    words = data.view(word).reshape(-1)
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(Path(__file__).with_name("templates"))),
                             undefined=jinja2.StrictUndefined, trim_blocks=True,
                             lstrip_blocks=True, keep_trailing_newline=True)
    width = 4 if precision == "f64" else 6
    lines = [", ".join(f"0x{int(w):0{digits}X}{suffix}" for w in words[i:i + width])
             for i in range(0, len(words), width)]
    return env.get_template("xcp_vectors.c.j2").render(
        generator=f"dynogen {__version__} (python -m dynogen.a2l.vector_table)",
        model=model.name, precision=precision, rows=data.shape[0],
        inputs=[s.name for s in model.inputs], lines=lines)


def main(argv=None) -> int:
    from .. import registry
    ap = argparse.ArgumentParser(prog="python -m dynogen.a2l.vector_table",
                                 description=__doc__.splitlines()[0])
    ap.add_argument("--prefix", required=True, help="the model's C prefix (firmware MODEL)")
    ap.add_argument("--precision", choices=tuple(WORDS), required=True)
    ap.add_argument("--rows", type=int, default=DEFAULT_ROWS,
                    help="rows of the vector set in the table (default %(default)s)")
    ap.add_argument("--out", type=Path, required=True)
    a = ap.parse_args(argv)
    found = [m for m in registry.models() if m.c_prefix == a.prefix]
    if not found:
        print(f"vector_table: no registered model has the C prefix {a.prefix!r}", file=sys.stderr)
        return 2
    if a.rows <= 0:
        print(f"vector_table: --rows {a.rows}: at least one row", file=sys.stderr)
        return 2
    text = render(found[0], a.precision, a.rows)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = a.out.with_name(f".{a.out.name}.partial")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(a.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
