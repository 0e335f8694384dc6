"""The symbol table of a firmware image (ELF32, little-endian): names, values, sizes.

Takes: the path of an ELF file. Gives: `Symbol` entries of its SHT_SYMTAB section.
Only what `dynogen.a2l.image` needs to recognise an image (which model, which
precision, which records): the addresses, types and layouts of the objects come
from a2ltool's reading of the DWARF, never from here.
"""
from __future__ import annotations

import struct
from pathlib import Path
from typing import NamedTuple

SHT_SYMTAB = 2
STT_OBJECT = 1
STT_FUNC = 2


class ElfError(ValueError):
    """The file is not a 32-bit little-endian ELF image with a symbol table."""


class Symbol(NamedTuple):
    name: str
    value: int
    size: int
    kind: int        # STT_OBJECT, STT_FUNC, ...


def read_symbols(path: str | Path) -> list[Symbol]:
    data = Path(path).read_bytes()
    if data[:4] != b"\x7fELF":
        raise ElfError(f"{path}: not an ELF file")
    if data[4] != 1 or data[5] != 1:
        raise ElfError(f"{path}: not a 32-bit little-endian ELF file (a Cortex-M image)")
    shoff, = struct.unpack_from("<I", data, 0x20)
    shentsize, shnum = struct.unpack_from("<HH", data, 0x2E)
    sections = [struct.unpack_from("<10I", data, shoff + i * shentsize) for i in range(shnum)]
    symtabs = [s for s in sections if s[1] == SHT_SYMTAB]
    if not symtabs:
        raise ElfError(f"{path}: no symbol table (stripped image)")
    _, _, _, _, offset, size, link, _, _, entsize = symtabs[0]
    strtab = sections[link]
    str_off, str_size = strtab[4], strtab[5]
    names = data[str_off:str_off + str_size]
    out = []
    for pos in range(offset, offset + size, entsize):
        name_off, value, sym_size, info, _, _ = struct.unpack_from("<IIIBBH", data, pos)
        end = names.index(b"\0", name_off)
        out.append(Symbol(names[name_off:end].decode("ascii", "replace"), value, sym_size,
                          info & 0xF))
    return out
