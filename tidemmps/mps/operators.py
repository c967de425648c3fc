"""Pointwise MPS building blocks (``@ti.func``), composed by the kernels.

Notation: ``re`` effective radius [m]; ``w`` the Koshizuka–Oka (1996) weight ``re/r − 1``;
kinds ``FLUID = 0``, ``WALL = 1``, ``DUMMY = 2``; surface flags ``UNKNOWN = 0`` (pressure solved),
``SURFACE = 1`` (Dirichlet p = 0), ``EXCLUDED = 2`` (dummy: in number density only).
"""

import taichi as ti

from tidemmps.geometry.lattice import DUMMY, FLUID, WALL  # noqa: F401  (one definition of the kind codes)

UNKNOWN, SURFACE, EXCLUDED = 0, 1, 2


@ti.func
def weight(r, re):
    """w(r) = re/r − 1 for 0 < r < re, else 0 (Koshizuka & Oka 1996)."""
    w = 0.0
    if 0.0 < r < re:
        w = re / r - 1.0
    return w
