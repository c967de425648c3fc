"""Scene tables of the offshore wave model: ``[boussinesq]``, ``[[wave_maker]]`` and ``[interface]``.

A scene with a ``[boussinesq]`` table builds the 1-D modified Boussinesq model on its own grid, from
``x_min`` to ``x_max``; ``water_level`` probes of a scene without MPS water read its surface elevation. With MPS
water the scene needs an ``[interface]``: the grid's right end ``x_max`` is then the interface x_I, where a piston
of wall particles joins it to the MPS domain (docs/physics.md §9); ``water_level`` probes seaward of x_I read the
wave grid, the others the MPS water.
"""

from __future__ import annotations

from typing import Annotated, Literal, Union

from pydantic import Field, ValidationInfo, field_validator, model_validator

from tidemmps.contract.tables import Point, SceneModel, SceneValueError, require_above_min
from tidemmps.scene import limits

MIN_CELLS = 8


class BoussinesqConfig(SceneModel):
    """``[boussinesq]``: the modified Boussinesq wave model (Madsen & Sørensen 1992), 1-D in x."""

    x_min: float = Field(0.0, description="Left end wall of the wave grid [m].")
    x_max: float = Field(20.0, description="Right end wall of the wave grid [m]; must be > x_min.")
    cell_size: float = Field(0.05, gt=0, description="Grid spacing dx [m]; at most L/30 of the shortest wave "
                             "of interest (L/40 keeps the phase error below 0.1 %).")
    depth: float = Field(0.5, gt=0, description="Still-water depth h [m] where `bathymetry` is empty.")
    bathymetry: list[Point] = Field(default_factory=list, description="Still-water depth profile [[x, h], ...] "
                                    "[m], x increasing, h > 0; linear in between, constant beyond the ends.")
    still_water_level: float = Field(0.0, description="Elevation z of the still-water surface [m]; water_level "
                                     "gauges report z = still_water_level + eta.")
    dispersion: float = Field(1.0 / 15.0, ge=0, le=0.2, description="Dispersion coefficient B [-] (1/15: "
                              "Madsen & Sorensen 1992; 0: classical Peregrine equations).")
    courant: float = Field(0.5, gt=0, le=1, description="sqrt(g h_max) dt / dx [-]; dt = min(time.dt, this).")
    friction: float = Field(0.0, ge=0, description="Bottom friction coefficient f of tau_b/rho = f u|u| [-].")
    sponge_left: float = Field(0.0, ge=0, description="Width of the absorbing layer against the left wall [m]; "
                               "0 = a bare reflecting wall. At least 2 wavelengths absorb below 3 %.")
    sponge_right: float = Field(0.0, ge=0, description="Width of the absorbing layer against the right wall [m].")
    sponge_strength: float = Field(5.0, gt=0, description="eps0 of eps = eps0 omega (exp((d/Ls)^2) - 1)/(e - 1) [-].")
    sponge_period: float = Field(0.0, ge=0, description="Period setting omega of the sponge [s]; 0 = the longest "
                                 "wave-maker period (peak period), or the sponge crossing time of a long wave.")
    breaking: bool = Field(False, description="Breaking eddy viscosity of Kennedy et al. (2000).")
    breaking_onset: float = Field(0.65, gt=0, description="Onset threshold eta_t^(I) / sqrt(g h) [-].")
    breaking_final: float = Field(0.15, gt=0, description="Final threshold eta_t^(F) / sqrt(g h) [-].")
    breaking_mixing_length: float = Field(1.2, gt=0, description="delta_b of nu_t = B delta_b^2 D eta_t [-].")
    corrector_iterations: int = Field(1, ge=0, le=5, description="Corrector passes of the nonlinear terms [-].")
    filter_interval: int = Field(0, ge=0, description="Steps between 3-point Shapiro filters of P; 0 = none.")
    tridiagonal: Literal["lapack", "taichi"] = Field("lapack", description="Solver of the implicit momentum "
                                                     "equation: LAPACK dgttrs or a serial Taichi kernel.")
    _check_max = field_validator("x_max")(require_above_min)

    @field_validator("bathymetry")
    @classmethod
    def _profile(cls, value: list[list[float]], info: ValidationInfo) -> list[list[float]]:
        if value and len(value) < 2:
            raise ValueError("needs at least two [x, h] points")
        for index, (x, h) in enumerate(value):
            if h <= 0:
                raise ValueError(f"point {index}: depth must be > 0 (got {h:g}); the model has no dry land")
            if index and x <= value[index - 1][0]:
                raise ValueError(f"point {index}: x must increase (got {x:g} after {value[index - 1][0]:g})")
        return value

    @model_validator(mode="after")
    def _enough_cells(self) -> BoussinesqConfig:
        if (self.x_max - self.x_min) / self.cell_size < MIN_CELLS:
            raise SceneValueError("boussinesq.cell_size", f"must give at least {MIN_CELLS} cells between x_min "
                                  f"and x_max (got {self.cell_size:g} for {self.x_max - self.x_min:g} m)")
        cells = (self.x_max - self.x_min) / self.cell_size
        if not cells <= limits.MAX_WAVE_CELLS:
            raise SceneValueError("boussinesq.cell_size", f"gives {cells:.3g} cells between x_min and x_max, more "
                                  f"than the {limits.MAX_WAVE_CELLS:.3g} one run may build (got {self.cell_size:g} "
                                  f"for {self.x_max - self.x_min:g} m)")
        if self.sponge_left + self.sponge_right >= self.x_max - self.x_min:
            raise SceneValueError("boussinesq.sponge_right", "the sponges fill the whole wave grid")
        if self.breaking_final >= self.breaking_onset:
            raise SceneValueError("boussinesq.breaking_final", "must be < breaking_onset")
        return self

    def profile(self) -> list[list[float]]:
        """(x, h) points of the still-water depth."""
        return self.bathymetry or [[self.x_min, self.depth], [self.x_max, self.depth]]


