"""Scene tables of the DEM armour blocks: ``[dem]``, ``[[block]]``, ``[[block_row]]`` and ``[[support]]``.

A block is a rigid cluster of particles on a square lattice of spacing d0 (``dem.particle_spacing``), docs/physics.md §5.
``[[block]]`` places one block; ``[[block_row]]`` places a row (or several stacked layers) of equal blocks along a
line, e.g. a slope or a crest; ``[[support]]`` is a fixed row of support discs (mound-top particles, §6.2).
Angles are in degrees where the key says so (``angle_deg``), everything else SI.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, field_validator, model_validator

from tidemmps.contract.tables import Point, SceneModel
from tidemmps.scene.regions import WallPolyline, require_non_zero_area

BLOCK_NAME_PATTERN = r"^[A-Za-z0-9_-]+$"
# A block size must be a whole number of spacings to within this fraction of a spacing (mass = rho * area).
WHOLE_SPACINGS_TOLERANCE = 0.01


class DEMConfig(SceneModel):
    """``[dem]``: the contact model of the blocks (docs/physics.md §6) and its time stepping."""

    particle_spacing: float = Field(
        0.0, ge=0, description="d0 [m], the lattice spacing of block particles (contact diameter); 0 = mps.particle_spacing.")
    substeps: int = Field(10, ge=1, le=1000, description="DEM sub-steps per outer (MPS) step: dt_DEM = dt / substeps [-].")
    stiffness: Literal["particle", "block"] = Field(
        "particle", description="Contact law: 'particle' (paper): constants from the alpha_* keys times the particle "
        "mass, softer as d0 shrinks; 'block': from the design_* keys and the blocks' contact mass, the impact overlap a "
        "fixed fraction of d0 at any resolution (the alpha_* keys are then unused).")
    design_speed: float = Field(
        1.0, gt=0, description="'block' law: the impact speed [m/s] the springs are designed to stop within "
        "design_overlap x d0.")
    design_overlap: float = Field(
        0.05, gt=0, lt=0.5, description="'block' law: overlap on a design impact, as a fraction of d0 [-].")
    damping_ratio: float = Field(
        0.5, ge=0, description="'block' law: damping ratio zeta of one contact on the contact mass [-].")
    shear_ratio: float = Field(0.5, gt=0, le=20, description="'block' law: shear spring over normal spring k_s / k_n [-].")
    alpha_kn: float = Field(0.1, gt=0, description="Normal spring k_n = alpha_kn m / dt_ref^2 (m: particle mass) [-].")
    alpha_cn: float = Field(5.0, ge=0, description="Normal dashpot eta_n = alpha_cn m / dt_ref [-].")
    alpha_ks: float = Field(2.0, ge=0, description="Shear spring k_s = alpha_ks m / dt_ref^2 [-].")
    alpha_cs: float = Field(5.0, ge=0, description="Shear dashpot eta_s = alpha_cs m / dt_ref [-].")
    reference_dt: float = Field(
        1.0e-3, gt=0, description="dt_ref [s] in the spring and dashpot formulas; fixed, not the adaptive step.")
    friction: float | None = Field(
        None, ge=0, description="Coulomb friction coefficient mu capping the shear spring |e_s| <= mu e_n; unset = no cap (paper).")
    normal_spring: Literal["geometric", "incremental"] = Field(
        "geometric", description="'geometric': e_n = k_n x overlap; 'incremental': e_n accumulates k_n dzeta_n (eq. 7).")
    max_speed: float = Field(20.0, gt=0, description="A block faster than this [m/s] stops the run as unstable.")
    max_overlap: float = Field(
        0.5, gt=0, lt=1, description="An overlap above this fraction of the contact reach (d0 between particles, "
        "d0/2 to a wall) stops the run as unstable [-].")


class _BlockBody(SceneModel):
    """Material and initial motion shared by every block table."""

    density: float = Field(2300.0, gt=0, description="Block density [kg/m^3] (mass per unit width = density x area).")
    velocity: Point = Field(default_factory=lambda: [0.0, 0.0], description="Initial velocity [u, w] [m/s].")
    angular_velocity: float = Field(0.0, description="Initial angular velocity [rad/s], counter-clockwise.")
    fixed: bool = Field(False, description="Held in place (still feels and exerts contact forces).")
    release_time: float = Field(
        0.0, ge=0, description="Held in place until this time [s], e.g. while the water settles; 0 = free from the start.")
    solid: bool = Field(
        False, description="Fixed blocks only: solid to the water, its outline an MPS wall (a caisson, an obstacle, a "
        "toe block); unset = porous like every block (water flows through against the overlap drag).")


class BlockRectangle(_BlockBody):
    """``[[block]] kind = "rectangle"``: one rectangular block, sides whole multiples of d0."""

    kind: Literal["rectangle"] = Field("rectangle", description="Block shape.")
    name: str = Field(pattern=BLOCK_NAME_PATTERN, description="Unique block name: letters, digits, '_' and '-'.")
    center: Point = Field(description="Centroid [x, z] [m].")
    width: float = Field(gt=0, description="Side along the block's x axis [m]; a whole number of d0.")
    height: float = Field(gt=0, description="Side along the block's z axis [m]; a whole number of d0.")
    angle_deg: float = Field(0.0, description="Rotation counter-clockwise [deg].")


class BlockPolygon(_BlockBody):
    """``[[block]] kind = "polygon"``: one block filled with particles inside an outline."""

    kind: Literal["polygon"] = Field("polygon", description="Block shape.")
    name: str = Field(pattern=BLOCK_NAME_PATTERN, description="Unique block name: letters, digits, '_' and '-'.")
    points: list[Point] = Field(min_length=3, description="Outline [[x, z], ...] [m] before rotation; >= 3 vertices.")
    angle_deg: float = Field(0.0, description="Rotation counter-clockwise about the particle centroid [deg].")
    _non_zero_area = field_validator("points")(require_non_zero_area)


class BlockRow(_BlockBody):
    """``[[block_row]]``: equal rectangular blocks side by side on the line start -> end, resting on its left side.

    Block ``i`` of layer ``j`` is named ``<name>_<j>_<i>``; layers stack away from the line (left of travel, i.e.
    upwards for a line drawn left to right). ``stagger`` shifts odd layers by half a block, like brickwork; such a
    layer holds one block fewer than the layer below, so that it never overhangs.
    """

    name: str = Field(pattern=BLOCK_NAME_PATTERN, description="Name prefix of the blocks of the row.")
    start: Point = Field(description="Start of the line the first layer rests on [x, z] [m].")
    end: Point = Field(description="End of the line [x, z] [m]; blocks fit between start and end.")
    width: float = Field(gt=0, description="Block side along the line [m]; a whole number of d0.")
    height: float = Field(gt=0, description="Block side normal to the line [m]; a whole number of d0.")
    count: int = Field(0, ge=0, description="Blocks per layer; 0 = as many as fit between start and end.")
    gap: float = Field(0.0, ge=0, description="Clear distance between neighbouring blocks along the line [m].")
    offset: float = Field(0.0, ge=0, description="Distance from start to the first block along the line [m].")
    clearance: float = Field(0.0, ge=0, description="Distance between the line and the first layer [m].")
    layers: int = Field(1, ge=1, le=100, description="Layers stacked normal to the line [-].")
    stagger: bool = Field(False, description="Shift every second layer by half a block (one block fewer) along the line.")

    @model_validator(mode="after")
    def _distinct_ends(self) -> BlockRow:
        if self.start == self.end:
            raise ValueError("start and end coincide")
        return self


class Support(WallPolyline):
    """``[[support]]``: fixed support discs (diameter d0, spacing d0) along a polyline: mound-top particles."""

    kind: Literal["polyline"] = Field("polyline", description="Support shape.")
    spacing: float = Field(0.0, ge=0, description="Distance between disc centres along the line [m]; 0 = d0.")


Block = Annotated[Union[BlockRectangle, BlockPolygon], Field(discriminator="kind")]
