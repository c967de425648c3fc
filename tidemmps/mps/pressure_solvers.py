"""Matrix-free solvers of the PPE inside Taichi kernels, warm-started from the previous pressure.

Both stop on the relative residual ‖b − A p‖ / ‖b‖ ≤ tolerance and report (iterations, final relative residual).
A solver that cannot reach its tolerance raises ``PressureSolverError`` — never a silent stall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from tidemmps import runtime
from tidemmps.errors import SimulationError
from tidemmps.mps import kernels_ppe as K


class PressureSolverError(SimulationError):
    pass


@dataclass(frozen=True)
class SolveResult:
    iterations: int
    residual: float  # final ‖r‖/‖b‖


def _not_converged(name: str, iterations: int, residual: float, tolerance: float) -> PressureSolverError:
    what = "diverged" if not math.isfinite(residual) or residual > 1e3 else "did not converge"
    switch = ', use mps.pressure_solver="cg"' if name != "cg" else ""
    return PressureSolverError(
        f"pressure solver ({name}) {what}: relative residual {residual:.3g} after {iterations} iterations "
        f"(tolerance {tolerance:g}); raise mps.solver_max_iterations, loosen mps.solver_tolerance{switch}, "
        "or set mps.compressibility > 0 if water is trapped without a free surface")


class ConjugateGradient:
    """Jacobi-preconditioned conjugate gradient (Hestenes & Stiefel 1952).

    On CPU (``runtime.LIGHT_LOOPS_SERIAL``) the whole solve is one serial kernel launch; on a GPU each iteration
    is one launch of parallel loops.
    """

    name = "cg"

    def __init__(self, tolerance: float, max_iterations: int):
        self.tolerance, self.max_iterations = tolerance, max_iterations

    def solve(self, fields, x) -> SolveResult:
        if runtime.LIGHT_LOOPS_SERIAL:
            return self._solve_serial(fields, x)
        return self._solve_parallel(fields, x)

    def _solve_serial(self, fields, x) -> SolveResult:
        iterations, rr, bb = K.cg_solve_serial(fields, x, self.tolerance**2, self.max_iterations)
        iterations = int(iterations)
        if bb == 0.0:
            return SolveResult(0, 0.0)
        if not math.isfinite(rr) or rr > self.tolerance**2 * bb:
            raise _not_converged(self.name, iterations, math.sqrt(rr / bb), self.tolerance)
        return SolveResult(iterations, math.sqrt(rr / bb))

    def _solve_parallel(self, fields, x) -> SolveResult:
        rz, bb, rr = K.cg_start(fields, x)
        if bb == 0.0:
            return SolveResult(0, 0.0)
        target = self.tolerance**2 * bb
        iterations = 0
        while rr > target:
            if iterations >= self.max_iterations or not math.isfinite(rr):
                raise _not_converged(self.name, iterations, math.sqrt(rr / bb), self.tolerance)
            rz, rr = K.cg_iterate(fields, x, rz)
            iterations += 1
        return SolveResult(iterations, math.sqrt(rr / bb))


class Jacobi:
    """Damped Jacobi iteration; the residual is checked every ``check_interval`` sweeps."""

    name = "jacobi"
    check_interval = 10

    def __init__(self, tolerance: float, max_iterations: int, relaxation: float = 1.0):
        self.tolerance, self.max_iterations, self.relaxation = tolerance, max_iterations, relaxation

    def solve(self, fields, x) -> SolveResult:
        rr, bb = K.residual_norms(fields, x)
        if bb == 0.0:
            return SolveResult(0, 0.0)
        iterations = 0
        while rr > self.tolerance**2 * bb:
            if iterations >= self.max_iterations or not math.isfinite(rr):
                raise _not_converged(self.name, iterations, math.sqrt(rr / bb), self.tolerance)
            sweeps = min(self.check_interval, self.max_iterations - iterations)
            for _ in range(sweeps):
                K.jacobi_sweep(fields, x, self.relaxation)
            iterations += sweeps
            rr = K.residual_norms(fields, x)[0]
        return SolveResult(iterations, math.sqrt(rr / bb))


def make_pressure_solver(kind: str, tolerance: float, max_iterations: int, relaxation: float = 1.0):
    if kind == "cg":
        return ConjugateGradient(tolerance, max_iterations)
    if kind == "jacobi":
        return Jacobi(tolerance, max_iterations, relaxation)
    raise ValueError(f"unknown pressure solver {kind!r}")
