"""Scene tables of the fluid–block coupling and the permeable mound: ``[coupling]`` and ``[[mound]]``.

docs/physics.md §4 (mound drag), §7 (band pressure force, overlap drag, α_b). Water particles never see block or
support particles in the MPS sums; the blocks feel the pressure of the water in a band along their faces, and
water overlapping a block feels a drag.
"""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from tidemmps.contract.tables import Point, SceneModel
from tidemmps.scene.regions import require_non_zero_area


class CouplingConfig(SceneModel):
    """``[coupling]``: how water and blocks act on each other (used when a scene has both)."""

    mode: Literal["consistent", "paper"] = Field(
        "consistent", description="'paper': band pressures as sampled, alpha_b 0.5, no drag reaction (Gotoh et al. "
        "2008); 'consistent': pressure extrapolated to the face, alpha_b 1, drag reaction on the block.")
    band_width: float = Field(4.0, gt=0, le=10, description="r_elb / l0: width of the pressure band along a face, in "
                              "water particle spacings (the band averages the water's pressure over its layers) [-].")
    alpha_b: float | None = Field(
        None, gt=0, description="Factor on the band pressure force in the block equations; unset = 0.5 (paper) or "
        "1 (consistent).")
    drag_coefficient: float = Field(1.0, ge=0, description="C_Db of the drag on water overlapping a block [-].")
    block_porosity: float = Field(0.2, gt=0, lt=1, description="gamma_b, porosity of the (perforated) blocks [-].")
    drag_reaction: bool | None = Field(
        None, description="Apply the reaction of the overlap drag to the block; unset = off (paper), on (consistent).")
    highlight_block: str = Field("", description="Name of a block whose band particles are highlighted in rerun.")

    @property
    def effective_alpha_b(self) -> float:
        if self.alpha_b is not None:
            return self.alpha_b
        return 0.5 if self.mode == "paper" else 1.0

    @property
    def effective_drag_reaction(self) -> bool:
        return self.drag_reaction if self.drag_reaction is not None else self.mode == "consistent"


class Mound(SceneModel):
    """``[[mound]]``: a permeable rubble mound. Water particles inside it feel the quadratic drag of docs/physics.md §4."""

    kind: Literal["polygon"] = Field("polygon", description="Mound shape.")
    name: str = Field("", description="Optional label, used in output and messages.")
    points: list[Point] = Field(min_length=3, description="Outline [[x, z], ...] [m]; >= 3 vertices.")
    drag_coefficient: float = Field(4.0, ge=0, description="C_Dm of the mound drag [-] (paper: 4.0).")
    porosity: float = Field(0.4, gt=0, lt=1, description="gamma_m, porosity of the mound [-] (paper: 0.4).")
    fill: bool = Field(True, description="Fill the mound polygon with water particles, as a [[fluid]] region would.")
    supports: bool = Field(
        False, description="Put support discs (spacing d0) for the blocks along the mound's upward-facing edges.")
    _non_zero_area = field_validator("points")(require_non_zero_area)

    def corners(self) -> list[list[float]]:
        """The vertices [m]."""
        return self.points
