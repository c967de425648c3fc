"""The staggered 1-D grid: η at cell centres x_i, the line discharge P at faces; still-water depth h(x).

Cell i (0 ≤ i < N) lies between faces i and i + 1; face 0 and face N are the reflecting end walls (P = 0 there).
The depth is given at both cell centres and faces (the momentum equation lives on faces), from a piecewise-linear
profile of (x, h) points.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, eq=False)
class WaveGrid:
    x_min: float            # [m] left wall
    cell_size: float        # Δx [m]
    depth: np.ndarray       # [N] still-water depth at cell centres [m]
    depth_faces: np.ndarray  # [N + 1] still-water depth at faces [m]

    @property
    def cells(self) -> int:
        return len(self.depth)

    @property
    def x(self) -> np.ndarray:
        """Cell centres [m]."""
        return self.x_min + (np.arange(self.cells) + 0.5) * self.cell_size

    @property
    def x_faces(self) -> np.ndarray:
        """Faces [m]; the first and last are the end walls."""
        return self.x_min + np.arange(self.cells + 1) * self.cell_size

    @property
    def x_max(self) -> float:
        return self.x_min + self.cells * self.cell_size

    def depth_at(self, x: float) -> float:
        """Still-water depth [m] at x, linear between cell centres."""
        return float(np.interp(x, self.x, self.depth))

    def slope_faces(self) -> np.ndarray:
        """dh/dx at the interior faces 1 … N−1 (centred difference of the cell depths) [-]."""
        return np.diff(self.depth) / self.cell_size


def grid_from_profile(x_min: float, x_max: float, cell_size: float, profile: np.ndarray) -> WaveGrid:
    """A grid of round((x_max − x_min)/Δx) cells; ``profile`` [k, 2] holds (x, h) points, linear in between and
    constant beyond its ends."""
    cells = max(1, int(round((x_max - x_min) / cell_size)))
    profile = np.asarray(profile, dtype=np.float64).reshape(-1, 2)
    faces = x_min + np.arange(cells + 1) * cell_size
    centres = 0.5 * (faces[:-1] + faces[1:])
    return WaveGrid(x_min, cell_size, np.interp(centres, profile[:, 0], profile[:, 1]),
                    np.interp(faces, profile[:, 0], profile[:, 1]))
