"""Helpers shared by the verification tests (tests/test_verify_*.py) and the benchmark.

`generated_sources()` generates the C of every registered model once per process, into
a temporary folder, with the code generator's Python API, so the tests verify exactly
the models they run with (whether c_src/generated is up to date is the code generator's
own test). `perturbed_copy` makes a copy of sources with one textual change, for the
tests that show a wrong C is caught. `model_build` and `model_vectors` cache a build
and a vector set per model.
"""
from __future__ import annotations

import atexit
import functools
import shutil
import tempfile
from pathlib import Path

from ..model import Model
from . import cbuild
from .layout import Layout
from .sources import HAND_WRITTEN, Sources, generate_sources


@functools.lru_cache(maxsize=None)
def _tmp_root() -> Path:
    root = Path(tempfile.mkdtemp(prefix="dynogen-verify-test-"))
    atexit.register(shutil.rmtree, root, True)
    return root


@functools.lru_cache(maxsize=None)
def config():
    from ..config import load_config
    return load_config()


@functools.lru_cache(maxsize=None)
def generated_sources(models: tuple[Model, ...] | None = None) -> Sources:
    """The C of `models` (default: every registered model), generated once per process."""
    from .. import registry

    models = tuple(models) if models is not None else registry.models()
    key = "-".join(m.c_prefix for m in models)
    folder = _tmp_root() / f"generated-{abs(hash(key)):x}"
    return generate_sources(config(), models, ("f64", "f32"), folder)


@functools.lru_cache(maxsize=None)
def params_of(model: Model) -> dict:
    return model.params_from_config(config())


def config_and_params(model: Model | None = None):
    """(configuration, parameters of `model`, default: the registry's default model)."""
    from .. import registry
    return config(), params_of(model or registry.get(registry.DEFAULT))


def layout(model: Model) -> Layout:
    return Layout.of(model, params_of(model))


def model_build(model: Model, toolchain: cbuild.Toolchain = cbuild.DEFAULT_TOOLCHAIN,
                precisions=("f64", "f32"), instrument: bool = False,
                sources: Sources | None = None) -> cbuild.Build:
    return cbuild.build(model, sources or generated_sources(), toolchain, precisions,
                        layout(model), instrument=instrument)


@functools.lru_cache(maxsize=None)
def model_vectors(model: Model, scale: float = 1.0):
    from .vectors import generate_vectors
    return generate_vectors(model, config(), scale=scale)


def perturbed_copy(sources: Sources, file_name: str, old: str, new: str,
                   count: int = 1, dest: Path | None = None) -> Sources:
    """A copy of `sources` (generated files and hand-written helpers) with the first
    `count` occurrences of `old` replaced by `new` in `file_name`."""
    dest = dest or Path(tempfile.mkdtemp(prefix="perturbed-", dir=_tmp_root()))
    gen = dest / "generated"
    shutil.copytree(sources.generated, gen)
    for name in HAND_WRITTEN:
        shutil.copy2(sources.hand_written / name, dest / name)
    path = gen / file_name
    text = path.read_text("utf-8")
    if text.count(old) < count:
        raise ValueError(f"{old!r} occurs {text.count(old)} times in {file_name}, fewer than {count}")
    path.write_text(text.replace(old, new, count), "utf-8")
    return Sources(gen, dest)
