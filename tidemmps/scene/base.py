"""Helpers of the scene schema and its loader: one-line TOML values, the table model of a field.

The base class of every table, the point type and the keyed error live in :mod:`tidemmps.contract.tables`.
"""

from __future__ import annotations

import types
from typing import Union, get_args, get_origin

import tomli_w
from pydantic import BaseModel


def inline_toml(value: object) -> str:
    """``value`` as one-line TOML (arrays and tables inline), e.g. ``[[0.0, 0.6], [0.0, 0.0]]``."""
    if isinstance(value, list):
        return "[" + ", ".join(inline_toml(item) for item in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{key} = {inline_toml(item)}" for key, item in value.items()) + " }"
    return tomli_w.dumps({"value": value}).strip().removeprefix("value = ")


def table_model(annotation: object) -> type[BaseModel] | None:
    """The model class of a table field: ``annotation`` itself, or X of an optional table ``X | None``."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if get_origin(annotation) in (Union, types.UnionType):
        members = [arg for arg in get_args(annotation) if arg is not type(None)]
        if len(members) == 1 and isinstance(members[0], type) and issubclass(members[0], BaseModel):
            return members[0]
    return None
