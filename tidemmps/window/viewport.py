"""World (x, z) [m] to the window's unit square and back, with equal scales on both axes.

The world rectangle is fitted, centred, into the part of the window given to it (``area``, in unit-square
coordinates, origin bottom left, z up: the orientation of ti.GUI)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Viewport:
    """``bounds`` (x0, x1, z0, z1) [m] shown in ``area`` (u0, u1, v0, v1) of a window of ``size`` (width, height)
    pixels."""

    bounds: tuple[float, float, float, float]
    size: tuple[int, int]
    area: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0)

    @property
    def pixels_per_metre(self) -> float:
        x0, x1, z0, z1 = self.bounds
        u0, u1, v0, v1 = self.area
        width, height = self.size
        return min((u1 - u0) * width / (x1 - x0), (v1 - v0) * height / (z1 - z0))

    def _origin(self) -> tuple[float, float]:
        """Pixel position of the world point (x0, z0)."""
        x0, x1, z0, z1 = self.bounds
        u0, u1, v0, v1 = self.area
        width, height = self.size
        s = self.pixels_per_metre
        return (u0 * width + 0.5 * ((u1 - u0) * width - s * (x1 - x0)),
                v0 * height + 0.5 * ((v1 - v0) * height - s * (z1 - z0)))

    def to_screen(self, xz) -> np.ndarray:
        """Unit-square coordinates of world points ``xz`` [..., 2] m."""
        xz = np.asarray(xz, dtype=np.float64)
        ox, oz = self._origin()
        s = self.pixels_per_metre
        x0, _, z0, _ = self.bounds
        pixels = np.stack([ox + s * (xz[..., 0] - x0), oz + s * (xz[..., 1] - z0)], axis=-1)
        return pixels / np.asarray(self.size, dtype=np.float64)

    def to_world(self, uv) -> np.ndarray:
        """World points [m] of unit-square coordinates ``uv`` [..., 2] (a click)."""
        uv = np.asarray(uv, dtype=np.float64)
        ox, oz = self._origin()
        s = self.pixels_per_metre
        x0, _, z0, _ = self.bounds
        pixels = uv * np.asarray(self.size, dtype=np.float64)
        return np.stack([x0 + (pixels[..., 0] - ox) / s, z0 + (pixels[..., 1] - oz) / s], axis=-1)

    def vector_to_screen(self, vector) -> np.ndarray:
        """Unit-square components of world vectors [..., 2] m (arrows)."""
        return np.asarray(vector, dtype=np.float64) * self.pixels_per_metre / np.asarray(self.size, dtype=np.float64)
