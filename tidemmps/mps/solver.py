"""The semi-implicit MPS step (Koshizuka & Oka 1996) as a simulation stage, docs/physics.md §1.3:

    [nᵏ, (Dn/Dt)ᵏ for the HS + ECS source] → predict (viscosity + gravity) → body forces (mound, block drag)
    → collide → number density n*, surface flags → PPE → [mirrored walls: their pressure from the water]
    → correct (pressure gradient) → health

Neighbours come from a Verlet list of radius re_l + skin, rebuilt whenever a particle has moved more than half
the skin since the last build (checked before each use), so every pair inside re_l is always listed.
Particles are reordered by cell every ``reorder_interval`` steps for memory locality.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import taichi as ti

from tidemmps.contract.frames import ParticleFrame, StepParticles
from tidemmps.contract.kinds import KIND_NAMES
from tidemmps.contract.particles import ParticleSet
from tidemmps.contract.run_info import StatisticSpec
from tidemmps.contract.stage import Health, Stage
from tidemmps.mps import kernels_explicit as E
from tidemmps.mps import kernels_ppe as P
from tidemmps.mps.fields import MPSFields
from tidemmps.mps.lattice_constants import lattice_constants
from tidemmps.mps.porous import MoundDrag
from tidemmps.mps.pressure_solvers import SolveResult, make_pressure_solver
from tidemmps.mps.settings import MPSSettings
from tidemmps.mps.sinks import ParticleSinks
from tidemmps.mps.stability import SPEED_LIMIT_FACTOR, TIME_STEP_ADVICE, speed_limit
from tidemmps.particles.cell_list import CellList
from tidemmps.particles.state import ParticleReorder, ParticleState

SKIN = 0.3  # Verlet skin [l0]: list radius re_l + SKIN·l0; larger means fewer rebuilds but longer loops
ESCAPE_MARGIN = 0.5  # [l0] beyond the domain edge, where the first wall layer's centres lie
# [l0] the least collision distance between a fluid particle and a wall or dummy particle: discs of l0/√2 about the
# sites of a square wall lattice cover it, so no water particle passes between two wall particles uncollided. At
# the 0.5 l0 of mps.collision_distance a particle exactly between two wall particles l0 apart is 0.5 l0 from each
# and never collides: a free-surface sheet running into a wall at 2 m/s went through it (docs/physics.md §1.6).
WALL_COLLISION_DISTANCE = 2.0 ** -0.5
NEIGHBOR_CAPACITY = 96  # list slots per particle; ~36 are used on the lattice with re_l = 3.1 l0


STATISTICS = (StatisticSpec("ppe_iterations", "1", integer=True, summarize=True), StatisticSpec("ppe_residual", "1"),
              StatisticSpec("max_speed", "m/s"), StatisticSpec("particle_count", "1", integer=True),
              StatisticSpec("drained_volume", "m^2"), StatisticSpec("lost_volume", "m^2"))


class MPSSolver(Stage):
    """MPS fluid with static (and optionally moving) walls, the ``fluid`` stage. ``advance(dt)`` takes one
    semi-implicit step.

    ``body_forces``: objects with ``apply(state, neighbors, dt, gravity_step)``, applied in order right after the
    predictor (mound drag, the drag of blocks on overlapping water); each changes u* and moves r* with it. A drag
    acts on the flow u* + (0, ``gravity_step``), not on the predictor's Δt g (``gravity_step`` = g Δt [m/s], g
    pointing to −z), which the same step's pressure takes out again: on it, a drag would act in still water
    (docs/physics.md §4.3, §7.4).
    ``moving_walls``: ``mps.moving_wall.MovingWall`` groups of wall particles, moved at the start of each step.
    ``drains``: (x_min, x_max, z_min, z_max) boxes [m] that remove the water entering them; the water past the
    domain's sides is removed too, and more than ``max_lost_volume`` [m² per metre] of it stops the run (0: the
    first particle). Both are the solver's ``sinks`` (``mps.sinks.ParticleSinks``).
    """

    name = "fluid"

    def __init__(self, particles: ParticleSet, settings: MPSSettings, body_forces=(), moving_walls=(), drains=(),
                 max_lost_volume: float = 0.0):
        s = settings
        if moving_walls and s.wall_pressure == "mirrored":
            raise ValueError("mirrored wall pressure needs fixed walls: its Neumann condition has no wall acceleration")
        self.settings = s
        self.speed_limit = speed_limit(s.gravity, s.bounds)  # energy growth beyond it stops the run
        self.body_forces = list(body_forces)
        self.moving_walls = list(moving_walls)
        self.mound = next((force for force in self.body_forces if isinstance(force, MoundDrag)), None)
        l0 = s.particle_spacing
        self.const_n = lattice_constants(s.radius_density, l0)
        self.const_l = lattice_constants(s.radius_laplacian, l0)
        self.state = ParticleState(particles)
        self.reorderer = ParticleReorder(self.state)
        x0, x1, z0, z1 = s.bounds
        m = s.grid_margin + l0
        self.list_radius = max(self.const_n.re, self.const_l.re) + SKIN * l0
        self.neighbors = CellList(self.state.count, (x0 - m, z0 - m), (x1 + m, z1 + m), self.list_radius,
                                  NEIGHBOR_CAPACITY)
        self.fields = MPSFields(self.state.count, NEIGHBOR_CAPACITY, self.state.active)
        self.pressure_solver = make_pressure_solver(s)
        self.pressure_solver.prepare(self.fields.system)
        self._write_constants()
        # A particle has left the domain when its centre passes the centre line of the first wall layer, half a
        # spacing beyond the domain edge: closer than that it is only pressed against the wall and pushed back.
        self.sinks = ParticleSinks(list(drains), (x0 - ESCAPE_MARGIN * l0, z0 - ESCAPE_MARGIN * l0),
                                   (x1 + ESCAPE_MARGIN * l0, z1 + ESCAPE_MARGIN * l0), l0 * l0, max_lost_volume)
        self.steps = 0
        self.neighbor_builds = 0
        self.last_solve = SolveResult(0, 0.0)
        self._rebuild_neighbors(reorder=True)
        self._health = self._measure_health()

    def _write_constants(self) -> None:
        s, cn, cl = self.settings, self.const_n, self.const_l
        c = self.fields.const
        c[None].l0 = s.particle_spacing
        c[None].re_n, c[None].re_l = cn.re, cl.re
        c[None].n0_n, c[None].n0_l = cn.n0, cl.n0
        c[None].lap_coef = cl.laplacian_coefficient(s.laplacian)
        c[None].hl = int(s.laplacian == "higher_order")
        c[None].beta = s.surface_threshold
        c[None].rho, c[None].nu = s.density, s.viscosity
        c[None].gravity = ti.Vector([0.0, -s.gravity])
        c[None].alpha_c, c[None].gamma_r = s.compressibility, s.source_relaxation
        c[None].source, c[None].gamma_m = P.SOURCES[s.source], s.density_weight
        c[None].tau_m, c[None].t_osc = s.density_relaxation_time, s.density_oscillation_time
        c[None].source_weight, c[None].n0_s = int(s.source_weight == "smooth"), cl.n0_smooth
        c[None].coll_dist = s.collision_distance * s.particle_spacing
        c[None].coll_dist_wall = (max(s.collision_distance, WALL_COLLISION_DISTANCE) * s.particle_spacing
                                  if s.collision_distance > 0.0 else 0.0)
        c[None].coll_e = s.collision_restitution
        c[None].clip_negative = int(s.clip_negative_pressure)
        c[None].cmps = int(s.gradient == "cmps")
        c[None].gc = int(s.gradient_correction)
        c[None].mirror = int(s.wall_pressure == "mirrored")

    # --- neighbours -------------------------------------------------------------------------------------
    def _rebuild_neighbors(self, reorder: bool = False) -> None:
        n = self.state.active_count
        if reorder:
            self.neighbors.sort(self.state.x, n)
            self.reorderer.apply(self.state, self.neighbors.sorted, n)
        self.neighbors.update(self.state.x, n)
        E.remember_build_positions(self.state, self.fields)
        self.neighbor_builds += 1

    def _ensure_neighbors(self) -> None:
        skin = SKIN * self.settings.particle_spacing
        if 2.0 * E.max_displacement(self.state, self.fields) > skin:
            self._rebuild_neighbors()

    def gravity_step(self, dt: float) -> float:
        """g Δt [m/s] (g pointing to −z): the predictor's gravity increment, which the body forces' drags leave out
        of the flow they act on."""
        return self.settings.gravity * dt

    # --- the algorithm ----------------------------------------------------------------------------------
    def advance(self, dt: float, time: float) -> None:
        s, st, nb, f = self.settings, self.state, self.neighbors, self.fields
        if self.steps > 0 and self.steps % s.reorder_interval == 0:
            self._rebuild_neighbors(reorder=True)
        P.extrapolate_start(st)
        self.prepare_pressure_system(dt)
        self.last_solve = self.pressure_solver.solve(f.system, st.p_solve)  # warm-started from the previous solution
        P.publish_pressure(st, int(s.clip_negative_pressure))
        if s.wall_pressure == "mirrored":
            P.extrapolate_wall_pressure(st, nb, f)
        if s.gradient == "cmps":
            E.compute_minimum_pressure(st, nb, f)
        E.correct(st, nb, f, dt)
        self.remove_departed(time + dt)
        self.steps += 1
        self._health = self._measure_health()

    def particles_changed(self) -> None:
        """Particles were added to the active slots (re-injected water): rebuild the cell order and neighbours."""
        self._rebuild_neighbors(reorder=True)

    def remove_departed(self, time: float) -> None:
        """The water that entered a drain or left the domain by ``time`` [s] leaves the arrays (compacted,
        neighbours rebuilt)."""
        if self.sinks.apply(self.state, time):
            self.reorderer.compact(self.state)
            self._rebuild_neighbors(reorder=True)

    def prepare_pressure_system(self, dt: float) -> int:
        """Run the step up to the assembled PPE (predict, collide, n*, flags, assemble) without solving it."""
        s, st, nb, f = self.settings, self.state, self.neighbors, self.fields
        for wall in self.moving_walls:
            wall.move(st, dt)
        self._ensure_neighbors()
        if s.source == "hs_ecs":
            P.remember_start_density(st, nb, f)
        E.predict(st, nb, f, dt)
        for force in self.body_forces:
            force.apply(st, nb, dt, self.gravity_step(dt))
        if s.collision_distance > 0.0:
            E.collide(st, nb, f, dt)
        self._ensure_neighbors()
        P.compute_number_density(st, nb, f)
        return int(P.assemble(st, nb, f, dt))

    # --- the stage's reports ------------------------------------------------------------------------------
    def _measure_health(self) -> Health:
        vmax, bad = E.fluid_health(self.state)
        if bad > 0 or not np.isfinite(vmax):
            return Health(math.inf, f"non-finite velocity or position in {int(bad)} fluid particles at step "
                          f"{self.steps}; " + TIME_STEP_ADVICE)
        limit = self.speed_limit
        if vmax > limit:
            return Health(float(vmax), f"energy growth: a water particle moves at {vmax:.3g} m/s at step "
                          f"{self.steps}, more than {SPEED_LIMIT_FACTOR:g} times the free fall from the domain's top "
                          f"({limit / SPEED_LIMIT_FACTOR:.3g} m/s); the step is unstable: " + TIME_STEP_ADVICE)
        sinks = self.sinks
        if sinks.leaking:
            where = sinks.first_lost_at or (math.nan, math.nan)
            bound = (f"more than domain.max_lost_fraction allows ({sinks.max_lost:.3g} m^2)" if sinks.max_lost > 0
                     else "the domain has no open side")
            return Health(float(vmax), f"{sinks.lost} fluid particles left the domain by step {self.steps} "
                          f"({sinks.lost_volume:.3g} m^2 per metre, {bound}; the first at x={where[0]:.4g} m, "
                          f"z={where[1]:.4g} m); enlarge [domain] or close it with walls, or " + TIME_STEP_ADVICE)
        return Health(float(vmax))

    def check_health(self) -> Health:
        return self._health

    def stable_dt(self) -> float:
        return self.settings.stable_dt(self._health.max_speed)

    def statistic_specs(self):
        return STATISTICS

    def statistics(self) -> dict[str, float]:
        return {"ppe_iterations": self.last_solve.iterations, "ppe_residual": self.last_solve.residual,
                "max_speed": self._health.max_speed, "particle_count": self.state.active_count,
                "drained_volume": self.sinks.drained_volume, "lost_volume": self.sinks.lost_volume}

    def particles(self) -> ParticleFrame:
        """The particles in id order (one device-to-host copy), with the mound mask when there are mounds."""
        host = self.state.to_host()
        mask = self.state.by_id(self.mound.inside_mask()) if self.mound is not None else None
        return ParticleFrame(host["position"], host["velocity"], host["pressure"], host["kind"], mask)

    def frame(self) -> dict[str, object]:
        return {"particles": self.particles()}

    def step_view(self) -> dict[str, object]:
        """``particles``: a call returning this step's positions, pressures and kinds (``StepParticles``, storage
        order), copied from the device on the first call."""
        return {"particles": functools.cache(self._step_particles)}

    def _step_particles(self) -> StepParticles:
        st = self.state
        return StepParticles(st.x.to_numpy().astype(np.float64, copy=False),
                             st.p.to_numpy().astype(np.float64, copy=False), st.kind.to_numpy())

    def counts(self) -> dict[str, int]:
        kind = self.state.kind.to_numpy()
        return {name: int(np.count_nonzero(kind == k)) for k, name in KIND_NAMES.items()}

    def assembled_system(self):
        """The PPE of the last step as (scipy CSR matrix A, rhs b) over all particles (identity rows for p = 0)."""
        return self.fields.system.to_scipy()
