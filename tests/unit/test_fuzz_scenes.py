"""Fuzzed scenes (issue 17 item 3): the shipped scenes, mutated, through the real ``tidemmps check``.

Each case takes one of ``scenes/*.toml``, applies one to four random mutations to its tables (values of the wrong
type, out of range, non-finite, huge and tiny numbers; missing and extra keys; unicode names and keys; duplicated,
dropped, shifted and overlapping entries; inverted boxes; now and then a broken TOML text) and zero to three random
``--set`` strings (known and invented paths, ``probe[3].x``-style indexes in and out of range, deep paths, missing
``=``, unicode and control characters, values of every TOML type), writes the file and calls
``tidemmps.cli.main(["check", FILE, "--set=...", ...])`` in-process. Exactly two outcomes are accepted:

- exit 0: the scene is valid, and ``check`` built its particle set and ran the physics checks (what ``run`` builds
  on the host before it compiles anything): a valid run start;
- exit 2 with exactly one line on stderr, ``tidemmps: FILE: KEY: message``, KEY a key path (or, for a file that is
  not TOML at all, ``tidemmps: FILE: malformed TOML: ... (at line L, column C)``).

Anything else escaping ``main`` (a traceback) fails the test with hypothesis's smallest example. The oracle tests
apply one mutation that makes the scene certainly impossible (NaN anywhere, a negative density, an inverted box,
a block outside the domain, a fluid region without a particle, a probe on a missing block, duplicate names, ...)
and require exit 2 naming that key. A few accepted fuzzed scenes are run for one step in a subprocess.

The size limits of ``tidemmps.scene.limits`` are lowered during the fuzz (``FUZZ_LIMITS``) so that no case builds
more than a few hundred thousand lattice sites: ``check`` costs about 4 µs per site, and a mutated spacing or domain
that the real limits admit (up to 5e7 sites, minutes) would make one case take minutes. The real limits are tested
at their own values in ``test_limits_refuse_at_their_real_values``.

Fast suite: 400 fuzz cases + 300 oracle cases + 2 run starts; slow suite (``-m slow``): 1500 + 600 + 3.
"""

from __future__ import annotations

import contextlib
import copy
import datetime
import io
import json
import math
import os
import re
import subprocess
import sys
import tomllib
import warnings
from collections import Counter
from pathlib import Path
from typing import Literal, get_args, get_origin
from unittest import mock

import pytest
import tomli_w
from hypothesis import HealthCheck, assume, event, given, note, settings
from hypothesis import strategies as st

from tidemmps import cli
from tidemmps.errors import printable
from tidemmps.scene import limits
from tidemmps.scene.base import inline_toml, table_model
from tidemmps.scene.schema import LIST_VARIANTS, Scene

REPOSITORY = Path(__file__).resolve().parents[2]
SCENE_FILES = {path.stem: path for path in sorted((REPOSITORY / "scenes").glob("*.toml"))}
BASES = {name: tomllib.loads(path.read_text(encoding="utf-8")) for name, path in SCENE_FILES.items()}
NAMES = sorted(BASES)

# The size limits during the fuzz: every case stays below ~0.2 s (see the module docstring).
FUZZ_LIMITS = {"MAX_LATTICE_SITES": 3e5, "MAX_BLOCK_PARTICLES": 2e4, "MAX_BLOCKS": 200, "MAX_SUPPORT_DISCS": 2e4,
               "MAX_WAVE_CELLS": 2e4}

FAST_CASES, SLOW_CASES = 400, 1500
FAST_ORACLE_CASES, SLOW_ORACLE_CASES = 300, 600
FAST_RUNS, SLOW_RUNS = 2, 3


def fuzz_settings(cases: int) -> settings:
    return settings(max_examples=cases, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                           HealthCheck.filter_too_much])


# ---------------------------------------------------------------------------------------------------- the outcome

TALLY: Counter = Counter()  # outcomes of every case of this session, printed by the tally test (pytest -s)
# A key as the loader names it: bare or quoted TOML keys joined by dots, with [N] indexes: probe[2].x, mps."a.b".
_SEGMENT = r'([A-Za-z0-9_-]+|"([^"\\]|\\.)*")(\[[0-9]+\])*'
KEY_PATH = re.compile(rf"{_SEGMENT}(\.{_SEGMENT})*")
FILE_LEVEL = ("malformed TOML: ", "cannot read file")


@contextlib.contextmanager
def fuzz_limits():
    with contextlib.ExitStack() as stack:
        for name, value in FUZZ_LIMITS.items():
            stack.enter_context(mock.patch.object(limits, name, value))
        yield


def run_check(path: Path, overrides: list[str]) -> tuple[int, str, str]:
    """``tidemmps check PATH --set=O ...`` in-process: (exit status, stdout, stderr). stdout encodes strictly as
    UTF-8 and stderr with backslash escapes, as a real terminal's streams do."""
    out_bytes, err_bytes = io.BytesIO(), io.BytesIO()
    out = io.TextIOWrapper(out_bytes, encoding="utf-8", errors="strict", newline="")
    err = io.TextIOWrapper(err_bytes, encoding="utf-8", errors="backslashreplace", newline="")
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        status = cli.main(["check", str(path), *(f"--set={override}" for override in overrides)])
    out.flush()
    err.flush()
    # A warning would print lines of its own on stderr, and a RuntimeWarning (overflow, invalid value) means the
    # numbers of an accepted scene went to inf or NaN: neither may happen.
    shown = [f"{c.category.__name__}: {c.message} ({c.filename}:{c.lineno})" for c in w
             if not issubclass(c.category, (DeprecationWarning, PendingDeprecationWarning, ImportWarning))]
    assert not shown, f"exit {status} with warnings: {shown}"
    return status, out_bytes.getvalue().decode("utf-8"), err_bytes.getvalue().decode("utf-8")


