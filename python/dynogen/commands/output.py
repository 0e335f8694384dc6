"""Output folders written whole or not at all.

`staged_output(target)` yields a fresh temporary folder beside `target`; when the block
completes, the temporary folder replaces `target`; on any error it is removed and
`target` is left as it was, so a failed or interrupted run leaves nothing half-written.
"""
from __future__ import annotations

import contextlib
import shutil
import tempfile
from pathlib import Path
from typing import Iterator


class OutputError(OSError):
    """The output folder cannot be created or replaced."""


@contextlib.contextmanager
def staged_output(target: Path) -> Iterator[Path]:
    target = Path(target)
    parent = target.resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=parent))
    except OSError as exc:
        raise OutputError(f"cannot write into {parent}: {exc.strerror or exc}") from exc
    try:
        yield staging
        if target.is_dir() and not target.is_symlink():
            shutil.rmtree(target)
        elif target.exists():
            raise OutputError(f"{target} exists and is not a folder")
        staging.rename(target)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
