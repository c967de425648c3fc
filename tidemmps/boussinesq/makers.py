"""Wave makers: the internal Gaussian mass source of docs/physics.md §8.4, and the solitary-wave initial condition.

A source adds S(x, t) = G(x) s(t) to the continuity equation, G(x) = exp(−β_s (x − x_s)²). For a model whose
continuity equation is η_t + P_x = S, a component s(t) = D sin(ωt) radiates a wave of amplitude
a = D Ĝ(k) / (2 c_g) to each side, Ĝ(k) = Σ_i Δx G(x_i) cos(k (x_i − x_s)) (the discrete Fourier transform of the
source on the grid), with k and c_g from the model's own dispersion relation at the source depth. So
D = 2 a c_g / Ĝ(k). β_s = 80 / (δ L)² for a source width δ (in wavelengths L of the carrier).

Periodic sources start with a ramp r(t) = (1 − cos(π t / t_ramp)) / 2 over t_ramp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tidemmps.boussinesq import dispersion
from tidemmps.boussinesq.grid import WaveGrid


@dataclass(frozen=True, eq=False)
class SourceComponent:
    amplitude: float   # a [m], radiated to each side
    omega: float       # ω [rad/s]
    phase: float       # φ [rad]
    strength: float    # D [m/s]
    wavenumber: float  # k [1/m] (model, at the source depth)


class GaussianSource:
    """S(x, t) = G(x) r(t) Σ_c D_c sin(ω_c t + φ_c) on the cells of ``grid``; ``profile`` = G at the cell centres."""

    def __init__(self, grid: WaveGrid, x: float, beta_s: float, components: list[SourceComponent], ramp: float):
        self.x, self.beta_s, self.components, self.ramp = x, beta_s, components, ramp
        self.profile = np.exp(-beta_s * (grid.x - x) ** 2)
        self._strength = np.array([c.strength for c in components])
        self._omega = np.array([c.omega for c in components])
        self._phase = np.array([c.phase for c in components])

    def amplitude_at(self, t: float) -> float:
        """s(t) [m/s]: ramped sum of the components."""
        if t <= 0.0:
            return 0.0
        ramp = 0.5 * (1.0 - math.cos(math.pi * t / self.ramp)) if t < self.ramp else 1.0
        return ramp * float(np.dot(self._strength, np.sin(self._omega * t + self._phase)))

    def rate(self, t: float) -> np.ndarray:
        """S(x_i, t) [m/s] at the cell centres."""
        return self.amplitude_at(t) * self.profile


def source_transform(grid: WaveGrid, x: float, beta_s: float, k: float) -> float:
    """Ĝ(k) = Σ Δx exp(−β_s (x_i − x)²) cos(k (x_i − x)) [m]."""
    offset = grid.x - x
    return float(grid.cell_size * np.sum(np.exp(-beta_s * offset**2) * np.cos(k * offset)))


def source_width_parameter(width: float, wavelength: float) -> float:
    """β_s = 80 / (δ L)² [1/m²]."""
    return 80.0 / (width * wavelength) ** 2


def component(grid: WaveGrid, x: float, beta_s: float, amplitude: float, omega: float, phase: float,
              gravity: float, beta: float) -> SourceComponent:
    h = grid.depth_at(x)
    k = dispersion.wavenumber(omega, h, gravity, beta)
    transform = source_transform(grid, x, beta_s, k)
    if transform <= 1e-6 * grid.cell_size:
        raise ValueError(f"the source is too wide for the wave of period {2 * math.pi / omega:.3g} s "
                         "(its transform vanishes); lower the width")
    strength = 2.0 * amplitude * dispersion.group_speed(k, h, gravity, beta) / transform
    return SourceComponent(amplitude, omega, phase, strength, k)


def regular_source(grid: WaveGrid, x: float, height: float, period: float, width: float, ramp_periods: float,
                   gravity: float, beta: float) -> GaussianSource:
    """Regular waves of height H and period T radiated both ways from x."""
    omega = 2.0 * math.pi / period
    k = dispersion.wavenumber(omega, grid.depth_at(x), gravity, beta)
    beta_s = source_width_parameter(width, 2.0 * math.pi / k)
    parts = [component(grid, x, beta_s, 0.5 * height, omega, 0.0, gravity, beta)]
    return GaussianSource(grid, x, beta_s, parts, ramp_periods * period)


def jonswap_density(f: np.ndarray, peak_period: float, gamma: float) -> np.ndarray:
    """The shape of the JONSWAP variance density S(f) (σ = 0.07 below the peak, 0.09 above), unscaled."""
    fp = 1.0 / peak_period
    sigma = np.where(f <= fp, 0.07, 0.09)
    return f**-5.0 * np.exp(-1.25 * (fp / f) ** 4) * gamma ** np.exp(-((f - fp) ** 2) / (2.0 * sigma**2 * fp**2))


def irregular_source(grid: WaveGrid, x: float, significant_height: float, peak_period: float, gamma: float,
                     seed: int, count: int, f_min: float, f_max: float, width: float, ramp_periods: float,
                     gravity: float, beta: float) -> GaussianSource:
    """A seeded JONSWAP sea: ``count`` components equally spaced in [f_min, f_max] × f_p with random phases, the
    spectrum scaled so that its H_m0 = 4 √m0 equals ``significant_height`` over that band."""
    fp = 1.0 / peak_period
    df = (f_max - f_min) * fp / count
    f = (f_min * fp) + (np.arange(count) + 0.5) * df
    density = jonswap_density(f, peak_period, gamma)
    density *= (significant_height / 4.0) ** 2 / (np.sum(density) * df)
    amplitude = np.sqrt(2.0 * density * df)
    phase = np.random.default_rng(seed).uniform(0.0, 2.0 * math.pi, count)
    kp = dispersion.wavenumber(2.0 * math.pi * fp, grid.depth_at(x), gravity, beta)
    beta_s = source_width_parameter(width, 2.0 * math.pi / kp)
    parts = [component(grid, x, beta_s, a, 2.0 * math.pi * fi, p, gravity, beta)
             for a, fi, p in zip(amplitude, f, phase)]
    return GaussianSource(grid, x, beta_s, parts, ramp_periods * peak_period)


def solitary_celerity(height: float, depth: float, gravity: float) -> float:
    """c = √(g (h + H)) [m/s] (Rayleigh)."""
    return math.sqrt(gravity * (depth + height))


def solitary_wavenumber(height: float, depth: float) -> float:
    """K = √(3H / (4h³)) [1/m] of η = H sech²(K (x − ct))."""
    return math.sqrt(3.0 * height / (4.0 * depth**3))


def solitary_profile(x: np.ndarray, crest: float, height: float, depth: float) -> np.ndarray:
    """η(x) = H sech²(K (x − crest)) [m]."""
    return height / np.cosh(solitary_wavenumber(height, depth) * (x - crest)) ** 2


def solitary_initial(grid: WaveGrid, crest: float, height: float, gravity: float, half_step: float):
    """(η at t = 0 on the cells, P at t = Δt/2 on the faces) of a solitary wave running towards +x.

    A wave of permanent form η(x − ct) satisfies η_t + P_x = 0 with P = c η exactly, so P is c η, taken half a
    step ahead (the staggering of the scheme); end walls keep P = 0.
    """
    h = grid.depth_at(crest)
    c = solitary_celerity(height, h, gravity)
    eta = solitary_profile(grid.x, crest, height, h)
    discharge = c * solitary_profile(grid.x_faces, crest + c * half_step, height, h)
    discharge[0] = discharge[-1] = 0.0
    return eta, discharge


class SolitarySource:
    """A solitary wave made by the source: s(t) = 2 c η_s(t) / Ĝ(0), η_s(t) = H sech²(K c (t − t_c)), the
    long-wave limit of D = 2 a c_g / Ĝ(k) (half the injected volume flux goes each way). The source is narrow
    (``width`` [m] = 1/√β_s) so that Ĝ(k) ≈ Ĝ(0) over the wave's spectrum; ``crest_time`` t_c is when the crest
    leaves the source."""

    def __init__(self, grid: WaveGrid, x: float, height: float, width: float, crest_time: float, gravity: float):
        h = grid.depth_at(x)
        self.x, self.beta_s = x, 1.0 / width**2
        self.profile = np.exp(-self.beta_s * (grid.x - x) ** 2)
        self.height, self.crest_time = height, crest_time
        self.celerity = solitary_celerity(height, h, gravity)
        self._rate = self.celerity * solitary_wavenumber(height, h)
        self._scale = 2.0 * self.celerity / float(grid.cell_size * self.profile.sum())

    def amplitude_at(self, t: float) -> float:
        """s(t) [m/s]."""
        return self._scale * self.height / math.cosh(self._rate * (t - self.crest_time)) ** 2

    def rate(self, t: float) -> np.ndarray:
        return self.amplitude_at(t) * self.profile


# A solitary source starts when sech²(K c (t − t_c)) = 1e-3, i.e. K c t_c = arccosh(√1000).
SOLITARY_START_FRACTION = 1e-3


def solitary_start_delay(height: float, depth: float, gravity: float) -> float:
    """Time from a source at SOLITARY_START_FRACTION of H to the crest [s]."""
    rate = solitary_celerity(height, depth, gravity) * solitary_wavenumber(height, depth)
    return math.acosh(math.sqrt(1.0 / SOLITARY_START_FRACTION)) / rate
