"""Scene probes (``[[probe]]``): measurements recorded at every output frame, chosen by ``kind``."""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, field_validator

from tidemmps.scene.base import SceneModel

PROBE_NAME_PATTERN = r"^[A-Za-z0-9_-]+$"


class _Probe(SceneModel):
    """Fields every probe has: its kind and a name that becomes an HDF5 group and a rerun entity path."""

    kind: str
    name: str = Field(pattern=PROBE_NAME_PATTERN, description="Unique probe name: letters, digits, '_' and '-' only.")


class PressureProbe(_Probe):
    """``[[probe]] kind = "pressure"``: average pressure [Pa] of the particles near a point."""

    kind: Literal["pressure"] = Field("pressure", description="Probe type.")
    x: float = Field(description="Point x [m].")
    z: float = Field(description="Point z [m].")
    radius: float = Field(0.0, ge=0, description="Averaging radius [m]; 0 = 2 l0.")


class VelocityProbe(_Probe):
    """``[[probe]] kind = "velocity"``: average velocity [m/s] of the fluid particles near a point."""

    kind: Literal["velocity"] = Field("velocity", description="Probe type.")
    x: float = Field(description="Point x [m].")
    z: float = Field(description="Point z [m].")
    radius: float = Field(0.0, ge=0, description="Averaging radius [m]; 0 = 2 l0.")


class WaterLevelProbe(_Probe):
    """``[[probe]] kind = "water_level"``: free-surface elevation z [m] at x."""

    kind: Literal["water_level"] = Field("water_level", description="Probe type.")
    x: float = Field(description="Gauge position x [m].")
    width: float = Field(0.0, ge=0, description="Half-width of the sampling strip around x [m]; 0 = 1.5 l0.")


class FrontProbe(_Probe):
    """``[[probe]] kind = "front"``: x [m] of the leading edge of the fluid along the floor."""

    kind: Literal["front"] = Field("front", description="Probe type.")
    direction: int = Field(1, description="Which way the front runs: +1 (towards +x) or -1.")
    z_floor: float | None = Field(None, description="Floor elevation [m]; unset = domain z_min.")
    band: float = Field(0.0, ge=0, description="Height of the band above the floor searched for fluid [m]; 0 = 2 l0.")

    @field_validator("direction")
    @classmethod
    def _unit_direction(cls, value: int) -> int:
        if value not in (1, -1):
            raise ValueError(f"must be 1 or -1 (got {value})")
        return value


class ColumnHeightProbe(_Probe):
    """``[[probe]] kind = "column_height"``: height [m] of the fluid above the floor at x."""

    kind: Literal["column_height"] = Field("column_height", description="Probe type.")
    x: float = Field(description="Where the column is measured, e.g. next to a wall [m].")
    width: float = Field(0.0, ge=0, description="Half-width of the sampling strip around x [m]; 0 = 1.5 l0.")
    z_floor: float | None = Field(None, description="Floor elevation [m]; unset = domain z_min.")


class BlockPoseProbe(_Probe):
    """``[[probe]] kind = "block_pose"``: a block's centroid x, z [m] and angle [rad]."""

    kind: Literal["block_pose"] = Field("block_pose", description="Probe type.")
    block: str = Field(description="Name of the block.")


class BlockMotionProbe(_Probe):
    """``[[probe]] kind = "block_motion"``: an event log of the blocks that start to move.

    An event is logged the first time a block's centroid has moved more than ``displacement`` from its initial
    position, or it has turned more than ``rotation_deg``; the value recorded per frame is the number of blocks
    that have moved so far.
    """

    kind: Literal["block_motion"] = Field("block_motion", description="Probe type.")
    displacement: float = Field(0.0, ge=0, description="Centroid displacement threshold [m]; 0 = d0 / 2.")
    rotation_deg: float = Field(5.0, gt=0, description="Rotation threshold [deg].")
    blocks: list[str] = Field(default_factory=list, description="Blocks watched; empty = every block.")


Probe = Annotated[
    Union[PressureProbe, VelocityProbe, WaterLevelProbe, FrontProbe, ColumnHeightProbe, BlockPoseProbe,
          BlockMotionProbe],
    Field(discriminator="kind"),
]

