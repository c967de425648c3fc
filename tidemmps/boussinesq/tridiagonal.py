"""The implicit momentum solve: one constant tridiagonal matrix (depth, Δx, Δt and the sponge fix it), many
right-hand sides.

Two interchangeable solvers, both factor the matrix once:

- :class:`LapackTridiagonal` — LAPACK ``dgttrf`` once, ``dgttrs`` per solve (scipy's wrappers), the default;
- :class:`TaichiTridiagonal` — the Thomas algorithm in a serial Taichi kernel (forward sweep coefficients
  precomputed on the host).

The matrix is diagonally dominant (|off-diagonals| sum to 2(β+1/3)h²/Δx² while the diagonal adds 1), so the
Thomas algorithm needs no pivoting. ``tidemmps bench --suite waves`` times both at 10⁴ unknowns.
"""

# no "from __future__ import annotations": Taichi reads the kernel's argument annotations at definition

import numpy as np
from scipy.linalg import lapack


class LapackTridiagonal:
    """Solves A x = b for the tridiagonal A given by ``lower`` [n−1], ``diagonal`` [n], ``upper`` [n−1]."""

    name = "lapack"

    def __init__(self, lower: np.ndarray, diagonal: np.ndarray, upper: np.ndarray):
        dl, d, du, du2, ipiv, info = lapack.dgttrf(lower, diagonal, upper)
        if info != 0:
            raise ValueError(f"tridiagonal momentum matrix is singular (dgttrf info = {info})")
        self._factors = (dl, d, du, du2, ipiv)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        x, info = lapack.dgttrs(*self._factors, rhs)
        if info != 0:  # pragma: no cover - only for malformed input
            raise ValueError(f"dgttrs failed (info = {info})")
        return x


class TaichiTridiagonal:
    """The Thomas algorithm in one serial Taichi kernel; the sweep coefficients c'_i and 1/m_i come from the host."""

    name = "taichi"

    def __init__(self, lower: np.ndarray, diagonal: np.ndarray, upper: np.ndarray):
        n = len(diagonal)
        sub = np.zeros(n)
        sub[1:] = lower
        cprime, inverse = np.zeros(n), np.zeros(n)
        for i in range(n):
            denominator = diagonal[i] - (sub[i] * cprime[i - 1] if i else 0.0)
            if denominator == 0.0:
                raise ValueError("tridiagonal momentum matrix is singular (zero pivot)")
            inverse[i] = 1.0 / denominator
            cprime[i] = (upper[i] if i < n - 1 else 0.0) * inverse[i]
        self._sub, self._cprime, self._inverse = sub, cprime, inverse
        self._out = np.zeros(n)

    def solve(self, rhs: np.ndarray) -> np.ndarray:
        _thomas_kernel()(self._sub, self._cprime, self._inverse, np.ascontiguousarray(rhs, dtype=np.float64),
                         self._out)
        return self._out.copy()


_KERNEL = None


def _thomas_kernel():
    """Compiled on first use, so that importing this module does not need a Taichi runtime."""
    global _KERNEL
    if _KERNEL is None:
        import taichi as ti

        @ti.kernel
        def thomas(sub: ti.types.ndarray(dtype=ti.f64, ndim=1), cprime: ti.types.ndarray(dtype=ti.f64, ndim=1),
                   inverse: ti.types.ndarray(dtype=ti.f64, ndim=1), rhs: ti.types.ndarray(dtype=ti.f64, ndim=1),
                   out: ti.types.ndarray(dtype=ti.f64, ndim=1)):
            n = rhs.shape[0]
            ti.loop_config(serialize=True)
            for i in range(n):  # forward sweep: d'_i = (d_i − a_i d'_{i−1}) / m_i
                previous = 0.0
                if i > 0:
                    previous = out[i - 1]
                out[i] = (rhs[i] - sub[i] * previous) * inverse[i]
            ti.loop_config(serialize=True)
            for j in range(n - 1):  # back substitution: x_i = d'_i − c'_i x_{i+1}
                i = n - 2 - j
                out[i] -= cprime[i] * out[i + 1]

        _KERNEL = thomas
    return _KERNEL


SOLVERS = {"lapack": LapackTridiagonal, "taichi": TaichiTridiagonal}
