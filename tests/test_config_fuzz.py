"""Hypothesis-generated malformed configurations: wrong types and units, NaN, inf, values
out of range, huge or empty arrays, deeply nested values, missing fields, missing tables
and keys (of a complete configuration), duplicated tables and keys, unknown names,
byte-order marks and bytes that are not UTF-8.

Each is refused with a ConfigError that names the key (or, for bytes that cannot be
decoded, the file): through the loader for volume, and through `dynogen.cli.main` for a
sample per command that takes --config, which must exit 2, print no traceback and write
nothing. The number of cases tried is counted per command and printed (`pytest -s`).
"""
import collections
import contextlib
import io
import math
import tempfile
from dataclasses import fields
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dynogen.cli import main
from dynogen.config import ConfigError, default_config_text
from dynogen.config.loader import decode_config_bytes, parse_layered
from dynogen.config.schema import SECTION_TYPES
from dynogen.config.tomlwrite import value_text

ENTRIES = [(s, f.name, f.metadata) for s, cls in SECTION_TYPES.items() for f in fields(cls)]
TRIED = collections.Counter()

#: examples per test (the loader's share is the volume; each CLI sample runs main())
LOADER_EXAMPLES = 600
CLI_EXAMPLES = 25

# TOML texts of values that are no number, whatever the entry
NOT_A_NUMBER = st.sampled_from(['"x"', '""', "true", "false", "1979-05-27", "07:32:00",
                                "1979-05-27T07:32:00Z", "{ a = 1 }", '["a"]', "[true]", "{}"])
FLOATS = st.floats(allow_nan=False, allow_infinity=False)


def _nested(depth: int, inner: str = "1.0") -> str:
    return "[" * depth + inner + "]" * depth


@st.composite
def bad_value(draw, meta):
    """TOML text of a value the entry of `meta` must refuse."""
    kind, lo, hi, lo_open = meta["kind"], meta["lo"], meta["hi"], meta["lo_open"]
    choices = [NOT_A_NUMBER, st.integers(2, 3000).map(_nested) if kind not in ("vector", "matrix")
               else st.integers(3, 3000).map(_nested)]
    if kind in ("real", "int"):
        choices.append(st.just("nan"))
        choices.append(st.lists(FLOATS, max_size=3).map(value_text))        # a list for a scalar
        if math.isfinite(lo):
            below = FLOATS.map(lambda x: lo - 1.0 - abs(x))
            choices.append(below.map(value_text))
            choices.append(st.just("-inf"))
            if lo_open:
                choices.append(st.just(value_text(float(lo)) if kind == "real" else str(int(lo))))
        if math.isfinite(hi):
            choices.append(FLOATS.map(lambda x: hi + 1.0 + abs(x)).map(value_text))
            choices.append(st.just("inf"))
        if kind == "int":
            choices.append(st.floats(0.1, 0.9).map(lambda f: value_text(int(lo) + f)))
            choices.append(st.just("inf"))
    elif kind == "vector":
        bad_item = st.sampled_from(["nan", "inf", "-inf", '"a"', "true", "[1.0]"])
        choices.append(st.just("[]"))
        choices.append(st.just("1.0"))
        choices.append(st.tuples(st.lists(FLOATS.map(value_text), max_size=4), bad_item)
                       .map(lambda t: "[" + ", ".join(t[0] + [t[1]]) + "]"))
        # huge: far more entries than rbf_nodes (at most 64)
        choices.append(st.integers(65, 5_000).map(lambda n: "[" + ", ".join(["1.0"] * n) + "]"))
        if math.isfinite(lo):
            choices.append(st.just(f"[{value_text(float(lo) - 1.0)}]"))
    else:                                   # matrix
        choices.append(st.sampled_from(["[]", "[[]]", "[1.0]", "[[1.0, nan]]", '[["a"]]',
                                        "[[1.0], [inf]]", "1.0"]))
        choices.append(st.integers(4, 2000).map(lambda n: "[" + ", ".join(["[1.0]"] * n) + "]"))
    return draw(st.one_of(choices))


