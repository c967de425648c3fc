"""The 1-D modified Boussinesq solver (docs/physics.md §8.3) as a simulation stage: fixed-Δt steps of the
staggered implicit scheme.

State: η at the cells at time tⁿ, P at the faces at t^{n+1/2}. One ``step()``:

1. continuity, explicit and conservative: η^{n+1} = ηⁿ − Δt/Δx (P_{i+1} − P_i)^{n+1/2} + Δt S^{n+1/2};
2. momentum on the interior faces, the dispersive time-derivative terms and the sponge implicit:
   (𝓛 + Δt ε) P^{n+3/2} = 𝓛 P^{n+1/2} + Δt R(η^{n+1}, P^{n+1}),
   𝓛P = P − (β + 1/3) h² P_xx − (1/3) h h_x P_x,
   R = −(P²/D)_x − g D η_x + β g h³ η_xxx + 2β g h² h_x η_xx − f P|P|/D² + (ν_t P_x)_x,
   with P^{n+1} = (P^{n+1/2} + P^{n+3/2})/2 in the nonlinear terms: predicted by extrapolation, then corrected;
3. optionally a 3-point Shapiro filter on P, and the breaking viscosity for the next step from η_t.

The end faces are reflecting walls (P = 0); η has two mirrored ghost cells at each wall for the η_xxx stencil.
With an ``interface`` (docs/physics.md §9, the piston interface to the MPS domain) the right end is open instead.
Its discharge follows the invariants of the long-wave equations at the end face, with c the phase speed of the
waves to let out (``interface.celerity``): the grid's discharge and elevation extrapolated to the face,
P_e = P_{N−1} and η_e = (3η_N − η_{N−1})/2, carry the wave arriving from the grid, and
P_I = P_e + c (η_e − η_M) in ``two_way`` mode, where η_M is the MPS surface the interface measures beside its
piston at the start of the step: a wave reflected in the MPS domain raises η_M and leaves through the grid. In
``one_way`` mode P_I = c η_e, a passive absorbing end that sees nothing of the MPS. P_I is taken implicitly with
the momentum step (its P terms move into the last row of the tridiagonal system): a P_I lagging one step made the
dispersive term (β + 1/3) h² ∂_t P_xx of the last face reflect a third of a wave leaving the grid. The ghost cell
beyond the end is the linear extrapolation of η, which keeps the end passive at every frequency. Measured
(tests/physics/test_wave_interface.py): the one-way end reflects 3.7 % of a wave at kh = 0.82, less than all of
every shorter wave.
Such a solver steps *ahead* of the loop: the step from t to t + Δt is taken when the loop reaches t, so that the
piston, driven over that interval from what arrives at the end (``arriving_discharge`` = P_e + c η_e at the start
of the step), and the grid's end carry the same interval.
The matrix of step 2 depends only on h, Δx, Δt and ε, so it is factored once.
"""

from __future__ import annotations

import math

import numpy as np

from tidemmps.boussinesq.damping import BreakingModel
from tidemmps.boussinesq.grid import WaveGrid
from tidemmps.boussinesq.settings import BoussinesqSettings
from tidemmps.boussinesq.tridiagonal import SOLVERS
from tidemmps.contract.frames import WaveFrame
from tidemmps.contract.run_info import StatisticSpec
from tidemmps.contract.stage import Health, Stage

# A wave higher than this multiple of the local depth means the run has gone unstable (a breaking wave reaches
# about 0.8 h); it is stopped with a message rather than left to overflow.
MAX_ELEVATION_OVER_DEPTH = 2.0


STATISTICS = (StatisticSpec("wave_max_elevation", "m"),)
# A step of the own clock is due when the loop's time has come within this fraction of a step of its end.
CLOCK_TOLERANCE = 1e-9


def stable_time_step(grid: WaveGrid, courant: float, dt_max: float, gravity: float) -> float:
    """Δt = min(dt_max, courant Δx / √(g h_max)) [s]."""
    return min(dt_max, courant * grid.cell_size / math.sqrt(gravity * float(grid.depth.max())))


