"""Building blocks shared by every scene table: the strict base model, the point type, keyed errors."""

from __future__ import annotations

import types
from typing import Annotated, Union, get_args, get_origin

import tomli_w
from pydantic import BaseModel, ConfigDict, Field, ValidationInfo


class SceneValueError(ValueError):
    """A failed cross-table check; ``key`` is the dotted path of the value at fault, e.g. ``probe[1].x``."""

    def __init__(self, key: str, message: str):
        super().__init__(message)
        self.key = key


class SceneModel(BaseModel):
    """Base of every scene table: unknown keys are errors, types are strict, numbers finite."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def require_above_min(value: float, info: ValidationInfo) -> float:
    """Field validator for ``x_max``/``z_max``: must exceed the matching ``*_min`` (already validated)."""
    low_name = info.field_name.replace("_max", "_min")
    low = info.data.get(low_name)
    if low is not None and value <= low:
        raise ValueError(f"must be > {low_name} = {low:g} (got {value:g})")
    return value


# A point or vector [x, z] (units from the field using it).
Point = Annotated[list[float], Field(min_length=2, max_length=2)]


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
