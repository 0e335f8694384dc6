"""Rendering the A2L and linking it to the image with a2ltool.

Takes: the template context (`dynogen.a2l.describe`) and the ELF image. Gives: the
A2L text with every address, data type and dimension as a2ltool reads them from
the image's DWARF (`a2ltool -e IMAGE -u --update-mode STRICT`: an object the image
lacks, or a type or dimension that differs, is an error, not a silent repair), the
XCP A2ML inserted, and a2ltool's banner lines removed so the same image gives the
same bytes.

`stale_objects` answers whether an A2L still describes an image: a2ltool repairs
stale addresses without a word, so its update of the file is compared with the file.
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import jinja2

TEMPLATES = Path(__file__).with_name("templates")
BANNER = re.compile(r"^/\* a2ltool [^\n]*\*/\n", re.MULTILINE)


class A2lToolError(RuntimeError):
    """a2ltool is missing or rejected the description."""


def a2ltool() -> str:
    """The a2ltool program: next to this Python's executable (the venv), else on PATH."""
    here = Path(sys.executable).with_name("a2ltool")
    if here.is_file():
        return str(here)
    found = shutil.which("a2ltool")
    if found is None:
        raise A2lToolError("a2ltool not found: pip install a2ltool==3.4.2 (the `tools` extra "
                           "of pyproject.toml)")
    return found


def render(context: dict) -> str:
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(TEMPLATES)),
                             undefined=jinja2.StrictUndefined, trim_blocks=True,
                             lstrip_blocks=True, keep_trailing_newline=True)
    return env.get_template("a2l.j2").render(**context)


def strip_banner(text: str) -> str:
    return BANNER.sub("", text)


def run_a2ltool(args: list[str], timeout: float = 120.0) -> subprocess.CompletedProcess:
    return subprocess.run([a2ltool(), *args], capture_output=True, text=True, timeout=timeout)


def update(a2l_text: str, elf: Path, insert_a2ml: bool = True) -> str:
    """a2ltool's STRICT update of the text against the image (banners stripped)."""
    with tempfile.TemporaryDirectory(prefix="dynogen-a2l-") as tmp:
        src, dst = Path(tmp) / "in.a2l", Path(tmp) / "out.a2l"
        src.write_text(a2l_text, encoding="utf-8")
        args = [str(src), "-e", str(elf), "-u", "--update-mode", "STRICT", "-o", str(dst)]
        if insert_a2ml:
            args.insert(1, "--insert-a2ml")
        r = run_a2ltool(args)
        if r.returncode != 0 or not dst.is_file():
            raise A2lToolError(f"a2ltool update against {elf} failed (exit {r.returncode}): "
                               + (r.stderr or r.stdout).strip())
        return strip_banner(dst.read_text(encoding="utf-8"))


def link(context: dict, elf: Path) -> str:
    """The A2L text of the context, linked to the image."""
    return update(render(context), Path(elf))


def stale_objects(a2l_text: str, elf: Path) -> list[str]:
    """The lines of the A2L that a2ltool's update against `elf` changes (empty: the A2L
    describes the image)."""
    import difflib
    fresh = update(a2l_text, Path(elf), insert_a2ml=False)
    old, new = strip_banner(a2l_text).splitlines(), fresh.splitlines()
    return [line for line in difflib.unified_diff(old, new, lineterm="", n=0)
            if line[:1] in "+-" and not line.startswith(("+++", "---"))]