@st.composite
def bad_entry(draw):
    """(section, key, TOML text of a partial configuration with one bad entry)."""
    section, key, meta = draw(st.sampled_from(ENTRIES))
    unit = value_text(meta["unit"])
    how = draw(st.sampled_from(["value", "value", "value", "unit", "fields", "bare"]))
    if how == "value":
        entry = f"{{ value = {draw(bad_value(meta))}, unit = {unit} }}"
    elif how == "unit":
        other = draw(st.text(max_size=12).filter(lambda u: u != meta["unit"]))
        entry = f"{{ value = 1, unit = {value_text(other)} }}"
    elif how == "fields":
        entry = draw(st.sampled_from([
            f"{{ unit = {unit} }}", "{ value = 1 }", "{}",
            f'{{ value = 1, unit = {unit}, source = "a", assumed = "b" }}',
            f"{{ value = 1, unit = {unit}, source = 5 }}",
            f"{{ value = 1, unit = {unit}, reason = \"x\" }}"]))
    else:
        entry = draw(bad_value(meta) | st.just("1.0"))
    return section, key, f"[{section}]\n{key} = {entry}\n"


@st.composite
def bad_structure(draw):
    """(name the message must hold, TOML text) for errors above the entries."""
    section, key, meta = draw(st.sampled_from(ENTRIES))
    good = f"{key} = {{ value = 1, unit = {value_text(meta['unit'])} }}"
    ident = st.from_regex(r"[a-z][a-z0-9_]{0,10}", fullmatch=True)
    how = draw(st.sampled_from(["dup_table", "dup_key", "unknown_section", "unknown_key",
                                "not_table", "dotted"]))
    if how == "dup_table":
        return f"[{section}]", f"[{section}]\n{good}\n[{section}]\n"
    if how == "dup_key":
        return f"{section}.{key}", f"[{section}]\n{good}\n{good}\n"
    if how == "unknown_section":
        name = draw(ident.filter(lambda s: s not in SECTION_TYPES))
        return f"[{name}]", f"[{name}]\n"
    if how == "unknown_key":
        names = {f.name for f in fields(SECTION_TYPES[section])}
        name = draw(ident.filter(lambda k: k not in names))
        return f"{section}.{name}", f"[{section}]\n{name} = {{ value = 1, unit = \"1\" }}\n"
    if how == "not_table":
        value = draw(st.sampled_from(["1", "true", "[1]", '"x"']))
        return f"[{section}]", f"{section} = {value}\n"
    return f"{section}.{key}", f"{section}.{key} = 1.0\n"


@st.composite
def bad_bytes(draw):
    """Bytes of a file that cannot be decoded: a byte-order mark or not UTF-8."""
    raw = f"[controller]\nkp_max = {{ value = 40.0, unit = \"N*m*s/rad\" }}\n".encode()
    how = draw(st.sampled_from(["bom8", "bom16", "invalid"]))
    if how == "bom8":
        return b"\xef\xbb\xbf" + raw
    if how == "bom16":
        return draw(st.sampled_from([b"\xff\xfe", b"\xfe\xff"])) + raw.decode().encode("utf-16-le")
    at = draw(st.integers(0, len(raw)))
    junk = draw(st.sampled_from([b"\xff", b"\xc0\x80", b"\xe9", b"\xed\xa0\x80", b"\x80\x80"]))
    return raw[:at] + junk + raw[at:]


def _named(message: str, name: str) -> bool:
    return name in message or (name.startswith("[") and f"('{name[1:-1]}',)" in message)


SETTINGS = dict(deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                       HealthCheck.function_scoped_fixture])


# ----------------------------------------------------------------------- the loader


@settings(max_examples=LOADER_EXAMPLES, **SETTINGS)
@given(bad_entry())
def test_loader_bad_entries_name_the_key(case):
    section, key, text = case
    TRIED["loader"] += 1
    with pytest.raises(ConfigError) as err:
        parse_layered(text, "fuzz.toml")
    assert _named(str(err.value), f"{section}.{key}"), (text[:300], str(err.value))