def judge(status: int, stdout: str, stderr: str, path: Path, overrides: list[str]) -> tuple[str, str]:
    """Assert the outcome is a valid scene or one keyed line; ("valid", "") or ("refused", KEY)."""
    if status == 0:
        assert stdout.startswith("scene ") and ": valid\n" in stdout, stdout
        assert "particles:" in stdout or "blocks:" in stdout or "waves (Boussinesq)" in stdout, stdout
        return "valid", ""
    assert status == 2, f"exit status {status}: {stderr}"
    assert stderr.endswith("\n") and stderr.count("\n") == 1, f"not one line: {stderr!r}"
    line = stderr[:-1]
    assert len(line.splitlines()) == 1 and "\r" not in line, f"not one line: {stderr!r}"
    prefix = f"tidemmps: {path}: "
    assert line.startswith(prefix), line
    rest = line[len(prefix):]
    if rest.startswith(FILE_LEVEL):
        assert re.search(r"\(at (line \d+, column \d+|end of document)\)$", rest) or "cannot read" in rest, line
        return "refused", "(file)"
    key, separator, message = rest.partition(": ")
    assert separator and key and message.strip(), f"no key or no message: {line}"
    named = KEY_PATH.fullmatch(key) or any(key in override for override in map(printable, overrides))
    assert named, f"{key!r} is not a key path: {line}"
    return "refused", key


def check_case(path: Path, text: str, overrides: list[str]) -> tuple[str, str]:
    path.write_text(text, encoding="utf-8")
    with fuzz_limits():
        status, stdout, stderr = run_check(path, overrides)
    outcome, key = judge(status, stdout, stderr, path, overrides)
    TALLY[outcome] += 1
    event(f"outcome: {outcome}")
    if key:
        event(f"refused on: {re.split(r'[.[]', key)[0]}")
    return outcome, key


# ------------------------------------------------------------------------------------------ paths in a scene dict

