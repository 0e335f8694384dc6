"""Output folders written whole or not at all.

`staged_output(target)` yields a fresh temporary folder beside `target`; when the block
completes, the temporary folder replaces `target`; on any error, and on SIGINT/SIGTERM
(`interrupts.Interrupted`, a BaseException), it is removed and `target` is left as it
was, so a failed or interrupted run leaves nothing half-written and no staging folder.

- An existing `target` that cannot be replaced (not a folder, not writable) is refused
  before the block runs, so no work is done for nothing; `check_output` tells the same
  (and whether the parent is writable) before work a command does ahead of its staging.
- The swap is two renames in the same folder (old target aside, staging in, then the
  old one removed), with the signals held meanwhile (`interrupts.deferred`): `target`
  is at every moment either the old folder or the new one.
- The new folder gets the permissions of a folder made with `mkdir` (umask applied),
  not the temporary folder's 0700.
"""
from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path
from typing import Iterator

from . import interrupts


class OutputError(OSError):
    """The output folder cannot be created or replaced."""


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _check_replaceable(target: Path) -> None:
    if target.is_symlink() or (target.exists() and not target.is_dir()):
        raise OutputError(f"{target} exists and is not a folder")
    if target.is_dir() and not os.access(target, os.W_OK | os.X_OK):
        raise OutputError(f"cannot replace {target}: the folder is not writable")


def check_output(target: Path) -> None:
    """Refuse (OutputError) an output folder `staged_output` could not write: for a
    command to call before work that comes ahead of its staging."""
    target = Path(target)
    _check_replaceable(target)
    parent = target.resolve().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"cannot write into {parent}: Permission denied")


@contextlib.contextmanager
def staged_output(target: Path) -> Iterator[Path]:
    target = Path(target)
    parent = target.resolve().parent
    _check_replaceable(target)
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=parent))
    except OSError as exc:
        raise OutputError(f"cannot write into {parent}: {exc.strerror or exc}") from exc
    try:
        yield staging
        with interrupts.deferred():
            _check_replaceable(target)
            os.chmod(staging, 0o777 & ~_umask())
            old = None
            if target.is_dir():
                old = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".old", dir=parent))
                os.rename(target, old / target.name)
            try:
                staging.rename(target)
            except BaseException:
                if old is not None:
                    os.rename(old / target.name, target)
                    old.rmdir()
                raise
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
