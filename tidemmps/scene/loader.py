"""Reading scene TOML files, applying ``--set`` overrides, and writing the resolved scene.

Every failure is one :class:`~tidemmps.errors.SceneError` naming the file and the dotted key
(``mps.particle_spacing``, ``probe[2].x``), never a pydantic traceback.
"""

from __future__ import annotations

import copy
import re
import tomllib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ValidationError

from tidemmps.errors import SceneError
from tidemmps.scene.base import inline_toml, table_model
from tidemmps.scene.schema import LIST_VARIANTS, Scene

_INDEX = re.compile(r"\[([0-9]+)\]")
_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")  # a TOML key written without quotes
_SHOWN_LENGTH = 60


def load_scene(path: str | Path, overrides: Sequence[str] = ()) -> Scene:
    """Read the scene file ``path``, apply ``overrides`` ("table.key=value"), validate; name defaults to the stem."""
    source = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SceneError(source, "", "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(source, "", f"cannot read file ({_one_line(exc)})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(source, "", f"malformed TOML: {_one_line(exc)}") from None
    scene = scene_from_dict(data, source, overrides)
    if not scene.name:
        scene.name = Path(path).stem
    return scene


def scene_from_dict(data: dict[str, Any], source: str = "<dict>", overrides: Sequence[str] = ()) -> Scene:
    """Validate a scene given as nested dicts (the parsed TOML); ``data`` is not modified."""
    data = apply_overrides(data, overrides, source)
    try:
        scene = Scene.model_validate(data)
    except ValidationError as exc:
        raise scene_error_from_validation(exc, source) from None
    scene._source_path = source
    return scene


def resolved_toml(scene: Scene) -> str:
    """The scene with every default filled in, as TOML text that ``load_scene`` reads back to an equal scene. A key
    whose default follows another key (``mps.density_oscillation_time`` follows ``mps.source``) stays unset, so
    that the text reads back to the same scene; a comment under its table gives the value it resolves to (the
    table's ``effective_KEY``)."""
    data = scene.model_dump(mode="python", exclude_none=True)
    lines = [f"# Resolved tidemmps scene (every default filled in), from {scene.source_path}"]
    tables = {key: value for key, value in data.items() if isinstance(value, dict)}
    arrays = {key: value for key, value in data.items() if isinstance(value, list) and value}
    lines += [f"{key} = {inline_toml(value)}" for key, value in data.items() if key not in tables and key not in arrays]
    for key, table in tables.items():
        lines += ["", f"[{key}]"] + [f"{name} = {inline_toml(value)}" for name, value in table.items()]
        lines += [f"# {name} unset: resolves to {inline_toml(value)}" for name, value in effective_values(
            getattr(scene, key)).items() if name not in table]
    for key, entries in arrays.items():
        for entry in entries:
            lines += ["", f"[[{key}]]"] + [f"{name} = {inline_toml(value)}" for name, value in entry.items()]
    return "\n".join(lines) + "\n"


def effective_values(table) -> dict[str, Any]:
    """``key`` → value of every ``effective_KEY`` property of a scene table: the value a key resolves to when the
    scene leaves it unset (its default follows another key)."""
    kind = type(table)
    return {name.removeprefix("effective_"): getattr(table, name) for name in dir(kind)
            if name.startswith("effective_") and isinstance(getattr(kind, name), property)}


def write_resolved(scene: Scene, path: str | Path) -> Path:
    """Write :func:`resolved_toml` of ``scene`` to ``path`` (parent folders created); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(resolved_toml(scene), encoding="utf-8")
    return path


def apply_overrides(data: dict[str, Any], overrides: Sequence[str], source: str) -> dict[str, Any]:
    """A deep copy of ``data`` with each ``"table.key=value"`` applied; unknown keys raise SceneError."""
    data = copy.deepcopy(data)
    for override in overrides:
        key, separator, text = override.partition("=")
        key = key.strip()
        if not separator or not key:
            raise SceneError(source, key or "--set", f"override {override!r} is not of the form table.key=value")
        if any("\ud800" <= char <= "\udfff" for char in override):
            raise SceneError(source, key or "--set", f"override {override!r} holds bytes that are not UTF-8 text")
        _set_override(data, key, _parse_value(text.strip()), source)
    return data


def _parse_value(text: str) -> Any:
    """``text`` as a TOML value if it is one (``1e-3``, ``true``, ``"cg"``, ``[1, 2]``), else as a bare string."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text


def _split_key(key: str, source: str) -> list[str | int]:
    tokens = _INDEX.sub(r".\1", key).split(".")
    if any(not token for token in tokens):
        raise SceneError(source, key, "malformed override key")
    return [int(token) if token.isascii() and token.isdigit() else token for token in tokens]


def _set_override(data: dict[str, Any], key: str, value: Any, source: str) -> None:
    """Set ``value`` at the dotted ``key`` in ``data``, checking every step against the schema.

    ``model`` is the schema of ``node`` (a model class), ``variants`` the {kind: model} of a node that is an array
    of tables, and both ``None`` inside a plain array value (e.g. ``points``), where only the data is checked.
    """
    tokens = _split_key(key, source)
    node: Any = data
    model: type[BaseModel] | None = Scene
    variants: dict[str, type[BaseModel]] | None = None
    for depth, token in enumerate(tokens):
        shown, last = _format_key(tokens[: depth + 1]), depth == len(tokens) - 1
        if variants is not None or (model is None and isinstance(node, list)):
            if not isinstance(node, list):
                raise SceneError(source, _format_key(tokens[:depth]), "not an array: cannot index it")
            if not isinstance(token, int):
                raise SceneError(source, shown, "expected an index into an array, e.g. probe[0].x")
            if token >= len(node):
                raise SceneError(source, shown, f"no such entry (there are {len(node)}; indexes start at 0)")
            if last:
                node[token] = value
                return
            node = node[token]
            if variants is not None:
                kind = node.get("kind") if isinstance(node, dict) else None
                model = variants.get(kind) if isinstance(kind, str) else None
                variants = None
            continue
        if not isinstance(node, dict):
            raise SceneError(source, _format_key(tokens[:depth]), "not a table: cannot set a key inside it")
        if isinstance(token, int) or (model is not None and token not in model.model_fields):
            raise SceneError(source, _format_key([*tokens[:depth], str(token)]), "unknown key (from --set)")
        if last:
            node[token] = value
            return
        table = table_model(model.model_fields[token].annotation) if model is not None else None
        if table is not None:
            node, model = node.setdefault(token, {}), table
        elif model is Scene and token in LIST_VARIANTS:
            node, model, variants = node.setdefault(token, []), None, LIST_VARIANTS[token]
        elif isinstance(node.get(token), (list, dict)):
            node, model = node[token], None
        else:
            raise SceneError(source, shown, "not a table: cannot set a key inside it")


def _format_key(location: Sequence[str | int]) -> str:
    """``("probe", 2, "x")`` -> ``"probe[2].x"``, dropping the ``kind`` tags pydantic puts after list indexes; a key
    that is not a bare TOML key (``"a.b"``, ``"["``, ``""``, unicode) is quoted as TOML writes it."""
    text = ""
    for position, item in enumerate(location):
        if isinstance(item, int):
            text += f"[{item}]"
            continue
        list_name = location[position - 2] if position >= 2 and isinstance(location[position - 1], int) else None
        if list_name in LIST_VARIANTS and item in LIST_VARIANTS[list_name]:
            continue
        item = item if _BARE_KEY.fullmatch(item) else inline_toml(item)
        text += f".{item}" if text else item
    return text


def _show(value: Any) -> str:
    """A value as the user wrote it in TOML, shortened to one line."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, dict):
        text = "a table"
    else:
        text = repr(value)
    return text if len(text) <= _SHOWN_LENGTH else text[: _SHOWN_LENGTH - 3] + "..."


def _one_line(value: object) -> str:
    return " ".join(str(value).split())


def _describe_error(error: dict[str, Any]) -> tuple[str | None, str]:
    """(key replacing the error location or None, short message) for one pydantic error."""
    kind, context = error["type"], error.get("ctx") or {}
    got = f"(got {_show(error.get('input'))})"
    if kind == "value_error":
        cause = context.get("error")
        return getattr(cause, "key", None), str(cause)
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        table = next((item for item in error["loc"] if isinstance(item, str)), "")
        kinds = ", ".join(f"'{name}'" for name in LIST_VARIANTS.get(table, {}))
        tag = context.get("tag")
        message = f"unknown kind '{tag}' (expected one of {kinds})" if tag else f"required key missing (one of {kinds})"
        return _format_key(error["loc"]) + ".kind", message
    bounds = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<", "less_than_equal": "<="}
    if kind in bounds:
        limit = next(iter(context.values()))
        return None, f"must be {bounds[kind]} {limit:g} {got}"
    expected = {
        "float_type": "a number", "float_parsing": "a number", "int_type": "an integer", "int_parsing": "an integer",
        "int_from_float": "an integer", "bool_type": "true or false", "bool_parsing": "true or false",
        "string_type": "a string", "list_type": "an array", "model_type": "a table", "dict_type": "a table",
        "model_attributes_type": "a table",
    }
    messages = {
        "extra_forbidden": "unknown key",
        "missing": "required key missing",
        "finite_number": f"must be a finite number {got}",
        "literal_error": f"must be {context.get('expected')} {got}",
        "too_short": f"needs at least {context.get('min_length')} items (got {context.get('actual_length')})",
        "too_long": f"needs at most {context.get('max_length')} items (got {context.get('actual_length')})",
        "string_pattern_mismatch": f"may contain only letters, digits, '_' and '-' and not be empty {got}",
    }
    if kind in expected:
        return None, f"expected {expected[kind]} {got}"
    return None, messages.get(kind, f"{error['msg']} {got}")


def scene_error_from_validation(exc: ValidationError, source: str) -> SceneError:
    """The first error of a pydantic ValidationError as one SceneError with a dotted key and a short message."""
    error = exc.errors(include_url=False)[0]
    key, message = _describe_error(error)
    return SceneError(source, key if key is not None else _format_key(error["loc"]), _one_line(message))
