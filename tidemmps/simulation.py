"""Clock, step and run loop: the solvers advance, probes measure, recorders write on their schedules.

``Simulation.step()`` chooses Δt (maximum step, Courant and viscous limits), advances the fluid (MPS) and then
the blocks (DEM, sub-stepped inside), or the offshore wave model (Boussinesq, its own fixed Δt), and returns
the step's statistics; ``run()`` repeats it until the stop
time, handing a ``Snapshot`` to the recorders at t = 0 and at every output interval, and stops cleanly on a
``SimulationError``.
"""

from __future__ import annotations

import time as wallclock
from dataclasses import dataclass, field

import numpy as np

from tidemmps.diagnostics.probes import Probe, ProbeReading
from tidemmps.geometry.lattice import FLUID
from tidemmps.recorders.base import BlockState, Recorder, Snapshot, StepStats


# Δt √(g H)/l0 above which runs went unstable although their Courant number was near 0 (measured: unstable from
# 0.56, the still tank at l0 = 2.5 mm and the dam break at L/80 with Δt = 1 ms; every stable run ≤ 0.28).
# ``tidemmps check`` warns above it; it is advice, not a limit the clock enforces.
GRAVITY_WAVE_LIMIT = 0.3
TIME_STEP_ADVICE = (f"lower time.dt (keep the gravity-wave number dt sqrt(g H)/l0 below {GRAVITY_WAVE_LIMIT}, "
                    "see tidemmps check) or time.courant")


@dataclass(frozen=True)
class Clock:
    """Time-step limits: Δt = min(dt_max, C l0 / max|u|, V l0² / ν)."""

    stop: float           # [s]
    dt_max: float         # [s]
    courant: float        # [-]
    viscous_number: float  # [-]
    spacing: float        # l0 [m]
    viscosity: float      # ν [m²/s]
    output_interval: float  # [s]

    def dt(self, max_speed: float) -> float:
        dt = self.dt_max
        if max_speed > 0.0:
            dt = min(dt, self.courant * self.spacing / max_speed)
        if self.viscosity > 0.0:
            dt = min(dt, self.viscous_number * self.spacing**2 / self.viscosity)
        return dt


@dataclass
class RunStatistics:
    wall_time: float = 0.0
    ppe_iterations: list[int] = field(default_factory=list)

    @property
    def steps(self) -> int:
        return len(self.ppe_iterations)

    def summary(self) -> dict:
        it = np.asarray(self.ppe_iterations or [0])
        return {"steps": self.steps, "wall_time_s": round(self.wall_time, 3),
                "ppe_iterations_mean": float(it.mean()), "ppe_iterations_max": int(it.max())}


