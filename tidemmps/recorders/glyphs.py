"""The load glyphs drawn on blocks, in the rerun recording and in the window alike: one force scale and one torque
scale per run (1-2-5 values, stated to the user) and the torque arc's geometry, in world metres. Plain NumPy: the
window (``tidemmps.window``) uses it without importing rerun.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tidemmps.contract.run_info import RunInfo

QUARTER_TURN_DEG = 90.0
ARC_POINTS = 33                 # points along a torque arc (the arrowhead's three follow)
ARC_START_DEG = 90.0            # the arc starts straight above the centroid
MAX_SWEEP_DEG = 330.0           # larger torques draw this sweep (the label gives the value)
ARROWHEAD_FRACTION = 0.3        # arrowhead length / arc radius
ARC_RADIUS_FRACTION = 0.5       # arc radius / the block's longest side


def nice_125(value: float) -> float:
    """The value of the 1-2-5 sequence (…, 0.1, 0.2, 0.5, 1, 2, 5, 10, …) nearest to ``value`` > 0 on a log scale."""
    if not value > 0.0 or not math.isfinite(value):
        raise ValueError(f"a 1-2-5 value needs a positive finite number, got {value!r}")
    exponent = math.floor(math.log10(value))
    mantissa = value / 10.0**exponent
    best = min((1, 2, 5, 10), key=lambda m: abs(math.log10(mantissa / m)))
    return float(f"{best}e{exponent}")


@dataclass(frozen=True)
class LoadScales:
    """How the load glyphs are drawn in one run: ``force`` [m per N/m] arrow length per force, ``torque``
    [deg per N m/m] arc sweep per torque; ``reference_force`` [N/m] (ρ g × the mean block area in water, else the
    mean block weight), ``block_size`` [m] (the mean longest side) they were chosen from, and ``unit_length`` [m],
    the power of ten the legend names (``1 cm = 5 N/m``)."""

    force: float
    torque: float
    reference_force: float
    block_size: float
    unit_length: float

    @property
    def force_per_unit_length(self) -> float:
        """The force [N/m] an arrow of ``unit_length`` stands for."""
        return self.unit_length / self.force


def block_size(spec) -> float:
    return float(np.ptp(np.asarray(spec.outline, float), axis=0).max())


def load_scales(info: RunInfo) -> LoadScales:
    """One force scale and one torque scale per run, both 1-2-5 values: the force ρ g × the mean block area (the
    buoyancy of a mean block; without water the mean block weight) draws about as long as the mean block size,
    and that force times half the block size (a buoyancy off the centroid by half a block) sweeps about 90°."""
    size = float(np.mean([block_size(spec) for spec in info.blocks]))
    if info.water_density > 0.0:
        area = float(np.mean([spec.mass / spec.density for spec in info.blocks]))
        reference = info.water_density * info.gravity * area
    else:
        reference = float(np.mean([spec.mass for spec in info.blocks])) * info.gravity
    reference = max(reference, 1e-12)
    force = nice_125(size / reference)
    torque = nice_125(QUARTER_TURN_DEG / (reference * 0.5 * size))
    unit_length = 10.0 ** round(math.log10(size / 4.0))
    return LoadScales(force, torque, reference, size, float(f"{unit_length:.0e}"))


def torque_arc(center, radius: float, sweep_deg: float) -> np.ndarray:
    """A torque glyph around ``center`` (x, z) [m]: ``ARC_POINTS`` points on a circle of ``radius`` from straight
    above the centre through ``sweep_deg`` (counter-clockwise positive, clipped to ±``MAX_SWEEP_DEG``), then an
    arrowhead at the end (wing, tip, wing) pointing along the sweep; a zero sweep collapses to one point."""
    sweep = float(np.clip(sweep_deg, -MAX_SWEEP_DEG, MAX_SWEEP_DEG))
    phi = np.radians(ARC_START_DEG + np.linspace(0.0, sweep, ARC_POINTS))
    arc = np.asarray(center, float) + radius * np.column_stack([np.cos(phi), np.sin(phi)])
    end, radial = arc[-1], np.array([np.cos(phi[-1]), np.sin(phi[-1])])
    along = math.copysign(1.0, sweep) * np.array([-radial[1], radial[0]]) if sweep else np.zeros(2)
    head = min(ARROWHEAD_FRACTION * radius, 0.5 * radius * abs(math.radians(sweep)))
    wings = [end - head * along + 0.6 * head * radial, end - head * along - 0.6 * head * radial]
    return np.vstack([arc, wings[0], end, wings[1]])
