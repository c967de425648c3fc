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


PRECONDITIONERS = ("jacobi", "ssor")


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
    """Preconditioned conjugate gradient (Hestenes & Stiefel 1952), warm-started.

    ``preconditioner``: "jacobi" (diagonal) or "ssor" (symmetric successive over-relaxation with ``relaxation``
    ω, serial by nature, so meant for the CPU). On CPU (``runtime.LIGHT_LOOPS_SERIAL``) the whole solve is one
    serial kernel launch; Jacobi on a GPU is one launch of parallel loops per iteration.
    """

    name = "cg"

    def __init__(self, tolerance: float, max_iterations: int, preconditioner: str = "jacobi",
                 relaxation: float = 1.6):
        if preconditioner not in PRECONDITIONERS:
            raise ValueError(f"unknown preconditioner {preconditioner!r}; choose one of {', '.join(PRECONDITIONERS)}")
        self.tolerance, self.max_iterations = tolerance, max_iterations
        self.preconditioner, self.relaxation = preconditioner, relaxation

    def solve(self, fields, x) -> SolveResult:
        if self.preconditioner == "ssor":
            totals = K.cg_solve_ssor(fields, x, self.tolerance**2, self.max_iterations, self.relaxation)
        elif runtime.LIGHT_LOOPS_SERIAL:
            totals = K.cg_solve_serial(fields, x, self.tolerance**2, self.max_iterations)
        else:
            return self._solve_parallel(fields, x)
        iterations, rr, bb = int(totals[0]), float(totals[1]), float(totals[2])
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


def resolve_preconditioner(name: str) -> str:
    """"auto" → SSOR on the CPU backend (serial sweeps), Jacobi on a GPU; other names unchanged."""
    if name == "auto":
        return "ssor" if runtime.LIGHT_LOOPS_SERIAL else "jacobi"
    return name


def make_pressure_solver(kind: str, tolerance: float, max_iterations: int, relaxation: float = 1.0,
                         preconditioner: str = "jacobi", ssor_relaxation: float = 1.6):
    if kind == "cg":
        return ConjugateGradient(tolerance, max_iterations, resolve_preconditioner(preconditioner), ssor_relaxation)
    if kind == "jacobi":
        return Jacobi(tolerance, max_iterations, relaxation)
    raise ValueError(f"unknown pressure solver {kind!r}")
