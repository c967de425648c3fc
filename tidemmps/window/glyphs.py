"""The scales of the load glyphs drawn on blocks, one per run, stated on screen.

A force arrow is ``force_scale`` metres long per N/m. The scale is chosen so that the weight of the water a mean
block displaces, ρ g A (A the mean outline area), is drawn as long as the block's size √A, rounded down to a
1–2–5 step so that it reads as a round number. A torque arc sweeps 90° per ρ g A √A (the same reference force at
a lever of one block size): counter-clockwise for a positive (z-up, counter-clockwise-positive) torque.
"""

from __future__ import annotations

import math

import numpy as np

TORQUE_ARC_DEG = 90.0  # sweep of the torque arc per reference torque
TORQUE_ARC_MAX_DEG = 330.0  # larger torques are drawn at this sweep (the read-out gives the number)


def outline_area(outline) -> float:
    """Area [m²] of a closed polygon given by its vertices [k, 2] (shoelace formula)."""
    x, z = np.asarray(outline, dtype=np.float64).T
    return 0.5 * abs(float(np.dot(x, np.roll(z, -1)) - np.dot(z, np.roll(x, -1))))


def round_down_125(value: float) -> float:
    """The largest of 1, 2 or 5 × 10^k not above ``value`` (> 0)."""
    if not value > 0:
        raise ValueError(f"a scale must be positive, got {value}")
    decade = 10.0 ** math.floor(math.log10(value))
    return max(step * decade for step in (1.0, 2.0, 5.0) if step * decade <= value * (1 + 1e-12))


def reference_force(outlines, density: float, gravity: float) -> tuple[float, float]:
    """(ρ g A [N/m], √A [m]) of the mean block outline area A."""
    area = float(np.mean([outline_area(outline) for outline in outlines]))
    return density * gravity * area, math.sqrt(area)


def force_scale(outlines, density: float, gravity: float) -> float:
    """Arrow length [m] per N/m: ρ g A drawn as long as √A, rounded down to a 1-2-5 value."""
    force, size = reference_force(outlines, density, gravity)
    return round_down_125(size / force)


def torque_sweep_deg(torque, outlines, density: float, gravity: float) -> np.ndarray:
    """The arc's signed sweep [deg] for torques [N m/m]: 90° per ρ g A √A, clipped at ±330°."""
    force, size = reference_force(outlines, density, gravity)
    sweep = np.asarray(torque, dtype=np.float64) / (force * size) * TORQUE_ARC_DEG
    return np.clip(sweep, -TORQUE_ARC_MAX_DEG, TORQUE_ARC_MAX_DEG)
