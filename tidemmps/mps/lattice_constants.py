"""Reference number density n0 and Laplacian normalisation λ, summed on the initial square lattice.

Koshizuka & Oka (1996): ``w(r) = r_e/r − 1`` for ``0 < r < r_e``;
``n0 = Σ_{j≠i} w(r_ij)``, ``λ = Σ r_ij² w(r_ij) / Σ w(r_ij)`` for an interior particle of the initial lattice
(docs/physics.md §1.1 — the lattice values, not the continuous ``r_e²/6``); ``n0_s``, the lattice sum of the smooth
weight of ``mps.source_weight = "smooth"`` (§2.9); and the second moment Σ r² w_L of the weight of the higher-order
Laplacian of ``mps.laplacian = "higher_order"``, w_L = 3 r_e/r³ (Khayyer & Gotoh 2010; §2.3), which normalises it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def weight(r: np.ndarray, re: float) -> np.ndarray:
    """MPS weight ``r_e/r − 1`` inside the radius, 0 outside and at r = 0."""
    r = np.asarray(r, dtype=float)
    out = np.zeros_like(r)
    inside = (r > 0.0) & (r < re)
    out[inside] = re / r[inside] - 1.0
    return out


def higher_order_weight(r: np.ndarray, re: float) -> np.ndarray:
    """The weight of the higher-order Laplacian, ∂²w/∂r² + (1/r) ∂w/∂r = 3 r_e/r³ in 2-D inside the radius, 0
    outside and at r = 0 (``operators.laplacian_weight``)."""
    r = np.asarray(r, dtype=float)
    out = np.zeros_like(r)
    inside = (r > 0.0) & (r < re)
    out[inside] = 3.0 * re / r[inside] ** 3
    return out


def smooth_weight(r: np.ndarray, h: float) -> np.ndarray:
    """The smooth weight of ``mps.source_weight = "smooth"``: (1 − r/h)⁴ (1 + 4 r/h) inside h, 0 outside and at r = 0
    (``operators.smooth_weight``)."""
    q = np.asarray(r, dtype=float) / h
    return np.where((q > 0.0) & (q < 1.0), (1.0 - q) ** 4 * (1.0 + 4.0 * q), 0.0)


@dataclass(frozen=True)
class LatticeConstants:
    """n0 [-] and λ [m²] for one effective radius ``re`` [m] on a lattice of spacing ``l0`` [m]."""

    re: float
    n0: float
    lam: float
    neighbours: int
    n0_smooth: float  # the lattice sum of ``smooth_weight`` of the same radius [-]
    higher_order_moment: float  # Σ r² w_L of ``higher_order_weight`` of the same radius [-]

    def laplacian_coefficient(self, laplacian: str) -> float:
        """2d / Σ_j r_j² w(r_j) on the lattice ([1/m²] for "ko96", whose weight is dimensionless; [-] for
        "higher_order", whose weight is in 1/m²): the factor that makes Σ_j w (φ_j − φ_i) times it exact for
        quadratic φ on the lattice. KO96's is 2d/(λ n0)."""
        moment = self.higher_order_moment if laplacian == "higher_order" else self.lam * self.n0
        return 2 * 2 / moment


def lattice_constants(radius: float, l0: float) -> LatticeConstants:
    """Constants for ``re = radius · l0`` (radius in spacings)."""
    reach = int(np.ceil(radius)) + 1
    i, k = np.meshgrid(np.arange(-reach, reach + 1), np.arange(-reach, reach + 1), indexing="ij")
    r = np.hypot(i, k).ravel() * l0
    re = radius * l0
    w = weight(r, re)
    n0 = float(w.sum())
    lam = float((r**2 * w).sum() / n0)
    return LatticeConstants(re=re, n0=n0, lam=lam, neighbours=int(np.count_nonzero(w)),
                            n0_smooth=float(smooth_weight(r, re).sum()),
                            higher_order_moment=float((r**2 * higher_order_weight(r, re)).sum()))
