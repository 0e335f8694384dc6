"""Helpers shared by the verification tests (tests/test_verify_*.py) and the benchmark.

`generated_sources()` generates the C of the current reference model once per
process, into a temporary folder, with the code generator's Python API, so the
tests verify exactly the model they run with (whether c_src/generated is up to date
is the code generator's own test). `perturbed_copy` makes a copy of sources with one
textual change, for the tests that show a wrong C is caught.
"""
from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from pathlib import Path

from . import cbuild


@functools.lru_cache(maxsize=None)
def _tmp_root() -> Path:
    root = Path(tempfile.mkdtemp(prefix="dynogen-verify-test-"))
    atexit.register(shutil.rmtree, root, True)
    return root


@functools.lru_cache(maxsize=None)
def generated_sources() -> cbuild.Sources:
    from ..config import load_config
    from .suite import generate_sources

    return generate_sources(load_config(), ("f64", "f32"), _tmp_root() / "generated")


@functools.lru_cache(maxsize=None)
def config_and_params():
    from ..config import load_config
    from ..controller.snpi_rbf import params_from_config

    cfg = load_config()
    return cfg, params_from_config(cfg)


def interface() -> cbuild.Interface:
    return cbuild.Interface.for_params(config_and_params()[1])


def perturbed_copy(sources: cbuild.Sources, file_name: str, old: str, new: str,
                   count: int = 1, dest: Path | None = None) -> cbuild.Sources:
    """A copy of `sources` (generated files and hand-written helpers) with the first
    `count` occurrences of `old` replaced by `new` in `file_name`."""
    dest = dest or Path(tempfile.mkdtemp(prefix="perturbed-", dir=_tmp_root()))
    gen = dest / "generated"
    shutil.copytree(sources.generated, gen)
    for name in cbuild.HAND_WRITTEN:
        shutil.copy2(sources.hand_written / name, dest / name)
    path = gen / file_name
    text = path.read_text("utf-8")
    if text.count(old) < count:
        raise ValueError(f"{old!r} occurs {text.count(old)} times in {file_name}, fewer than {count}")
    path.write_text(text.replace(old, new, count), "utf-8")
    return cbuild.Sources(gen, dest)