def leaves(node, path=()):
    """(path, value) of every scalar, and of every array of scalars and its items, under ``node``."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from leaves(value, (*path, key))
    elif isinstance(node, list):
        if node and all(isinstance(item, dict) for item in node):
            for index, item in enumerate(node):
                yield from leaves(item, (*path, index))
        else:
            yield path, node
            for index, item in enumerate(node):
                yield from leaves(item, (*path, index))
    else:
        yield path, node


def tables(node, path=()):
    """Paths of every table (the top level, [tables], entries of [[arrays]])."""
    if isinstance(node, dict):
        yield path
        for key, value in node.items():
            if isinstance(value, dict):
                yield from tables(value, (*path, key))
            elif isinstance(value, list) and value and all(isinstance(item, dict) for item in value):
                for index, item in enumerate(value):
                    yield from tables(item, (*path, key, index))


def arrays_of_tables(scene):
    return [key for key, value in scene.items() if isinstance(value, list) and value
            and all(isinstance(item, dict) for item in value)]


def get(node, path):
    for token in path:
        node = node[token]
    return node


def put(node, path, value):
    get(node, path[:-1])[path[-1]] = value


def remove(node, path):
    parent = get(node, path[:-1])
    del parent[path[-1]]


def key_text(path) -> str:
    """``("probe", 2, "x")`` -> ``probe[2].x``."""
    text = ""
    for token in path:
        text += f"[{token}]" if isinstance(token, int) else (f".{token}" if text else token)
    return text


def is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


KNOWN_KEYS = sorted({str(path[-1]) for scene in BASES.values() for path, _ in leaves(scene)
                     if path and isinstance(path[-1], str)} | {"kind", "name", "points", "fill", "supports"})
KNOWN_TABLES = sorted({key for scene in BASES.values() for key in scene} | {
    "fluid", "wall", "probe", "block", "block_row", "support", "mound", "drain", "wave_maker", "boussinesq",
    "interface", "coupling", "dem", "output", "physics", "time", "mps", "domain"})
KINDS = {key: sorted(variants) for key, variants in LIST_VARIANTS.items()}  # [[fluid]] kind = "box", ...

# ------------------------------------------------------------------------------------------------- the strategies

TINY_AND_HUGE = [0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1e-300, 9.9e-31, 1e-30, 1e-12, 1e-9, 1e-6,
                 1e6, 1e9, -1e9, 1.0000001e9, 1e12, 1e30, 1e150, 1e300, 1.7976931348623157e308,
                 -1.7976931348623157e308, math.nan, math.inf, -math.inf]
INTS = [0, -1, 1, 2, 3, 7, 1000, 10**6, 2**31 - 1, 2**31, 2**53 + 1, 2**63 - 1, -(2**63)]
unicode_text = st.text(st.characters(codec="utf-8", exclude_categories=["Cs"]), max_size=12)
name_text = st.one_of(
    st.sampled_from(["", "a", "b-1", "x_y", "ünïcödé", "名前", "🌊", "a b", "a.b", "a[0]", "-", "0", "name", "front",
                     "block", "toe", "slope_0_0", "p1", "H5_1", "a\nb", "\t", "\u2028", "\u202e", "x" * 300]),
    unicode_text)


def numbers_near(value) -> st.SearchStrategy:
    """Numbers a mutation of ``value`` may give: its sign flipped, scaled by powers of ten, nudged, zero, tiny, huge,
    non-finite, an int for a float and a float for an int."""
    base = float(value) if is_number(value) else 1.0
    scaled = st.integers(-12, 12).map(lambda k: base * 10.0**k)
    options = [st.sampled_from(TINY_AND_HUGE), st.sampled_from(INTS), scaled,
               st.just(-base), st.just(base * (1 + 1e-12)), st.just(base * 0.5), st.just(base * 2),
               st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**6, 10**6)]
    if isinstance(value, int) and not isinstance(value, bool):
        options += [st.just(float(value)), st.just(value + 0.5)]
    elif isinstance(value, float) and value.is_integer() and abs(value) < 2**53:
        options.append(st.just(int(value)))
    return st.one_of(options)


toml_scalars = st.one_of(
    st.booleans(), st.sampled_from(INTS), st.sampled_from(TINY_AND_HUGE), unicode_text,
    st.sampled_from(["box", "polygon", "polyline", "rectangle", "regular", "cg", "jacobi", "nan", "1.0", "true"]),
    st.just(datetime.datetime(1979, 5, 27, 7, 32)), st.just(datetime.date(2026, 1, 1)), st.just(datetime.time(7, 32)))


def toml_values(depth: int = 2) -> st.SearchStrategy:
    """Any TOML value: scalars, arrays (mixed too), inline tables."""
    if depth == 0:
        return toml_scalars
    inner = toml_values(depth - 1)
    return st.one_of(
        toml_scalars,
        st.lists(inner, max_size=4),
        st.lists(st.lists(st.sampled_from(TINY_AND_HUGE[:12] + [0.5, 1.0, 2.0]), min_size=0, max_size=3), max_size=4),
        st.dictionaries(st.sampled_from(KNOWN_KEYS) | unicode_text, inner, max_size=3))


def draw_leaf(data, scene, numeric: bool = False):
    found = [(path, value) for path, value in leaves(scene) if path and (not numeric or is_number(value))]
    assume(found)
    return data.draw(st.sampled_from(found))


def mutate_value(data, scene):
    path, value = draw_leaf(data, scene, numeric=data.draw(st.booleans()))
    if is_number(value):
        new = data.draw(st.one_of(numbers_near(value), toml_values(1)) if data.draw(st.integers(0, 4)) == 0
                        else numbers_near(value))
    elif isinstance(value, str):
        new = data.draw(st.one_of(name_text, toml_values(1)))
    else:
        new = data.draw(toml_values())
    put(scene, path, new)
    return f"value {key_text(path)}"


def mutate_delete(data, scene):
    paths = [path for path, _ in leaves(scene) if path] + [path for path in tables(scene) if path]
    assume(paths)
    path = data.draw(st.sampled_from(paths))
    with contextlib.suppress(KeyError, IndexError, TypeError):
        remove(scene, path)
    return f"delete {key_text(path)}"


def mutate_extra_key(data, scene):
    table = data.draw(st.sampled_from(list(tables(scene))))
    key = data.draw(st.one_of(st.sampled_from(KNOWN_KEYS + KNOWN_TABLES), name_text.filter(bool)))
    get(scene, table)[key] = data.draw(toml_values())
    return f"extra {key_text((*table, key))}"


def mutate_array(data, scene):
    names = arrays_of_tables(scene)
    if not names or data.draw(st.integers(0, 5)) == 0:
        # a new entry, from another scene's array or from scratch
        key = data.draw(st.sampled_from(sorted(KINDS) + ["block_row", "support", "mound", "drain"]))
        donors = [entry for base in BASES.values() for entry in base.get(key, [])]
        if donors and data.draw(st.booleans()):
            entry = copy.deepcopy(data.draw(st.sampled_from(donors)))
        else:
            entry = {"kind": data.draw(st.sampled_from(KINDS.get(key, ["polygon", "polyline"])))}
            for _ in range(data.draw(st.integers(0, 5))):
                entry[data.draw(st.sampled_from(KNOWN_KEYS))] = data.draw(toml_values(1))
        scene.setdefault(key, [])
        if isinstance(scene[key], list):
            scene[key].append(entry)
        return f"new {key}"
    key = data.draw(st.sampled_from(names))
    entries = scene[key]
    index = data.draw(st.integers(0, len(entries) - 1))
    action = data.draw(st.sampled_from(["duplicate", "duplicate_shifted", "drop", "clear", "kind", "swap"]))
    if action == "duplicate":
        entries.append(copy.deepcopy(entries[index]))
    elif action == "duplicate_shifted":
        entry = copy.deepcopy(entries[index])
        shift = data.draw(st.sampled_from([1e-9, 1e-3, 0.005, 0.01, 0.05, 0.5, -0.01]))
        for path, value in list(leaves(entry)):
            if path and is_number(value) and path[-1] not in ("density", "porosity", "layers", "count"):
                put(entry, path, value + shift)
        if "name" in entry and data.draw(st.booleans()):
            entry["name"] = f"{entry['name']}_copy"
        entries.append(entry)
    elif action == "drop":
        del entries[index]
    elif action == "clear":
        entries.clear()
    elif action == "kind":
        entries[index]["kind"] = data.draw(st.sampled_from(KINDS.get(key, ["polygon"]) + ["", "ünknown", "BOX"]))
    else:
        other = data.draw(st.integers(0, len(entries) - 1))
        entries[index], entries[other] = entries[other], entries[index]
    return f"{action} {key}[{index}]"


def mutate_bounds(data, scene):
    boxes = [path for path in tables(scene) if "x_min" in get(scene, path) or "z_min" in get(scene, path)]
    boxes += [("domain",)] if "domain" not in scene else []
    path = data.draw(st.sampled_from(boxes))
    table = get(scene, path) if path != ("domain",) or "domain" in scene else scene.setdefault("domain", {})
    axis = data.draw(st.sampled_from(["x", "z"]))
    low, high = table.get(f"{axis}_min", 0.0), table.get(f"{axis}_max", 1.0)
    how = data.draw(st.sampled_from(["swap", "equal", "nudge"]))
    if how == "swap":
        table[f"{axis}_min"], table[f"{axis}_max"] = high, low
    elif how == "equal":
        table[f"{axis}_max"] = low
    elif is_number(low) and is_number(high):
        table[f"{axis}_max"] = low + (high - low) * data.draw(st.sampled_from([1e-15, 1e-9, 1e-3, 0.5, 1.5, 1e3]))
    return f"bounds {key_text(path)}.{axis}"


def mutate_overlap(data, scene):
    """Put one thing where another is: a block on a block, a probe or fluid in a wall, a drain on the water."""
    def points_of(entry):
        if isinstance(entry, dict):
            if "center" in entry:
                return [entry["center"]]
            box = [entry.get(k) for k in ("x_min", "x_max", "z_min", "z_max")]
            if all(map(is_number, box)):
                return [[0.5 * (box[0] + box[1]), 0.5 * (box[2] + box[3])]]
            if isinstance(entry.get("points"), list):
                return entry["points"]
            if "start" in entry:
                return [entry["start"]]
        return []

    targets = [entry for key in ("wall", "block", "block_row", "fluid", "mound", "support", "drain")
               if isinstance(scene.get(key), list) for entry in scene[key]]
    movers = [(key, index) for key in ("block", "probe", "fluid", "drain", "block_row")
              if isinstance(scene.get(key), list) for index in range(len(scene[key]))]
    assume(targets and movers)
    target = data.draw(st.sampled_from(targets))
    spots = [p for p in points_of(target) if isinstance(p, list) and len(p) == 2 and all(map(is_number, p))]
    assume(spots)
    x, z = data.draw(st.sampled_from(spots))
    key, index = data.draw(st.sampled_from(movers))
    entry = scene[key][index]
    if not isinstance(entry, dict):
        return "overlap (none)"
    if "center" in entry:
        entry["center"] = [x, z]
    elif "start" in entry and "end" in entry:
        entry["start"], entry["end"] = [x, z], [x + 0.3, z]
    elif "x_min" in entry and is_number(entry.get("x_min")) and is_number(entry.get("x_max")):
        half = 0.5 * (entry["x_max"] - entry["x_min"])
        entry["x_min"], entry["x_max"] = x - half, x + half
    elif "x" in entry:
        entry["x"], entry["z"] = x, z
    elif isinstance(entry.get("points"), list):
        entry["points"] = [[x, z], [x + 0.05, z], [x + 0.05, z + 0.05], [x, z + 0.05]]
    return f"overlap {key}[{index}]"


def mutate_scale(data, scene):
    """Every number of one table times a factor (a scene drawn in mm, or in km)."""
    table = data.draw(st.sampled_from([path for path in tables(scene) if path] or [()]))
    factor = data.draw(st.sampled_from([1e-300, 1e-6, 1e-3, 0.1, 10.0, 1e3, 1e6, 1e300, -1.0]))
    for path, value in list(leaves(get(scene, table))):
        if path and is_number(value) and not isinstance(value, int):
            put(get(scene, table), path, value * factor)
    return f"scale {key_text(table)} x{factor:g}"


def mutate_name(data, scene):
    named = [path for path in tables(scene) if "name" in get(scene, path)]
    assume(named)
    path = data.draw(st.sampled_from(named))
    others = [get(scene, p)["name"] for p in named if isinstance(get(scene, p)["name"], str)]
    get(scene, path)["name"] = data.draw(st.one_of(name_text, st.sampled_from(others)))
    return f"name {key_text(path)}"


MUTATIONS = [mutate_value, mutate_value, mutate_delete, mutate_extra_key, mutate_array, mutate_array, mutate_bounds,
             mutate_overlap, mutate_scale, mutate_name]
NUDGES = [0.0, 0.5, 0.9, 0.99, 1.01, 1.1, 1.5, 2.0, 3.0, 10.0]


def mutate_nudge(data, scene):
    """A number nudged within a factor of a few, or zero: scenes that stay plausible and reach the deeper checks."""
    path, value = draw_leaf(data, scene, numeric=True)
    factor = data.draw(st.sampled_from(NUDGES))
    put(scene, path, int(value * factor) if isinstance(value, int) else value * factor)
    return f"nudge {key_text(path)} x{factor:g}"


def schema_choices() -> dict[str, list]:
    """``table.key`` -> plausible values of every scalar key of the scene's tables: each choice of a ``Literal``,
    both booleans, the default nudged."""
    choices = {}
    for table, field in Scene.model_fields.items():
        model = table_model(field.annotation)
        for key, entry in (model.model_fields.items() if model is not None else ()):
            default = entry.default
            if get_origin(entry.annotation) is Literal:
                choices[f"{table}.{key}"] = list(get_args(entry.annotation))
            elif isinstance(default, bool):
                choices[f"{table}.{key}"] = [True, False]
            elif is_number(default):
                nudged = [default * factor for factor in NUDGES] + [default + 1, 1.0, 0.1, 1e-3]
                choices[f"{table}.{key}"] = [int(v) for v in nudged] if isinstance(default, int) else nudged
    return choices


SCHEMA_CHOICES = schema_choices()


def gentle_override(data) -> str:
    key = data.draw(st.sampled_from(sorted(SCHEMA_CHOICES)))
    return f"{key}={inline_toml(data.draw(st.sampled_from(SCHEMA_CHOICES[key])))}"


def scene_text(data, scene: dict) -> str:
    """The mutated scene as TOML, now and then broken as text (a cut, a stray character, a duplicated line)."""
    text = tomli_w.dumps(scene)
    if data.draw(st.integers(0, 14)) == 0:
        where = data.draw(st.integers(0, len(text)))
        how = data.draw(st.sampled_from(["cut", "insert", "repeat_line"]))
        if how == "cut":
            text = text[:where] + text[where + data.draw(st.integers(1, 40)):]
        elif how == "insert":
            text = text[:where] + data.draw(st.sampled_from(["=", "[", "]", '"', "\n[[", "\x00", "ä", "#", "{"])) \
                + text[where:]
        else:
            lines = text.splitlines(keepends=True)
            line = data.draw(st.integers(0, max(0, len(lines) - 1)))
            text = "".join(lines[: line + 1] + lines[line:])
    return text


def value_text(data, old=None) -> str:
    """The text after ``=`` of a ``--set``: a TOML literal (any type), a bare word, nothing, or junk."""
    choice = data.draw(st.integers(0, 5))
    if choice <= 1:
        value = data.draw(numbers_near(old) if is_number(old) else toml_values())
        return inline_toml(value)
    if choice == 2:
        return data.draw(st.sampled_from(["", " ", "abc", "true", "True", "nan", "-inf", "1e999", "0x10", "1_000",
                                          "[1, 2", "{a = 1}", "[[1, 2], [3, 4]]", '"unterminated', "1979-05-27",
                                          "07:32:00", "[]", "1 2", "=", "a=b", "[0.1, nan]", "'single'",
                                          '"""multi\nline"""']))
    return data.draw(unicode_text)


def override_strings(data, scene: dict) -> list[str]:
    overrides = []
    for _ in range(data.draw(st.integers(0, 3))):
        kind = data.draw(st.sampled_from(["existing", "existing", "extreme", "known", "grammar", "junk"]))
        if kind == "existing":
            path, value = draw_leaf(data, scene) if list(leaves(scene)) else (("time", "stop"), 1.0)
            key = key_text(path)
            if data.draw(st.booleans()):
                key = ".".join(str(token) for token in path)  # probe.1.x, as the loader also reads
            overrides.append(f"{key}={value_text(data, value)}")
        elif kind == "extreme":
            key = data.draw(st.sampled_from(sorted(SCHEMA_CHOICES)))
            overrides.append(f"{key}={inline_toml(data.draw(st.sampled_from(TINY_AND_HUGE + INTS)))}")
        elif kind == "known":
            table = data.draw(st.sampled_from(KNOWN_TABLES))
            index = data.draw(st.sampled_from(["", "[0]", "[1]", "[3]", "[99]", "[-1]", "[x]", "[]",
                                               "[99999999999999999999]"]))
            overrides.append(f"{table}{index}.{data.draw(st.sampled_from(KNOWN_KEYS))}={value_text(data)}")
        elif kind == "grammar":
            segments = data.draw(st.lists(st.one_of(
                st.sampled_from(KNOWN_TABLES + KNOWN_KEYS), name_text,
                st.integers(0, 12).map(lambda i: f"[{i}]"), st.sampled_from(["[²]", "[١]", "²", "0", "[0][0]"])),
                min_size=1, max_size=8))
            key = ""
            for segment in segments:
                key += segment if segment.startswith("[") or not key else f".{segment}"
            separator = data.draw(st.sampled_from(["=", "=", "=", "", " = ", "=="]))
            overrides.append(f"{key}{separator}{value_text(data) if separator else ''}")
        else:
            overrides.append(data.draw(unicode_text))
    return overrides


FILE_NAMES = ["scene.toml", "scène ünïcödé.toml", "波.toml", "a b.toml"]


def draw_case(data, directory: Path) -> tuple[str, Path, str, list[str], list[str]]:
    """(base scene, file, text, overrides, what was done) of one fuzz case."""
    name = data.draw(st.sampled_from(NAMES))
    scene = copy.deepcopy(BASES[name])
    if data.draw(st.booleans()):  # gentle: plausible numbers and choices, most of them valid scenes
        done = [mutate_nudge(data, scene) for _ in range(data.draw(st.integers(0, 2)))]
        text = tomli_w.dumps(scene)
        overrides = [gentle_override(data) for _ in range(data.draw(st.integers(0 if done else 1, 3)))]
    else:  # wild
        done = [data.draw(st.sampled_from(MUTATIONS))(data, scene) for _ in range(data.draw(st.integers(1, 4)))]
        text = scene_text(data, scene)
        overrides = override_strings(data, scene)
    path = directory / data.draw(st.sampled_from(FILE_NAMES))
    return name, path, text, overrides, done


# -------------------------------------------------------------------------------------------- the property tests

@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def fuzz(data, directory: Path) -> None:
    name, path, text, overrides, done = draw_case(data, directory)
    event(f"scene: {name}")
    note(f"scene {name}: {done}; --set {overrides}")
    check_case(path, text, overrides)


@fuzz_settings(FAST_CASES)
@given(data=st.data())
def test_fuzzed_scenes_are_valid_or_one_line_naming_the_key(data, fuzz_dir):
    fuzz(data, fuzz_dir)


@pytest.mark.slow
@fuzz_settings(SLOW_CASES)
@given(data=st.data())
def test_fuzzed_scenes_are_valid_or_one_line_naming_the_key_slow(data, fuzz_dir):
    fuzz(data, fuzz_dir)


# ------------------------------------------------------------------------------ the certainly impossible mutations

def domain_of(scene):
    d = scene.get("domain", {})
    return d.get("x_min", 0.0), d.get("x_max", 1.0), d.get("z_min", 0.0), d.get("z_max", 1.0)


def spacing_of(scene) -> float:
    return scene.get("mps", {}).get("particle_spacing", 0.01)


def impossible_non_finite(data, scene):
    path, _ = draw_leaf(data, scene, numeric=True)
    return path, data.draw(st.sampled_from([math.nan, math.inf, -math.inf])), {key_text(path)}


# Where a huge or tiny number is refused on another key than its own: a checked ratio names the key it divides by.
MAGNITUDE_ALSO = {"time.stop": {"time.dt"}, "boussinesq.sponge_left": {"boussinesq.sponge_right"},
                  "boussinesq.x_max": {"boussinesq.cell_size", "boussinesq.sponge_right"},
                  "boussinesq.x_min": {"boussinesq.cell_size", "boussinesq.sponge_right"}}


def impossible_magnitude(data, scene):
    """A number beyond +-1e9, or closer to 0 than 1e-30 but not 0, anywhere but [output] (no SI value of a scene is
    that large or that small; ``limits.MAX_MAGNITUDE``, ``limits.MIN_MAGNITUDE``)."""
    found = [(path, value) for path, value in leaves(scene) if path and path[0] != "output" and is_number(value)]
    assume(found)
    path, value = data.draw(st.sampled_from(found))
    huge = data.draw(st.sampled_from([1e10, 1e15, 1e154, 1e300, 1.7976931348623157e308, 1e-31, 1e-100, 1e-300]))
    huge *= data.draw(st.sampled_from([1.0, -1.0]))
    keys = {key_text(path[:depth]) for depth in range(min(2, len(path)), len(path) + 1)}  # the key, or its entry
    keys |= MAGNITUDE_ALSO.get(key_text(path), set())
    if isinstance(path[-1], str) and path[-1].endswith("_min") and huge > 0:  # then the *_max below it is refused
        keys.add(key_text((*path[:-1], path[-1].replace("_min", "_max"))))
    return path, huge, keys


# Keys that must be positive (or non-negative), each with impossible values: table path, key, values.
SIGNED = [
    (("physics",), "density", [0.0, -1000.0, -1e-300]), (("physics",), "viscosity", [-1e-6, -1.0]),
    (("physics",), "gravity", [-9.81, -1e-12]), (("time",), "dt", [0.0, -1e-3]), (("time",), "stop", [0.0, -1.0]),
    (("mps",), "particle_spacing", [0.0, -0.01]), (("dem",), "particle_spacing", [-0.01]),
    (("time",), "courant", [0.0, -0.2, 1.5]), (("mps",), "surface_threshold", [0.0, 1.0, -0.5]),
    (("boussinesq",), "cell_size", [0.0, -0.05]), (("boussinesq",), "depth", [0.0, -0.5]),
    (("block", "*"), "density", [0.0, -2300.0]), (("block", "*"), "width", [0.0, -0.08]),
    (("block", "*"), "height", [0.0, -0.04]), (("block_row", "*"), "width", [0.0, -0.08]),
    (("mound", "*"), "porosity", [0.0, 1.0, -0.4, 1.4]), (("wave_maker", "*"), "period", [0.0, -1.9]),
    (("wave_maker", "*"), "height", [0.0, -0.1]), (("coupling",), "block_porosity", [0.0, 1.0]),
]


def impossible_sign(data, scene):
    options = []
    for table, key, values in SIGNED:
        if table[-1] == "*":
            entries = scene.get(table[0], [])
            options += [((table[0], i, key), values) for i, e in enumerate(entries) if key in e]
        elif table[0] in scene or table[0] in ("physics", "time", "mps"):
            options.append(((*table, key), values))
    assume(options)
    path, values = data.draw(st.sampled_from(options))
    return path, data.draw(st.sampled_from(values)), {key_text(path)}


def impossible_inverted(data, scene):
    boxes = [("domain",)] + [(key, i) for key in ("fluid", "wall", "drain") for i, e in enumerate(scene.get(key, []))
                             if "x_min" in e]
    if "boussinesq" in scene:
        boxes.append(("boussinesq",))
    path = data.draw(st.sampled_from(boxes))
    axes = ["x"] if path == ("boussinesq",) else ["x", "z"]
    axis = data.draw(st.sampled_from(axes))
    table = get(scene, path) if path[0] in scene else {}
    defaults = {"boussinesq": (0.0, 20.0), "domain": (0.0, 1.0)}
    low, high = table.get(f"{axis}_min", defaults.get(path[0], (0, 1))[0]), table.get(
        f"{axis}_max", defaults.get(path[0], (0, 1))[1])
    new_high = data.draw(st.sampled_from([low, low - abs(high - low), low - 1e-9]))
    return (*path, f"{axis}_max"), new_high, {key_text((*path, f"{axis}_max"))}


def impossible_block_outside(data, scene):
    entries = [("block", i) for i, e in enumerate(scene.get("block", [])) if "center" in e]
    entries += [("block_row", i) for i in range(len(scene.get("block_row", [])))]
    assume(entries)
    key, index = data.draw(st.sampled_from(entries))
    x_min, x_max, z_min, z_max = domain_of(scene)
    entry = scene[key][index]
    side = data.draw(st.sampled_from(["right", "left", "above", "below"]))
    dx = {"right": x_max - x_min + 1.0, "left": -(x_max - x_min + 1.0)}.get(side, 0.0)
    dz = {"above": z_max - z_min + 1.0, "below": -(z_max - z_min + 1.0)}.get(side, 0.0)
    if key == "block":
        cx, cz = entry["center"]
        return (key, index, "center"), [cx + dx, cz + dz], {f"{key}[{index}]"}
    moved = copy.deepcopy(entry)
    moved["start"] = [moved["start"][0] + dx, moved["start"][1] + dz]
    moved["end"] = [moved["end"][0] + dx, moved["end"][1] + dz]
    return (key, index), moved, {f"{key}[{index}]"}


def impossible_empty_fluid(data, scene):
    """A fluid box thinner than a spacing between two lattice columns: it holds no particle."""
    regions = scene.get("fluid", [])
    assume(regions)
    index = data.draw(st.integers(0, len(regions) - 1))
    region = regions[index]
    xs = [p[0] for p in region["points"]] if region.get("kind") == "polygon" else [region["x_min"], region["x_max"]]
    zs = [p[1] for p in region["points"]] if region.get("kind") == "polygon" else [region["z_min"], region["z_max"]]
    l0, x_min = spacing_of(scene), domain_of(scene)[0]
    column = math.floor((min(xs) - x_min) / l0) + data.draw(st.integers(0, 3))
    left = x_min + (column + 0.6) * l0
    sliver = {"kind": "box", "x_min": left, "x_max": left + data.draw(st.sampled_from([0.05, 0.2, 0.3])) * l0,
              "z_min": min(zs), "z_max": max(zs)}
    return ("fluid", index), sliver, {f"fluid[{index}]"}


def impossible_missing_block(data, scene):
    blocky = [(i, p) for i, p in enumerate(scene.get("probe", [])) if p.get("kind") in ("block_pose", "block_motion",
                                                                                       "block_pickup")]
    if blocky and data.draw(st.booleans()):
        index, probe = data.draw(st.sampled_from(blocky))
        if probe["kind"] == "block_pose":
            return ("probe", index, "block"), "no_such_block", {f"probe[{index}].block"}
        return ("probe", index, "blocks"), [*probe.get("blocks", []), "no_such_block"], {f"probe[{index}].blocks"}
    index = len(scene.get("probe", []))
    probe = {"kind": "block_pose", "name": "fuzz_pose", "block": "no_such_block"}
    # with no blocks at all the probe is refused on its kind; with blocks on its block
    return ("probe", index), probe, {f"probe[{index}].block", f"probe[{index}].kind"}


def impossible_duplicate(data, scene):
    lists = [key for key in ("probe", "block", "block_row") if scene.get(key)]
    assume(lists)
    key = data.draw(st.sampled_from(lists))
    index = data.draw(st.integers(0, len(scene[key]) - 1))
    return (key, len(scene[key])), copy.deepcopy(scene[key][index]), {f"{key}[{len(scene[key])}].name"}


def impossible_probe_outside(data, scene):
    probes = [(i, p) for i, p in enumerate(scene.get("probe", [])) if "x" in p]
    assume(probes)
    index, probe = data.draw(st.sampled_from(probes))
    x_min, x_max, _, _ = domain_of(scene)
    far = max(x_max, scene.get("boussinesq", {}).get("x_max", x_max)) + 1.0 + abs(x_max - x_min)
    return ("probe", index, "x"), far, {f"probe[{index}].x"}


def impossible_fluid_outside(data, scene):
    regions = scene.get("fluid", [])
    assume(regions)
    index = data.draw(st.integers(0, len(regions) - 1))
    region = copy.deepcopy(regions[index])
    x_min, x_max, z_min, z_max = domain_of(scene)
    shift = (x_max - x_min) * data.draw(st.sampled_from([1.5, 3.0, -2.0]))
    if region.get("kind") == "polygon":
        region["points"] = [[x + shift, z] for x, z in region["points"]]
    else:
        region["x_min"], region["x_max"] = region["x_min"] + shift, region["x_max"] + shift
    return ("fluid", index), region, {f"fluid[{index}]"}


def impossible_dt_above_stop(data, scene):
    stop = scene.get("time", {}).get("stop", 1.0)
    return ("time", "dt"), stop * data.draw(st.sampled_from([1.5, 10.0, 1e6])), {"time.dt"}


def impossible_drain_on_water(data, scene):
    drains, regions = scene.get("drain", []), scene.get("fluid", [])
    assume(drains and regions)
    region = data.draw(st.sampled_from([r for r in regions if r.get("kind", "box") == "box"] or [None]))
    assume(region is not None)
    index = data.draw(st.integers(0, len(drains) - 1))
    box = {k: region[k] for k in ("x_min", "x_max", "z_min", "z_max")}
    return ("drain", index), box, {f"drain[{index}]"}


def impossible_wave_maker_off_grid(data, scene):
    makers = scene.get("wave_maker", [])
    assume(makers)
    index = data.draw(st.integers(0, len(makers) - 1))
    b = scene["boussinesq"]
    x = data.draw(st.sampled_from([b.get("x_max", 20.0) + 1.0, b.get("x_min", 0.0) - 1.0]))
    return ("wave_maker", index, "x"), x, {f"wave_maker[{index}].x"}


IMPOSSIBLE = [impossible_non_finite, impossible_non_finite, impossible_magnitude, impossible_sign, impossible_sign,
              impossible_inverted, impossible_block_outside, impossible_empty_fluid, impossible_missing_block,
              impossible_duplicate, impossible_probe_outside, impossible_fluid_outside, impossible_dt_above_stop,
              impossible_drain_on_water, impossible_wave_maker_off_grid]


def impossible(data, directory: Path) -> None:
    name = data.draw(st.sampled_from(NAMES))
    scene = copy.deepcopy(BASES[name])
    mutation = data.draw(st.sampled_from(IMPOSSIBLE))
    path, value, keys = mutation(data, scene)
    parent = scene
    for token in path[:-1]:
        parent = parent.setdefault(token, {}) if isinstance(token, str) else parent[token]
    appended = isinstance(path[-1], int) and path[-1] >= len(parent)
    overrides = []
    if not appended and data.draw(st.booleans()):  # by --set (which adds a table the file lacks), or in the file
        overrides = [f"{key_text(path)}={inline_toml(value)}"]
    elif appended:
        parent.append(value)
    else:
        parent[path[-1]] = value
    event(f"impossible: {mutation.__name__}")
    note(f"scene {name}: {mutation.__name__} {key_text(path)} = {value!r}; --set {overrides}")
    outcome, key = check_case(directory / "impossible.toml", tomli_w.dumps(scene), overrides)
    assert outcome == "refused", f"{name}: {mutation.__name__} at {key_text(path)} = {value!r} was accepted"
    assert key in keys, f"{name}: {mutation.__name__} at {key_text(path)} refused on {key!r}, not {sorted(keys)}"


@fuzz_settings(FAST_ORACLE_CASES)
@given(data=st.data())
def test_certainly_impossible_scenes_are_refused_on_their_key(data, fuzz_dir):
    impossible(data, fuzz_dir)


@pytest.mark.slow
@fuzz_settings(SLOW_ORACLE_CASES)
@given(data=st.data())
def test_certainly_impossible_scenes_are_refused_on_their_key_slow(data, fuzz_dir):
    impossible(data, fuzz_dir)


# ------------------------------------------------------------------------------------------ the real size limits

@pytest.mark.parametrize(
    ("scene", "overrides", "key", "fragment"),
    [
        ("dam_break", ["mps.particle_spacing=1e-5"], "mps.particle_spacing", "4.26e+09 particle lattice sites"),
        ("dam_break", ["domain.x_max=1e9"], "mps.particle_spacing", "more than the 5e+07"),  # 5e13 sites
        ("dam_break", ["mps.particle_spacing=1e-29"], "mps.particle_spacing", "4.26e+57 particle"),
        ("block_drop", ["dem.particle_spacing=1e-6"], "dem.particle_spacing", "block contact lattice sites"),
        ("block_drop", ["block[0].width=1e5"], "block[0]", "5e+07 particles"),  # in one block
        ("block_stack", ["block_row[0].end=[1e9, 5e8]", "block_row[0].count=0"], "block_row[0]", "blocks come to"),
        ("blocks_at_rest", ["support[0].spacing=1e-9"], "support[0].spacing", "support discs come to 2e+08"),
        ("regular_waves_flat", ["boussinesq.cell_size=1e-9"], "boussinesq.cell_size", "5.2e+10 cells"),
        ("hydrostatic_tank", ["time.dt=1e-29"], "time.dt", "more than 1e+12"),  # steps
        ("dam_break", ["domain.x_max=1e308"], "domain.x_max", "beyond +-1e+09"),  # magnitudes
        ("dam_break", ["mps.particle_spacing=1e-300"], "mps.particle_spacing", "closer to 0 than 1e-30"),
        ("dam_break", ["fluid[0].velocity=[0, -2e9]"], "fluid[0].velocity[1]", "beyond"),
    ],
)
def test_limits_refuse_at_their_real_values(scene, overrides, key, fragment):
    """A tiny spacing, a huge domain or block, a tiny step, a number no scene holds: refused at once, on the key,
    before anything is allocated (with the real limits of ``tidemmps.scene.limits``)."""
    status, stdout, stderr = run_check(SCENE_FILES[scene], overrides)
    outcome, named = judge(status, stdout, stderr, SCENE_FILES[scene], overrides)
    assert (outcome, named) == ("refused", key), stderr
    assert fragment in stderr, stderr


# --------------------------------------------------------------------------------------------------- run starts

def run_start(data, directory: Path) -> None:
    """A fuzzed scene that ``check`` accepts runs its first step: exit 0, or one line with exit 2 or 3."""
    name, path, text, overrides, done = draw_case(data, directory)
    path.write_text(text, encoding="utf-8")
    with fuzz_limits():
        status, _, _ = run_check(path, overrides)
    assume(status == 0 and (overrides or tomllib.loads(text) != BASES[name]))
    # Known and reported, outside the scene code: a tiny output.checkpoint_interval makes TimeReached.due count up
    # to the step's time one interval at a time (1e-300: forever), so such a run never ends; kept out of the runs.
    assume("checkpoint" not in text and not any("checkpoint" in override for override in overrides))
    note(f"scene {name}: {done}; --set {overrides}")
    out = directory / "run"
    env = dict(os.environ, TIDEMMPS_MAX_STEPS="1", CI="1", TI_SKIP_VERSION_CHECK="ON")  # cwd: this checkout's code
    result = subprocess.run([sys.executable, "-m", "tidemmps", "run", str(path), "--out", str(out), "--overwrite",
                             "--quiet", "--threads", "1", "--set", "output.rerun=false",
                             *(f"--set={override}" for override in overrides)],
                            capture_output=True, text=True, env=env, cwd=REPOSITORY, timeout=180)
    assert "Traceback" not in result.stderr, result.stderr
    TALLY[f"run exit {result.returncode}"] += 1
    event(f"run exit {result.returncode}")
    if result.returncode == 0:
        summary = json.loads((out / "run.json").read_text(encoding="utf-8"))
        assert summary["status"].startswith("stopped: TIDEMMPS_MAX_STEPS=1"), summary["status"]
        return
    assert result.returncode in (2, 3), result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("tidemmps: "), result.stderr


@fuzz_settings(FAST_RUNS)
@given(data=st.data())
def test_accepted_fuzzed_scenes_start_to_run(data, fuzz_dir):
    run_start(data, fuzz_dir)


@pytest.mark.slow
@fuzz_settings(SLOW_RUNS)
@given(data=st.data())
def test_accepted_fuzzed_scenes_start_to_run_slow(data, fuzz_dir):
    run_start(data, fuzz_dir)


def test_tally(capsys):
    """Prints how the cases of this session ended (``pytest -s``): the count the issue asks for."""
    with capsys.disabled():
        print(f"\nfuzzed scenes: {TALLY['valid'] + TALLY['refused']} cases checked, {dict(TALLY)}")