class Simulation:
    """One scene's physics and probes, advanced by ``step()``.

    ``fluid`` (an MPS solver), ``blocks`` (a DEM solver) and ``waves`` (a Boussinesq solver, alone for now) are
    each optional: a scene builds only what it has.
    ``coupling`` (both present) hands the water's band pressure to the blocks after each fluid step; its overlap
    drag on the water is one of the fluid's body forces.
    """

    def __init__(self, fluid, blocks, probes: list[Probe], clock: Clock, coupling=None, mound=None, waves=None):
        self.fluid, self.blocks, self.probes, self.clock = fluid, blocks, probes, clock
        self.coupling, self.mound, self.waves = coupling, mound, waves
        self.time = 0.0
        self.max_speed = max(fluid.check_health() if fluid else 0.0,
                             blocks.check_health().max_speed if blocks else 0.0)
        self.statistics = RunStatistics()

    @property
    def step_count(self) -> int:
        return self.statistics.steps

    def step(self) -> StepStats:
        if self.waves is not None:
            self.waves.step()
            self.time += self.waves.dt
            return self._step_statistics(self.waves.dt, None, None)
        dt = self.clock.dt(self.max_speed)
        fluid = self.fluid.step(dt) if self.fluid is not None else None
        if self.coupling is not None:
            self.coupling.transfer()  # band pressure at t + dt on the blocks at t, held over the sub-steps
        blocks = self.blocks.advance(dt, self.time) if self.blocks is not None else None
        self.time += dt
        if blocks is not None:
            for probe in self.probes:
                probe.observe_step(self.time, *self.blocks.pose)
        return self._step_statistics(dt, fluid, blocks)

    def _step_statistics(self, dt: float, fluid, blocks) -> StepStats:
        iterations = fluid.ppe.iterations if fluid else 0
        fluid_speed = fluid.max_speed if fluid else 0.0
        block_speed = blocks.max_speed if blocks else 0.0
        self.max_speed = max(fluid_speed, block_speed)
        self.statistics.ppe_iterations.append(iterations)
        return StepStats(self.step_count, self.time, dt, iterations, fluid.ppe.residual if fluid else 0.0,
                         fluid_speed, self.particle_count, block_speed, blocks.contact_count if blocks else 0,
                         blocks.max_overlap if blocks else 0.0,
                         self.waves.max_elevation if self.waves is not None else 0.0)

    @property
    def particle_count(self) -> int:
        return self.fluid.state.count if self.fluid is not None else 0

    def snapshot(self) -> Snapshot:
        if self.fluid is not None:
            host = self.fluid.state.to_host()
        else:
            host = {"position": np.zeros((0, 2)), "velocity": np.zeros((0, 2)), "pressure": np.zeros(0),
                    "kind": np.zeros(0, np.int32)}
        blocks = self._block_state(host) if self.blocks is not None else None
        waves = self.waves.frame() if self.waves is not None else None
        reading = ProbeReading(host["position"], host["velocity"], host["pressure"], host["kind"], blocks, waves)
        values = {p.name: np.asarray(p.measure(reading), dtype=np.float64) for p in self.probes}
        events = tuple(event for p in self.probes for event in p.take_events())
        state = self.fluid.state if self.fluid is not None else None
        mound = state.by_id(self.mound.inside_mask()) if self.mound is not None else None
        band = state.by_id(self.coupling.highlighted()) if self.coupling is not None else None
        return Snapshot(self.step_count, self.time, host["position"], host["velocity"], host["pressure"], values,
                        blocks, events, mound, band, waves)

    def _block_state(self, host) -> BlockState:
        points, forces = self.blocks.contacts()
        frame = self.blocks.frame()
        loads = {}
        if self.coupling is not None:
            from tidemmps.coupling.fluid_blocks import buoyancy_reference

            s = self.coupling.settings
            water = host["position"][host["kind"] == FLUID]
            loads = self.coupling.frame()
            loads["buoyancy_reference"] = buoyancy_reference(self.blocks.shapes, frame["position"], frame["angle"],
                                                             water, s.fluid_spacing, s.density * s.gravity)
        return BlockState(**frame, contact_points=points, contact_forces=forces,
                          particle_position=self.blocks.particle_positions(), **loads)

    def counts(self) -> dict[str, int]:
        counts = self.fluid.counts() if self.fluid is not None else {}
        if self.waves is not None:
            counts.update(wave_cells=self.waves.grid.cells)
        if self.blocks is not None:
            counts.update(blocks=self.blocks.fields.block_count, block_particles=self.blocks.fields.particle_count,
                          supports=self.blocks.fields.support_count)
        return counts

    def run(self, recorder: Recorder, stop: float | None = None, max_steps: int | None = None) -> RunStatistics:
        """Advance to ``stop`` (default the clock's) or ``max_steps``; exceptions propagate after the frame is kept."""
        stop = self.clock.stop if stop is None else stop
        interval = self.clock.output_interval
        next_output = self.time
        first_step = self.step_count
        start = wallclock.perf_counter()
        try:
            while True:
                if self.time >= next_output - 1e-12 * max(1.0, stop):
                    recorder.record_frame(self.snapshot())
                    next_output += interval
                if self.time >= stop - 1e-12 * max(1.0, stop) or (max_steps is not None
                                                                   and self.step_count - first_step >= max_steps):
                    break
                recorder.record_step(self.step())
        finally:
            self.statistics.wall_time += wallclock.perf_counter() - start
        return self.statistics
