"""Scene regions [m]: ``[[fluid]]`` (filled with fluid particles) and ``[[wall]]`` (solid), chosen by ``kind``."""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import Field, field_validator

from tidemmps.contract.tables import Point, SceneModel, require_above_min


def require_non_zero_area(points: list[list[float]]) -> list[list[float]]:
    """Field validator for polygon vertices: no two consecutive vertices (the last and the first included) coincide,
    and the closed outline encloses a non-zero area."""
    for index in range(len(points)):
        if points[index] == points[index - 1]:
            closing = " (the outline closes itself: do not repeat the first point at the end)" if index == 0 else ""
            raise ValueError(f"points [{(index - 1) % len(points)}] and [{index}] coincide{closing}")
    xs, zs = [p[0] for p in points], [p[1] for p in points]
    x0, z0 = min(xs), min(zs)  # about a corner of the bounding box: no cancellation far from the origin
    twice_area = sum((xa - x0) * (zb - z0) - (xb - x0) * (za - z0)
                     for (xa, za), (xb, zb) in zip(points, points[1:] + points[:1]))
    extent = max(max(xs) - x0, max(zs) - z0)
    if not math.isfinite(twice_area) or not math.isfinite(extent * extent):
        raise ValueError(f"polygon too large to compute with (extent {extent:.3g} m)")
    if abs(twice_area) <= 1e-12 * extent * extent:
        raise ValueError("polygon has zero area")
    return points


class _Rectangle(SceneModel):
    """An axis-aligned rectangle [m]."""

    kind: str
    x_min: float = Field(description="Left edge [m].")
    x_max: float = Field(description="Right edge [m]; must be > x_min.")
    z_min: float = Field(description="Bottom edge [m].")
    z_max: float = Field(description="Top edge [m]; must be > z_min.")
    _check_max = field_validator("x_max", "z_max")(require_above_min)

    def corners(self) -> list[list[float]]:
        """The four corners [m], counter-clockwise from (x_min, z_min)."""
        return [[self.x_min, self.z_min], [self.x_max, self.z_min], [self.x_max, self.z_max], [self.x_min, self.z_max]]


class _Polygon(SceneModel):
    """A closed polygon [m] (the last point joins the first)."""

    kind: str
    points: list[Point] = Field(min_length=3, description="Vertices [[x, z], ...] [m]; at least 3, non-zero area.")

    _non_zero_area = field_validator("points")(require_non_zero_area)

    def corners(self) -> list[list[float]]:
        """The vertices [m]."""
        return self.points


_VELOCITY = Field(default_factory=lambda: [0.0, 0.0], description="Initial velocity [u, w] [m/s].")
_WALL_NAME = Field("", description="Optional label, used in output and messages.")


class FluidBox(_Rectangle):
    """``[[fluid]] kind = "box"``: a rectangle filled with fluid particles."""

    kind: Literal["box"] = Field("box", description="Region shape.")
    velocity: Point = _VELOCITY


class FluidPolygon(_Polygon):
    """``[[fluid]] kind = "polygon"``: a polygon filled with fluid particles."""

    kind: Literal["polygon"] = Field("polygon", description="Region shape.")
    velocity: Point = _VELOCITY


class WallBox(_Rectangle):
    """``[[wall]] kind = "box"``: a solid rectangle (may extend outside the domain)."""

    kind: Literal["box"] = Field("box", description="Wall shape.")
    name: str = _WALL_NAME


class WallPolygon(_Polygon):
    """``[[wall]] kind = "polygon"``: a solid polygon (may extend outside the domain)."""

    kind: Literal["polygon"] = Field("polygon", description="Wall shape.")
    name: str = _WALL_NAME


class WallPolyline(SceneModel):
    """``[[wall]] kind = "polyline"``: a wall along a line; the solid lies on the right of the direction of travel."""

    kind: Literal["polyline"] = Field(
        "polyline",
        description="Wall shape: a line, solid on its right-hand side when walking from the first point to the last "
        "(x to the right, z up), as deep as its particle layers need; a tank is drawn down its left side, along the "
        "floor and up its right side: [[0, H], [0, 0], [L, 0], [L, H]].",
    )
    points: list[Point] = Field(
        min_length=2, description="Vertices [[x, z], ...] [m]; at least 2, thickness automatic."
    )
    name: str = _WALL_NAME

    @field_validator("points")
    @classmethod
    def _distinct_consecutive(cls, points: list[list[float]]) -> list[list[float]]:
        for index in range(1, len(points)):
            if points[index] == points[index - 1]:
                raise ValueError(f"points [{index - 1}] and [{index}] coincide")
        return points


FluidRegion = Annotated[Union[FluidBox, FluidPolygon], Field(discriminator="kind")]
WallRegion = Annotated[Union[WallBox, WallPolygon, WallPolyline], Field(discriminator="kind")]
