"""Uniform-grid cell list with a counting sort, and fixed-capacity neighbour lists.

The grid covers a box (the domain plus its wall layers); particles outside it are clamped into the border
cells, so they are still found (escape is detected elsewhere). Within each cell particle indices are sorted,
so the neighbour order — and every floating-point sum over neighbours — is the same on every run.

``neighbors[i, k]`` for ``k < neighbor_count[i]``: indices of all particles ``j ≠ i`` with ``|x_j − x_i| < radius``.
"""


import numpy as np
import taichi as ti

from tidemmps.errors import SimulationError


@ti.data_oriented
class CellList:
    def __init__(self, capacity: int, lower: tuple[float, float], upper: tuple[float, float],
                 radius: float, max_neighbors: int):
        self.radius = radius
        self.max_neighbors = max_neighbors
        self.lower = ti.Vector([float(lower[0]), float(lower[1])])
        self.cell_size = radius
        self.nx = max(1, int(np.ceil((upper[0] - lower[0]) / radius)))
        self.nz = max(1, int(np.ceil((upper[1] - lower[1]) / radius)))
        cells = self.nx * self.nz
        self.cell_count = ti.field(ti.i32, cells)
        self.cell_start = ti.field(ti.i32, cells + 1)
        self.cell_of = ti.field(ti.i32, capacity)
        self.rank = ti.field(ti.i32, capacity)
        self.sorted = ti.field(ti.i32, capacity)
        self.neighbors = ti.field(ti.i32, (capacity, max_neighbors))
        self.neighbor_count = ti.field(ti.i32, capacity)

    @ti.func
    def cell_coords(self, x):
        c = ti.cast(ti.floor((x - self.lower) / self.cell_size), ti.i32)
        return ti.Vector([ti.math.clamp(c[0], 0, self.nx - 1), ti.math.clamp(c[1], 0, self.nz - 1)])

    @ti.func
    def neighbor_cell(self, cc, dx, dz) -> ti.i32:
        """Index of the cell at offset (dx, dz) from cell coordinates ``cc``, or -1 outside the grid."""
        c = -1
        cx, cz = cc[0] + dx, cc[1] + dz
        if 0 <= cx < self.nx and 0 <= cz < self.nz:
            c = cx * self.nz + cz
        return c

    @ti.kernel
    def _count(self, x: ti.template(), n: ti.i32):
        for c in self.cell_count:
            self.cell_count[c] = 0
        for i in range(n):
            cc = self.cell_coords(x[i])
            c = cc[0] * self.nz + cc[1]
            self.cell_of[i] = c
            self.rank[i] = ti.atomic_add(self.cell_count[c], 1)

    @ti.kernel
    def _scan_scatter(self, n: ti.i32):
        self.cell_start[0] = 0
        ti.loop_config(serialize=True)
        for c in range(self.nx * self.nz):
            self.cell_start[c + 1] = self.cell_start[c] + self.cell_count[c]
        for i in range(n):
            self.sorted[self.cell_start[self.cell_of[i]] + self.rank[i]] = i
        for c in range(self.nx * self.nz):  # insertion sort: deterministic order within a cell
            begin, end = self.cell_start[c], self.cell_start[c + 1]
            for a in range(begin + 1, end):
                key = self.sorted[a]
                b = a - 1
                while b >= begin and self.sorted[b] > key:
                    self.sorted[b + 1] = self.sorted[b]
                    b -= 1
                self.sorted[b + 1] = key

    @ti.func
    def fold_stencil(self, point, visit: ti.template(), data: ti.template(), i, acc):
        """acc ← visit(data, point, i, j, acc) for every particle j in the 3 × 3 cells around ``point`` (the cell
        walk every neighbour search uses), cell by cell and in index order within a cell."""
        cc = self.cell_coords(point)
        for dx, dz in ti.ndrange((-1, 2), (-1, 2)):
            c = self.neighbor_cell(cc, dx, dz)
            if c >= 0:
                for s in range(self.cell_start[c], self.cell_start[c + 1]):
                    acc = visit(data, point, i, self.sorted[s], acc)
        return acc

    @ti.func
    def _visit_within_radius(self, x: ti.template(), point, i, j, count):
        d = x[j] - point
        if j != i and d.dot(d) < self.radius * self.radius:
            if count < self.max_neighbors:
                self.neighbors[i, count] = j
            count += 1
        return count

    @ti.kernel
    def _gather(self, x: ti.template(), n: ti.i32) -> ti.i32:
        overflow = 0
        for i in range(n):
            count = self.fold_stencil(x[i], self._visit_within_radius, x, i, 0)
            if count > self.max_neighbors:
                overflow = ti.max(overflow, count)
                count = self.max_neighbors
            self.neighbor_count[i] = count
        return overflow

    def sort(self, x, n: int) -> None:
        """Counting sort of particle indices by cell (fills ``sorted`` and ``cell_start``)."""
        self._count(x, n)
        self._scan_scatter(n)

    def update(self, x, n: int) -> None:
        """Rebuild the neighbour lists for positions ``x`` (a vector field) of the first ``n`` particles."""
        self.sort(x, n)
        overflow = self._gather(x, n)
        if overflow:
            raise SimulationError(
                f"neighbour list overflow: a particle has {overflow} neighbours within {self.radius:.4g} m "
                f"(capacity {self.max_neighbors}); particles are clustering — lower time.courant or raise "
                "mps.collision_distance")

    def cell_order(self) -> np.ndarray:
        """Particle indices in cell order (valid after ``sort``/``update``)."""
        return self.sorted.to_numpy()
