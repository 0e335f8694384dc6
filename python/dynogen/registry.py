"""The registry of models: the one place that names them.

Each entry is "module:attribute" of a `dynogen.model.Model`; modules are imported on
first use. Adding a model is one module that defines its `Model` plus one entry here
(or, without touching the project, `register()` from Python, or the environment
variable DYNOGEN_MODELS="package.module:ATTR,other.module:ATTR", read by the CLI).

    >>> from dynogen import registry
    >>> registry.get("snpi-rbf").c_prefix
    'dynogen_ctrl'
"""
from __future__ import annotations

import importlib
import os

from .model import Model, check_unique

#: the default model of every command that takes --model
DEFAULT = "snpi-rbf"

ENTRIES = (
    "dynogen.controller.snpi_rbf:MODEL",
    "dynogen.controller.baselines:PI_MODEL",
    "dynogen.controller.baselines:SMC_MODEL",
    "dynogen.controller.snpi_rbf_ff:MODEL",
    "dynogen.plant.dvrrt:MODEL",
    "dynogen.plant.vcu:MODEL",
    "dynogen.plant.drive_motor:MODEL",
    "dynogen.plant.bench:MODEL",
    "dynogen.controller.supervisor:MODEL",
)

_extra: list[Model] = []
_env_loaded = False


class RegistryError(ValueError):
    """A registry entry cannot be loaded, or two models clash."""


class UnknownModel(KeyError):
    """No registered model has this name."""

    def __str__(self) -> str:
        return str(self.args[0])


def _load(entry: str) -> Model:
    module, _, attr = entry.partition(":")
    if not attr:
        raise RegistryError(f"model entry {entry!r}: expected 'module:attribute'")
    try:
        model = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise RegistryError(f"model entry {entry!r} cannot be loaded: {exc}") from exc
    if not isinstance(model, Model):
        raise RegistryError(f"model entry {entry!r} is a {type(model).__name__}, not a Model")
    return model


def _from_environment() -> None:
    global _env_loaded
    if _env_loaded:
        return
    _env_loaded = True
    for entry in filter(None, (e.strip() for e in os.environ.get("DYNOGEN_MODELS", "").split(","))):
        register(_load(entry))


def register(model: Model) -> Model:
    """Add a model at run time (its name and C prefix must be new)."""
    try:
        check_unique(list(_builtin()) + _extra + [model])
    except ValueError as exc:
        raise RegistryError(str(exc)) from exc
    _extra.append(model)
    return model


def unregister(name: str) -> None:
    """Remove a model added with `register` (built-in entries stay)."""
    _extra[:] = [m for m in _extra if m.name != name]


_builtin_cache: tuple[Model, ...] | None = None


def _builtin() -> tuple[Model, ...]:
    global _builtin_cache
    if _builtin_cache is None:
        _builtin_cache = tuple(_load(e) for e in ENTRIES)
        check_unique(_builtin_cache)
    return _builtin_cache


def models() -> tuple[Model, ...]:
    """Every registered model, built-in entries first, in registration order."""
    _from_environment()
    return _builtin() + tuple(_extra)


def names() -> tuple[str, ...]:
    return tuple(m.name for m in models())


def get(name: str) -> Model:
    for m in models():
        if m.name == name:
            return m
    raise UnknownModel(f"unknown model {name!r}: expected one of {', '.join(names())}")


def select(name: str) -> tuple[Model, ...]:
    """The models a --model argument names: one name, or "all"."""
    return models() if name == "all" else (get(name),)


def speed_controllers() -> tuple[Model, ...]:
    """The models that can run as the dyno speed controller in the scenarios."""
    return tuple(m for m in models() if m.role == "speed-controller")
