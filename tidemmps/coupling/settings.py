"""The settings of the water–block exchange, on the host (no Taichi): filled from the scene by
``tidemmps.scene.settings``."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class CouplingSettings:
    """The coupling of the scene's ``[coupling]`` table (its descriptions are the documentation), SI units."""

    mode: str                # which band sum drives the blocks: "paper" | "consistent"
    band_width: float        # r_elb [m]
    alpha_b: float           # factor on the band force in the block equations [-]
    drag_coefficient: float  # C_Db [-]
    block_porosity: float    # γ_b [-]
    drag_reaction: bool      # apply the reaction of the overlap drag to the block
    density: float           # ρ of water [kg/m³]
    gravity: float           # [m/s²]
    fluid_spacing: float     # l0 [m]
    block_spacing: float     # d0 [m]
    highlight_block: int     # block index whose band particles are flagged for output; −1: none

    @property
    def drag_constant(self) -> float:
        """K_b = ½ C_Db (1 − γ_b)/γ_b / d0 [1/m]."""
        return 0.5 * self.drag_coefficient * (1.0 - self.block_porosity) / self.block_porosity / self.block_spacing


@dataclass(frozen=True)
class InterfaceSettings:
    """The piston interface of the scene's ``[interface]`` table (its descriptions are the documentation), SI."""

    mode: str                 # "two_way" or "one_way"
    x: float                  # x_I, the wave grid's right end and the piston's face at the start [m]
    level_offset: float       # from the piston face to the level strip [l0]
    level_width: float        # the level strip [l0]
    max_stroke: float         # [m]
    reinject: bool            # put the water that left the MPS domain back beside the piston
    still_water_level: float  # z of the still water [m]
    fluid_spacing: float      # l0 [m]
    celerity: float           # the open end's c at h_I [m/s]
