"""The strict base of every scene table, and the two helpers the tables share.

Scene tables live where their meaning lives: the scene-wide tables in ``tidemmps.scene``, each probe's table
beside its measurement in ``tidemmps.diagnostics.probes``. All derive from :class:`SceneModel`.
"""

from __future__ import annotations

from typing import Annotated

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