@settings(max_examples=LOADER_EXAMPLES // 3, **SETTINGS)
@given(bad_structure())
def test_loader_bad_structure_names_the_key(case):
    name, text = case
    TRIED["loader"] += 1
    with pytest.raises(ConfigError) as err:
        parse_layered(text, "fuzz.toml")
    assert _named(str(err.value), name), (text, str(err.value))


@settings(max_examples=LOADER_EXAMPLES // 3, **SETTINGS)
@given(bad_bytes())
def test_loader_undecodable_bytes_name_the_file(raw):
    TRIED["loader"] += 1
    with pytest.raises(ConfigError) as err:
        decode_config_bytes(raw, "fuzz.toml")
    assert str(err.value).startswith("fuzz.toml: ")
    assert "UTF-8" in str(err.value)


@settings(max_examples=LOADER_EXAMPLES // 3, **SETTINGS)
@given(st.sampled_from(ENTRIES).flatmap(lambda e: st.tuples(st.just(e), bad_value(e[2]))))
def test_loader_bad_set_values_name_the_key(case):
    (section, key, _meta), value = case
    TRIED["loader"] += 1
    with pytest.raises(ConfigError) as err:
        parse_layered(None, "x", [f"{section}.{key}={value}"])
    assert f"{section}.{key}" in str(err.value)


@settings(max_examples=LOADER_EXAMPLES // 6, **SETTINGS)
@given(st.sampled_from(ENTRIES), st.booleans())
def test_complete_configuration_missing_a_table_or_key_names_it(entry, whole_table):
    # a complete configuration (parse_config: the shipped file, campaigns' texts) must
    # give every table and key
    import tomllib
    from dynogen.config import parse_config
    from dynogen.config.tomlwrite import dumps
    section, key, _meta = entry
    data = tomllib.loads(default_config_text())
    if whole_table:
        del data[section]
    else:
        del data[section][key]
    TRIED["loader"] += 1
    with pytest.raises(ConfigError) as err:
        parse_config(dumps(data), "full.toml")
    want = f"missing section [{section}]" if whole_table else f"{section}.{key} is missing"
    assert want in str(err.value), str(err.value)


def test_the_shipped_configuration_passes_the_same_loader():
    # the cases above fail for what they change, not for the base they are layered over
    assert parse_layered(default_config_text(), "bench.toml").source_text == default_config_text()
    assert parse_layered("", "empty.toml").controller.kp_max == 50.0


# ----------------------------------------------------------------------- the commands

COMMANDS = {
    "models": [],
    "simulate": ["--scenario", "dlc", "--no-plots", "--out", "{out}"],
    "codegen": ["--out", "{out}"],
    "verify": ["--quick", "--out", "{out}"],
    "pil": ["--target", "cortex-m4f", "--out", "{out}"],
    "sil": ["--scenario", "dlc", "--no-plots", "--out", "{out}"],
    "fmu": ["--out", "{out}.fmu"],
    "a2l": ["--elf", "{out}.elf", "--out", "{out}.a2l"],
    "faults": ["--out", "{out}"],
    "prove": ["--out", "{out}"],
}


def _commands_with_config() -> list[str]:
    from dynogen.cli import build_parser
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return sorted(name for name, p in sub.choices.items()
                  if any("--config" in a.option_strings for a in p._actions))


@st.composite
def bad_config_file(draw):
    """(bytes of a --config file, --set items, name the message must hold; None: the file)."""
    how = draw(st.sampled_from(["entry", "entry", "structure", "bytes", "set"]))
    if how == "entry":
        s, k, text = draw(bad_entry())
        return text.encode(), [], f"{s}.{k}"
    if how == "structure":
        name, text = draw(bad_structure())
        return text.encode(), [], name
    if how == "bytes":
        return draw(bad_bytes()), [], None
    (s, k, meta) = draw(st.sampled_from(ENTRIES))
    return b"", [f"{s}.{k}={draw(bad_value(meta))}"], f"{s}.{k}"


def _run_command(command: str, case) -> None:
    raw, sets, name = case
    with tempfile.TemporaryDirectory(prefix="dynogen-fuzz-") as tmp:
        tmp = Path(tmp)
        cfg = tmp / "fuzz.toml"
        cfg.write_bytes(raw)
        argv = [command, "--config", str(cfg)] + [f"--set={s}" for s in sets]
        argv += [a.format(out=tmp / "out") for a in COMMANDS[command]]
        err = io.StringIO()
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            status = main(argv)
        text = err.getvalue()
        assert status == 2, (argv, text)
        assert "Traceback" not in text, text
        assert text.startswith("dynogen: configuration error: "), text
        assert _named(text, name) if name else f"{cfg}: " in text, (raw[:200], sets, text)
        assert sorted(p.name for p in tmp.iterdir()) == ["fuzz.toml"]       # nothing written
    TRIED[command] += 1


def test_every_command_with_config_is_fuzzed():
    missing = set(_commands_with_config()) - set(COMMANDS)
    assert not missing, f"give the arguments of {sorted(missing)} in COMMANDS"


@pytest.mark.parametrize("command", _commands_with_config())
def test_every_command_refuses_malformed_configurations(command):
    @settings(max_examples=CLI_EXAMPLES, **SETTINGS)
    @given(bad_config_file())
    def check(case):
        _run_command(command, case)

    check()
    assert TRIED[command] >= CLI_EXAMPLES
    print(f"\nfuzz cases tried: {command} {TRIED[command]} through the CLI; loader so far "
          f"{TRIED['loader']}")