class _WaveMaker(SceneModel):
    kind: str
    x: float = Field(description="Centre of the source (solitary, initial: the crest) [m].")


class RegularWaveMaker(_WaveMaker):
    """``[[wave_maker]] kind = "regular"``: an internal source radiating regular waves both ways."""

    kind: Literal["regular"] = Field("regular", description="Wave-maker type.")
    height: float = Field(gt=0, description="Wave height H [m] radiated to each side.")
    period: float = Field(gt=0, description="Wave period T [s].")
    width: float = Field(0.4, gt=0, le=2, description="Source width delta in wavelengths: beta_s = 80/(delta L)^2 [-].")
    ramp: float = Field(3.0, ge=0, description="Start-up ramp length in periods [-].")


class IrregularWaveMaker(_WaveMaker):
    """``[[wave_maker]] kind = "irregular"``: a seeded JONSWAP sea from an internal source."""

    kind: Literal["irregular"] = Field("irregular", description="Wave-maker type.")
    significant_height: float = Field(gt=0, description="H_m0 = 4 sqrt(m0) of the generated band [m].")
    peak_period: float = Field(gt=0, description="Peak period T_p [s].")
    gamma: float = Field(3.3, ge=1, description="Peak enhancement factor [-].")
    seed: int = Field(0, ge=0, description="Seed of the random phases [-].")
    components: int = Field(200, ge=1, le=5000, description="Number of frequency components [-].")
    frequency_min: float = Field(0.5, gt=0, description="Lowest frequency of the band, in units of f_p [-].")
    frequency_max: float = Field(2.5, gt=0, description="Highest frequency of the band, in units of f_p [-].")
    width: float = Field(0.4, gt=0, le=2, description="Source width in peak wavelengths [-].")
    ramp: float = Field(3.0, ge=0, description="Start-up ramp length in peak periods [-].")

    @field_validator("frequency_max")
    @classmethod
    def _band(cls, value: float, info: ValidationInfo) -> float:
        low = info.data.get("frequency_min")
        if low is not None and value <= low:
            raise ValueError(f"must be > frequency_min = {low:g} (got {value:g})")
        return value


class SolitaryWaveMaker(_WaveMaker):
    """``[[wave_maker]] kind = "solitary"``: a solitary wave running towards +x, as an initial condition
    (crest at ``x`` at t = 0, exact permanent-form discharge P = c eta) or made by a narrow source at ``x``."""

    kind: Literal["solitary"] = Field("solitary", description="Wave-maker type.")
    height: float = Field(gt=0, description="Height H [m] above the still water.")
    generation: Literal["initial", "source"] = Field("initial", description="Initial condition or source.")
    crest_time: float = Field(0.0, ge=0, description="Source only: when the crest leaves the source [s]; 0 = when "
                              "the source has ramped from 0.1 % of H.")
    width: float = Field(0.0, ge=0, description="Source only: Gaussian width 1/sqrt(beta_s) [m]; 0 = 0.3 h.")


WaveMaker = Annotated[Union[RegularWaveMaker, IrregularWaveMaker, SolitaryWaveMaker], Field(discriminator="kind")]


def maker_period(maker) -> float | None:
    """The period of a regular wave maker, the peak period of an irregular one, ``None`` for a solitary wave [s]."""
    return getattr(maker, "period", None) or getattr(maker, "peak_period", None)


class InterfaceConfig(SceneModel):
    """``[interface]``: the two-way piston interface between the wave model's right end (x_I = boussinesq.x_max)
    and the MPS domain (docs/physics.md §9): the Boussinesq discharge there moves a piston of wall particles, the
    MPS surface beside the piston is the wave model's boundary elevation."""

    mode: Literal["two_way", "one_way"] = Field("two_way", description="two_way: the MPS surface beside the "
                                                "piston is the wave model's end elevation, so that waves reflected "
                                                "in the MPS domain leave offshore; one_way: the wave model's end "
                                                "absorbs passively and the piston absorbs the reflected wave "
                                                "actively (docs/physics.md §9.3).")
    exchange_interval: float = Field(0.005, gt=0, description="Boussinesq step between exchanges [s]; the wave "
                                     "model's dt is the smaller of this and its Courant limit. Below T/100.")
    level_offset: float = Field(3.0, ge=0, description="Distance from the piston face to the strip where the MPS "
                                "surface is measured, in l0 [-]; 3 puts the strip beyond the reach of the piston's "
                                "wall particles at the default Laplacian radius (r_e = 3.1 l0 from their centres, "
                                "0.5 l0 behind the face; a larger radius wants a larger offset), whose layer biased "
                                "the measured surface (docs/validation/coupling.md §7e).")
    level_width: float = Field(6.0, ge=2, description="Width of that strip in l0; the elevation is the water's "
                               "depth there (its particles weighted by a hat over the strip) less the still depth [-].")
    absorption_period: float = Field(0.0, ge=0, description="Wave period whose phase speed c the open end and the "
                                     "piston's absorption use to let waves out [s]; 0 = the longest wave-maker "
                                     "period (the long-wave speed sqrt(g h) without one).")
    reinject: bool = Field(True, description="Put the water that leaves the MPS domain (drains, open sides) back "
                           "beside the piston, a column at a time, so that the piston does not march landward.")
    max_stroke: float = Field(0.3, gt=0, description="Largest piston travel from its start either way [m]; a "
                              "piston beyond it stops the run. The domain must reach that far seaward.")
