"""Where the C of a model is: its generated files (per precision) and the hand-written
helpers, taken from a folder or generated for a run.

Takes a `Model` and a folder (or a configuration to generate from); gives `Sources`,
whose `files(model, precisions)` are the exact files a build compiles. The file names
are the code generator's (`dynogen.codegen.generate.file_names`).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

from ..model import Model

REPO = Path(__file__).resolve().parents[3]
C_SRC = REPO / "c_src"
GENERATED = C_SRC / "generated"
HAND_WRITTEN = ("dynogen_types.h", "dynogen_math.h", "dynogen_math.c")
PRECISIONS = ("f64", "f32")


class SourcesMissing(RuntimeError):
    """A C source a build needs is not there."""


def build_folder(name: str, env: str) -> Path:
    """The folder of one kind of build: the environment variable `env`, else
    build/<name> in the repository, else ~/.cache/dynogen/<name> (an installed copy)."""
    given = os.environ.get(env)
    if given:
        return Path(given)
    if (REPO / "pyproject.toml").is_file():
        return REPO / "build" / name
    return Path.home() / ".cache" / "dynogen" / name


def model_files(model: Model, precision: str) -> tuple[str, str, str]:
    """(header, source, parameter source) names of the model's C in one precision."""
    from dynogen.codegen.generate import file_names
    return file_names(model, precision)


def model_precisions(model: Model, precisions: Iterable[str] = PRECISIONS) -> tuple[str, ...]:
    """The asked precisions the model is generated in."""
    return tuple(p for p in precisions if p in model.precisions)


@dataclass(frozen=True)
class Sources:
    """Where the generated C (per model and precision) and the hand-written helpers are."""
    generated: Path
    hand_written: Path

    def hand_written_files(self) -> list[Path]:
        return [self.hand_written / name for name in HAND_WRITTEN]

    def model_files(self, model: Model, precisions: Iterable[str] = PRECISIONS) -> list[Path]:
        return [self.generated / name for p in model_precisions(model, precisions)
                for name in model_files(model, p)]

    def files(self, model: Model, precisions: Iterable[str] = PRECISIONS) -> list[Path]:
        """Every file a build of the model compiles or includes."""
        return self.hand_written_files() + self.model_files(model, precisions)

    def header(self, model: Model, precision: str) -> Path:
        return self.generated / model_files(model, precision)[0]

    def source(self, model: Model, precision: str) -> Path:
        return self.generated / model_files(model, precision)[1]

    def params_source(self, model: Model, precision: str) -> Path:
        return self.generated / model_files(model, precision)[2]

    def check(self, model: Model, precisions: Iterable[str] = PRECISIONS) -> None:
        missing = [str(f) for f in self.files(model, precisions) if not f.is_file()]
        if missing:
            raise SourcesMissing("C sources missing: " + ", ".join(missing))


def find_sources(c_dir: str | os.PathLike | None = None) -> Sources:
    """Sources in `c_dir` (default: the repository's c_src/generated). The hand-written
    helpers are taken from `c_dir` itself if there, else from its parent, else from the
    repository's c_src."""
    gen = Path(c_dir) if c_dir is not None else GENERATED
    for cand in (gen, gen.parent, C_SRC):
        if all((cand / name).is_file() for name in HAND_WRITTEN):
            return Sources(gen.resolve(), cand.resolve())
    return Sources(gen.resolve(), C_SRC)


def generate_sources(cfg, models: Sequence[Model], precisions: Sequence[str],
                     folder: Path) -> Sources:
    """Generate the C of `models` for cfg into folder with the code generator's API."""
    from dynogen.codegen import generate

    gen = generate.generate(cfg, tuple(models), tuple(precisions))
    generate.write_files(gen.files, folder)
    return Sources(Path(folder).resolve(), C_SRC)
