"""Linear dispersion of the modified Boussinesq equations (Madsen & Sørensen 1992) and of Airy waves.

Flat bed, small amplitude: ω² = g h k² (1 + β (kh)²) / (1 + (β + 1/3) (kh)²); with β = 1/15 this is the [2/2]
Padé approximant of Airy's ω² = g k tanh(kh) (docs/physics.md §8.2). ω(k) increases monotonically for β ≥ 0, so
every frequency has one wavenumber.
"""

from __future__ import annotations

import math

from scipy.optimize import brentq

MADSEN_SORENSEN_BETA = 1.0 / 15.0


def _ratio(q: float, beta: float) -> float:
    """c² / (g h) as a function of q = kh."""
    return (1.0 + beta * q * q) / (1.0 + (beta + 1.0 / 3.0) * q * q)


def angular_frequency(k: float, depth: float, gravity: float, beta: float = MADSEN_SORENSEN_BETA) -> float:
    """ω [rad/s] of the model for wavenumber k [1/m] in still-water depth ``depth`` [m]."""
    return k * math.sqrt(gravity * depth * _ratio(k * depth, beta))


def phase_speed(k: float, depth: float, gravity: float, beta: float = MADSEN_SORENSEN_BETA) -> float:
    """c = ω/k [m/s] of the model."""
    return math.sqrt(gravity * depth * _ratio(k * depth, beta))


def group_speed(k: float, depth: float, gravity: float, beta: float = MADSEN_SORENSEN_BETA) -> float:
    """c_g = dω/dk [m/s] of the model: √(gh) (√F + q F'(q) / (2√F)), F = c²/gh, F' = −(2/3) q / (1 + (β+1/3) q²)²."""
    q = k * depth
    f = _ratio(q, beta)
    df = -(2.0 / 3.0) * q / (1.0 + (beta + 1.0 / 3.0) * q * q) ** 2
    return math.sqrt(gravity * depth) * (math.sqrt(f) + q * df / (2.0 * math.sqrt(f)))


def wavenumber(omega: float, depth: float, gravity: float, beta: float = MADSEN_SORENSEN_BETA) -> float:
    """The model's k [1/m] for angular frequency ``omega`` [rad/s] (root of ω(k) = omega)."""
    if omega <= 0.0:
        raise ValueError(f"angular frequency must be > 0 (got {omega:g})")
    shallow = omega / math.sqrt(gravity * depth)  # k of the non-dispersive long wave: a lower bound
    high = shallow
    while angular_frequency(high, depth, gravity, beta) < omega:
        high *= 2.0
    return brentq(lambda k: angular_frequency(k, depth, gravity, beta) - omega, 0.5 * shallow, high,
                  xtol=1e-14 * high, rtol=1e-14)


def airy_phase_speed(k: float, depth: float, gravity: float) -> float:
    """Linear (Airy) phase speed √(g tanh(kh) / k) [m/s]."""
    return math.sqrt(gravity * math.tanh(k * depth) / k)


def airy_wavenumber(omega: float, depth: float, gravity: float) -> float:
    """Airy k [1/m] for ω [rad/s]: root of ω² = g k tanh(kh)."""
    high = max(omega / math.sqrt(gravity * depth), omega * omega / gravity) * 2.0
    return brentq(lambda k: gravity * k * math.tanh(k * depth) - omega * omega, 1e-12 * high, high,
                  xtol=1e-14 * high, rtol=1e-14)