class BoussinesqSolver(Stage):
    """Advances η and P on ``grid`` by fixed steps ``dt``; ``sources`` add mass (wave makers). The ``waves`` stage:
    it runs on its own clock and names its next step as the loop's next exchange time."""

    name = "waves"

    def __init__(self, grid: WaveGrid, settings: BoussinesqSettings, sources=(), eta=None, discharge=None,
                 interface=None):
        self.grid, self.settings, self.sources = grid, settings, list(sources)
        # None: a wall at the right end; else the open end's partner: ``two_way``, ``celerity`` c [m/s] and, when
        # two-way, ``elevation()`` -> η_M [m]
        self.interface = interface
        self.celerity = interface.celerity if interface is not None else 0.0
        # P_e + c η_e [m²/s] at the start of the last step: what an open end would carry against still water
        self.arriving_discharge = 0.0
        self._end_elevation = 0.0  # η_M of a two-way end, measured at the start of the step [m]
        g = settings.gravity
        self.dt = stable_time_step(grid, settings.courant, settings.dt_max, g)
        n = grid.cells
        self.eta = np.zeros(n) if eta is None else np.array(eta, dtype=np.float64)
        self.discharge = np.zeros(n + 1) if discharge is None else np.array(discharge, dtype=np.float64)
        self.discharge[0] = self.discharge[-1] = 0.0
        self._previous = None  # P^{n−1/2}, for the predictor
        self.time = 0.0
        self.steps = 0
        self.injected_volume = 0.0  # ∫∫ S dx dt [m²], so that mass = initial + injected
        self.breaking = (BreakingModel(grid, g, settings.breaking_mixing_length, settings.breaking_onset,
                                       settings.breaking_final) if settings.breaking else None)
        self.eddy_viscosity = np.zeros(n)
        self._health = None  # measured after each advance; before the first, on demand
        self._prepare_coefficients()

    # --- set-up ----------------------------------------------------------------------------------------------
    def _prepare_coefficients(self) -> None:
        s, grid, dx = self.settings, self.grid, self.grid.cell_size
        h = grid.depth_faces[1:-1]
        self._h_faces = h
        self._slope = grid.slope_faces()
        self._a = (s.dispersion + 1.0 / 3.0) * h**2            # (β + 1/3) h²
        self._b = h * self._slope / 3.0                   # (1/3) h h_x
        self._eta_xxx = s.dispersion * s.gravity * h**3 / dx**3
        self._eta_xx = 2.0 * s.dispersion * s.gravity * h**2 * self._slope / (2.0 * dx**2)
        self._lower = -self._a / dx**2 + self._b / (2.0 * dx)  # coefficient of P_{j−1}
        self._upper = -self._a / dx**2 - self._b / (2.0 * dx)  # coefficient of P_{j+1}
        self._diagonal = 1.0 + 2.0 * self._a / dx**2
        if s.tridiagonal not in SOLVERS:
            raise ValueError(f"unknown tridiagonal solver {s.tridiagonal!r}; choose one of {', '.join(SOLVERS)}")
        self._solver = SOLVERS[s.tridiagonal](*self.momentum_matrix())

    def momentum_matrix(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(sub-, main, super-diagonal) of 𝓛 + Δt ε on the interior faces: the matrix each step solves."""
        s, h = self.settings, self._h_faces
        sponge = np.zeros_like(h) if s.sponge is None else np.asarray(s.sponge, dtype=np.float64)[1:-1]
        diagonal = self._diagonal + self.dt * sponge
        if self.interface is not None:  # P_I = gain P_{N−1} + known: its P term moves into the last row
            diagonal[-1] += self._upper[-1] * self._end_gain()
        return self._lower[1:], diagonal, self._upper[:-1]

    def _end_gain(self) -> float:
        """∂P_I/∂P_{N−1} of the open end's relation: 1 in two-way mode (P_e = P_{N−1}; the linear extrapolation
        2P_{N−1} − P_{N−2} is unstable: measured, a grid at rest beside a still partner blew up within 200 steps),
        0 in one-way mode (P_I = c η_e)."""
        return 1.0 if self.interface.two_way else 0.0

    # --- the algorithm ---------------------------------------------------------------------------------------
    def advance(self, dt: float, time: float) -> None:
        """Take the steps of the own clock that end by ``time + dt`` (the loop lands on them); with an interface, the
        steps that start by ``time``."""
        target = time if self.interface is not None else time + dt
        while self.time + (0.0 if self.interface is not None else self.dt) <= target + CLOCK_TOLERANCE * self.dt:
            self.step()
        self._health = self.measure_health()

    def step(self) -> None:
        """One step of Δt = ``self.dt``: continuity, then momentum (predictor–corrector), filter, breaking."""
        dt, t = self.dt, self.time
        if self.interface is not None:
            self._read_open_end()
        eta_new = self._continuity(self.eta, self.discharge, t + 0.5 * dt)
        discharge_new = self._momentum(eta_new)
        self.steps += 1
        if self.settings.filter_interval and self.steps % self.settings.filter_interval == 0:
            shapiro_filter(discharge_new)
        if self.breaking is not None:
            eta_t = (eta_new - self.eta) / dt
            self.eddy_viscosity = self.breaking.viscosity(eta_t, self.grid.depth + eta_new, t + dt)
        self.eta, self._previous, self.discharge = eta_new, self.discharge, discharge_new
        self.time = t + dt

    def _read_open_end(self) -> None:
        """At the start of a step: what arrives from the grid and, two-way, η_M from the interface."""
        p, eta = self.discharge, self.eta
        self.arriving_discharge = float(p[-2] + self.celerity * (1.5 * eta[-1] - 0.5 * eta[-2]))
        if self.interface.two_way:
            self._end_elevation = float(self.interface.elevation())

    def _end_relation(self, eta: np.ndarray) -> float:
        """The known part of P_I, with η^{n+1} extrapolated to the end face, η_e = (3η_N − η_{N−1})/2:
        c (η_e − η_M) two-way, c η_e one-way."""
        eta_end = 1.5 * eta[-1] - 0.5 * eta[-2]
        return self.celerity * (eta_end - self._end_elevation if self.interface.two_way else eta_end)

    @staticmethod
    def _end_ghost(eta: np.ndarray) -> float:
        """η beyond the open end, the linear extrapolation 2η_N − η_{N−1}, so that the end is passive at every
        frequency. Measured on the coupled wall's grid (docs/validation/coupling.md §7d), reflection of a wave
        leaving it: 2.5 % at T = 1.9 s, 32 % at the second harmonic, 0.98 at T = 0.45 s (kh = 8, where a c condition
        can absorb nothing). The cubic that continued η_xxx (4η_N − 6η_{N−1} + 4η_{N−2} − η_{N−3}) let the long wave
        out better (1.0 %) but sent back 1.4 times the second harmonic and 15 times a wave of 0.85 s: fed by the
        standing wave's nonlinearity, a 1.2 Hz oscillation built up at the end and, two-way, filled the nodes."""
        return float(2.0 * eta[-1] - eta[-2])

    def _continuity(self, eta: np.ndarray, discharge: np.ndarray, t_half: float) -> np.ndarray:
        dt, dx = self.dt, self.grid.cell_size
        eta_new = eta - (dt / dx) * np.diff(discharge)
        for source in self.sources:
            rate = source.rate(t_half)
            eta_new += dt * rate
            self.injected_volume += dt * dx * float(rate.sum())
        return eta_new

    def _momentum(self, eta: np.ndarray) -> np.ndarray:
        """P^{n+3/2} from P^{n+1/2} and η^{n+1}; an open end keeps its P_I as the interior system's end value."""
        dt = self.dt
        p_half = self.discharge
        fixed = self._apply_operator(p_half) + dt * self._linear_forcing(eta)
        guess = p_half if self._previous is None else 1.5 * p_half - 0.5 * self._previous
        p_new = np.zeros_like(p_half)
        known = 0.0
        if self.interface is not None:
            known = self._end_relation(eta)
            fixed[-1] -= self._upper[-1] * known  # the rest of P_I's term is on the matrix's diagonal
        p_mid = guess
        for _ in range(1 + self.settings.corrector_iterations):
            p_new[1:-1] = self._solver.solve(fixed + dt * self._nonlinear_forcing(p_mid, eta))
            if self.interface is not None:
                p_new[-1] = self._end_gain() * p_new[-2] + known
            p_mid = 0.5 * (p_half + p_new)
        return p_new

    def _apply_operator(self, p: np.ndarray) -> np.ndarray:
        """𝓛P on the interior faces (end walls: P = 0)."""
        return self._lower * p[:-2] + self._diagonal * p[1:-1] + self._upper * p[2:]

    def _linear_forcing(self, eta: np.ndarray) -> np.ndarray:
        """−g D η_x + β g h³ η_xxx + 2β g h² h_x η_xx on the interior faces, D with η^{n+1}."""
        g, dx = self.settings.gravity, self.grid.cell_size
        right = [eta[-1], eta[-2]] if self.interface is None else [self._end_ghost(eta)] * 2
        e = np.concatenate(([eta[1], eta[0]], eta, right))  # mirrored ghosts at a wall, 2η_N − η_{N−1} at an open end
        n = len(eta)
        em2, em1, e0, ep1 = e[1:n], e[2:n + 1], e[3:n + 2], e[4:n + 3]  # η_{j−2}, η_{j−1}, η_j, η_{j+1} at face j
        depth = self._h_faces + 0.5 * (em1 + e0)
        return (-g * depth * (e0 - em1) / dx
                + self._eta_xxx * (ep1 - 3.0 * e0 + 3.0 * em1 - em2)
                + self._eta_xx * (ep1 - e0 - em1 + em2))

    def _nonlinear_forcing(self, p: np.ndarray, eta: np.ndarray) -> np.ndarray:
        """−(P²/D)_x − f P|P|/D² + (ν_t P_x)_x on the interior faces."""
        s, dx = self.settings, self.grid.cell_size
        depth_cells = self.grid.depth + eta
        p_cells = 0.5 * (p[:-1] + p[1:])
        forcing = -np.diff(p_cells**2 / depth_cells) / dx
        if s.friction > 0.0:
            depth_faces = self._h_faces + 0.5 * (eta[:-1] + eta[1:])
            inner = p[1:-1]
            forcing -= s.friction * inner * np.abs(inner) / depth_faces**2
        if self.breaking is not None:
            forcing += np.diff(self.eddy_viscosity * np.diff(p) / dx) / dx
        return forcing

    # --- the stage's reports ---------------------------------------------------------------------------------
    def stable_dt(self) -> float:
        return self.dt

    def next_exchange_time(self) -> float:
        return self.time if self.interface is not None else self.time + self.dt

    def statistic_specs(self):
        return STATISTICS

    def statistics(self) -> dict[str, float]:
        return {"wave_max_elevation": self.max_elevation}

    def frame(self) -> dict[str, object]:
        return {"waves": WaveFrame(self.time, self.eta.copy(), self.discharge.copy())}

    def counts(self) -> dict[str, int]:
        return {"wave_cells": self.grid.cells}

    @property
    def volume(self) -> float:
        """∫ η dx [m²]: the water volume above the still level, per unit width."""
        return float(self.eta.sum() * self.grid.cell_size)

    @property
    def max_elevation(self) -> float:
        return float(np.abs(self.eta).max())

    def elevation_at(self, x: float) -> float:
        """η [m] at x, linear between cell centres."""
        return float(np.interp(x, self.grid.x, self.eta))

    def check_health(self) -> Health:
        return self._health if self._health is not None else self.measure_health()

    def measure_health(self) -> Health:
        """A problem on NaN, a dry cell (the model has no wetting and drying) or a runaway elevation."""
        eta, h = self.eta, self.grid.depth
        if not np.all(np.isfinite(eta)) or not np.all(np.isfinite(self.discharge)):
            bad = int(np.flatnonzero(~np.isfinite(eta))[0]) if not np.all(np.isfinite(eta)) else 0
            return Health(problem=(
                f"Boussinesq: NaN in the surface elevation at x = {self.grid.x[bad]:.4g} m, t = {self.time:.4g} s; "
                "lower boussinesq.courant, refine boussinesq.cell_size or set boussinesq.breaking = true"))
        depth = h + eta
        if depth.min() <= 0.0:
            i = int(np.argmin(depth))
            return Health(problem=(
                f"Boussinesq: the water depth vanished at x = {self.grid.x[i]:.4g} m, t = {self.time:.4g} s (the "
                "model has no wetting and drying); end the Boussinesq domain in deeper water or lower the waves"))
        ratio = np.abs(eta) / h
        if ratio.max() > MAX_ELEVATION_OVER_DEPTH:
            i = int(np.argmax(ratio))
            return Health(problem=(
                f"Boussinesq: |eta| = {abs(eta[i]):.3g} m exceeds {MAX_ELEVATION_OVER_DEPTH:g} x the depth at "
                f"x = {self.grid.x[i]:.4g} m, t = {self.time:.4g} s (unstable); lower boussinesq.courant, set "
                "boussinesq.breaking = true or boussinesq.filter_interval > 0"))
        return Health()


def shapiro_filter(p: np.ndarray) -> None:
    """P_j ← P_j + (P_{j−1} − 2P_j + P_{j+1}) / 4 on the interior faces, in place (ends stay 0)."""
    p[1:-1] += 0.25 * (p[:-2] - 2.0 * p[1:-1] + p[2:])
