"""Rigid blocks under spring–dashpot contacts, sub-stepped, as a simulation stage (docs/physics.md §5–6):

    advance(Δt):  make sure the candidate lists are valid for the whole step
                  repeat substeps times (Δt_DEM = Δt / substeps):
                      contact forces (history kept per pair, released on separation) → block sums
                      → V, ω, r_G, θ by symplectic Euler → particles rebuilt from the poses
                  read the blocks' state back for the health report (NaN, speed, overlap)

External forces on the blocks (the fluid's, written into ``fields.force_ext`` by the coupling) are held
constant over the sub-steps. Candidate partners come from a Verlet list of radius d0 (1 + SKIN), rebuilt whenever a
particle could otherwise move more than SKIN d0 / 2 before the next check.
"""

from __future__ import annotations

import math

import numpy as np
import taichi as ti

from tidemmps import runtime
from tidemmps.contract.frames import BlockPose, BlockState
from tidemmps.contract.run_info import StatisticSpec
from tidemmps.contract.stage import Health, Stage
from tidemmps.dem import kernels_contact as K
from tidemmps.dem.contact_law import ContactBody, overlap_advice
from tidemmps.dem.fields import CANDIDATE_SLOTS, HISTORY_SLOTS, SERIAL_PARTICLE_LIMIT, DEMFields
from tidemmps.dem.settings import DEMSettings
from tidemmps.errors import SimulationError
from tidemmps.geometry.blocks import BlockShape
from tidemmps.particles.cell_list import CellList
from tidemmps.runtime import real_dtype

SKIN = 0.5  # Verlet skin [d0]
IMPACT_MEMORY = 20  # outer steps whose block speeds the overlap guard takes the impact speed from


STATISTICS = (StatisticSpec("block_max_speed", "m/s"), StatisticSpec("contact_count", "1", integer=True, summarize=True),
              StatisticSpec("max_overlap", "1"))


class DEMSolver(Stage):
    """Blocks, support discs and wall segments, the ``blocks`` stage; ``advance(dt)`` runs one outer step of
    sub-steps."""

    name = "blocks"

    def __init__(self, shapes: list[BlockShape], supports: np.ndarray, segments: np.ndarray,
                 settings: DEMSettings):
        if not shapes:
            raise ValueError("DEMSolver needs at least one block")
        self.shapes, self.settings = shapes, settings
        self.names = [s.name for s in shapes]
        d0 = settings.particle_spacing
        counts = [s.particle_count for s in shapes]
        self.offsets = np.concatenate([[0], np.cumsum(counts)]).astype(int)
        p, sup, g = int(self.offsets[-1]), len(supports), len(segments)
        self.fields = f = DEMFields(len(shapes), p, sup, g)
        self._radius = np.array([s.bounding_radius for s in shapes])
        self._upload(shapes, np.asarray(supports, float).reshape(-1, 2), np.asarray(segments, float).reshape(-1, 2, 2))
        x0, x1, z0, z1 = settings.bounds
        margin = 2 * d0
        self.list_radius = d0 * (1.0 + SKIN)
        f.candidate_radius[None] = self.list_radius
        self.cells = CellList(p + sup, (x0 - margin, z0 - margin), (x1 + margin, z1 + margin), self.list_radius,
                              CANDIDATE_SLOTS)
        self.serial = bool(runtime.LIGHT_LOOPS_SERIAL and p <= SERIAL_PARTICLE_LIMIT)
        self.cur = 0
        self._bodies = [ContactBody.of(s) for s in shapes]
        self._recent_speed: list[np.ndarray] = []  # the blocks' speeds over the last IMPACT_MEMORY steps [m/s]
        self._dt = 0.0
        self.neighbor_builds = 0
        self.steps = 0
        self._build_pose = None
        self._report = self._read_state()
        self._rebuild_candidates()

    def _upload(self, shapes, supports, segments) -> None:
        f, s = self.fields, self.settings
        dtype = real_dtype()
        law = s.law
        c = f.const
        c[None].d0 = s.particle_spacing
        c[None].gravity = ti.Vector([0.0, -s.gravity])
        c[None].alpha_kn, c[None].alpha_cn = law.alpha_kn, law.alpha_cn
        c[None].alpha_ks, c[None].alpha_cs = law.alpha_ks, law.alpha_cs
        c[None].reference_dt = law.reference_dt
        c[None].friction = -1.0 if law.friction is None else law.friction
        c[None].incremental = int(law.normal_spring == "incremental")
        c[None].block_mass = int(law.stiffness == "block")
        c[None].block_count, c[None].particle_count = f.block_count, f.particle_count
        c[None].support_count, c[None].segment_count = f.support_count, f.segment_count
        f.pos.from_numpy(np.array([b.center for b in shapes], dtype))
        f.angle.from_numpy(np.array([b.angle for b in shapes], dtype))
        held = [b.fixed or b.release_time > 0 for b in shapes]
        f.vel.from_numpy(np.array([(0.0, 0.0) if h else b.velocity for b, h in zip(shapes, held)], dtype))
        f.omega.from_numpy(np.array([0.0 if h else b.angular_velocity for b, h in zip(shapes, held)], dtype))
        f.mass.from_numpy(np.array([b.mass for b in shapes], dtype))
        f.inertia.from_numpy(np.array([b.inertia for b in shapes], dtype))
        f.movable.from_numpy(np.array([0 if h else 1 for h in held], np.int32))
        corner = np.array([ContactBody.of(b).corner_mass for b in shapes])
        f.corner_mass.from_numpy(corner.astype(dtype))
        f.inverse_mass.from_numpy(np.array([0.0 if b.fixed else 1.0 / m for b, m in zip(shapes, corner)], dtype))
        self._pending_release = {k: b.release_time for k, b in enumerate(shapes) if not b.fixed and b.release_time > 0}
        f.offset.from_numpy(np.concatenate([b.offsets for b in shapes]).astype(dtype))
        owner = np.concatenate([np.full(b.particle_count, i, np.int32) for i, b in enumerate(shapes)]
                               + [np.full(len(supports), -1, np.int32)])
        f.owner.from_numpy(owner)
        f.particle_mass.from_numpy(np.concatenate([np.full(b.particle_count, b.particle_mass) for b in shapes])
                                   .astype(dtype))
        x = np.concatenate([b.particle_positions() for b in shapes] + [supports]).astype(dtype)
        f.x.from_numpy(x)
        if len(segments):
            f.seg_a.from_numpy(segments[:, 0].astype(dtype))
            f.seg_b.from_numpy(segments[:, 1].astype(dtype))
        f.partner.fill(-1)
        f.e_n.fill(0.0)
        f.e_s.fill(0.0)
        f.contact_count.fill(0)
        f.history_overflow[None] = 0
        K.rebuild_particles(f)

    # --- candidate lists ----------------------------------------------------------------------------------
    def _rebuild_candidates(self) -> None:
        f = self.fields
        self.cells.sort(f.x, f.particle_count + f.support_count)
        overflow = K.gather_candidates(f, self.cells)
        if overflow:
            raise SimulationError(
                f"DEM candidate list overflow: a block particle has {overflow} partners within "
                f"{self.list_radius:.4g} m (capacity {CANDIDATE_SLOTS}); blocks are interpenetrating — "
                f"raise dem.substeps or {self._stiffness_key}")
        self._build_pose = self.pose
        self.neighbor_builds += 1

    def _ensure_candidates(self, dt: float) -> None:
        position, angle = self.pose
        velocity, omega = self._velocity
        built_position, built_angle = self._build_pose
        moved = np.linalg.norm(position - built_position, axis=1) + self._radius * np.abs(angle - built_angle)
        speed = np.linalg.norm(velocity, axis=1) + self._radius * np.abs(omega)
        if np.max(moved + 2.0 * speed * dt) > 0.5 * SKIN * self.settings.particle_spacing:
            self._rebuild_candidates()

    # --- the algorithm ------------------------------------------------------------------------------------
    def release(self, time: float) -> None:
        """Let go of the blocks whose ``release_time`` has come (they start with their initial velocities)."""
        f = self.fields
        for k in [k for k, at in self._pending_release.items() if time >= at - 1e-12]:
            del self._pending_release[k]
            f.movable[k] = 1
            f.vel[k] = ti.Vector(list(self.shapes[k].velocity))
            f.omega[k] = self.shapes[k].angular_velocity
            K.rebuild_particles(f)

    def advance(self, dt: float, time: float) -> None:
        """One outer step of ``dt`` starting at ``time`` [s]."""
        f = self.fields
        if self._pending_release:
            self.release(time)
        self._ensure_candidates(dt)
        K.reset_max_overlap(f)
        self._dt = dt
        n = self.settings.substeps
        h = dt / n
        if self.serial:  # one launch for all the sub-steps
            K.serial_substeps(f, self.cur, h, n)
            self.cur = (self.cur + n) % 2
        else:
            for _ in range(n):
                K.substep(f, self.cur, h)
                self.cur = 1 - self.cur
        self.steps += 1
        self._report = self._read_state()

    def _read_state(self) -> dict:
        """One device→host copy of the blocks' pose, velocity and overlap; keeps ``pose`` (centroids [B, 2] [m],
        angles [B] [rad]) for the probes and the candidate-list check, and the step's health and statistics."""
        K.pack_block_state(self.fields)
        table = self.fields.packed.to_numpy().astype(np.float64)
        self.pose = (table[:, 0:2], table[:, 2])
        self._velocity = (table[:, 3:5], table[:, 5])
        speed = np.linalg.norm(table[:, 3:5], axis=1) + self._radius * np.abs(table[:, 5])
        self._recent_speed = [*self._recent_speed[1 - IMPACT_MEMORY:], speed]
        return {"table": table, "speed": speed, "health": self._health(table, speed)}

    def _health(self, table: np.ndarray, speed: np.ndarray) -> Health:
        s = self.settings
        position, angle, overlap = table[:, 0:2], table[:, 2], table[:, 6]
        overflow = int(table[0, 8])
        finite = np.isfinite(position).all(axis=1) & np.isfinite(angle) & np.isfinite(speed)
        where = f"after DEM step {self.steps}"
        if not finite.all():
            name = self.names[int(np.flatnonzero(~finite)[0])]
            return Health(math.inf, f"block '{name}' has a non-finite pose or velocity {where}; "
                          "raise dem.substeps or lower time.dt")
        fastest = int(np.argmax(speed))
        if speed[fastest] > s.max_speed:
            return Health(float(speed[fastest]),
                          f"block '{self.names[fastest]}' moves at {speed[fastest]:.3g} m/s (> dem.max_speed = "
                          f"{s.max_speed:g}) {where}, at x={position[fastest, 0]:.4g} m, z={position[fastest, 1]:.4g} "
                          f"m; the contacts are unstable: raise dem.substeps or lower {self._stiffness_key}")
        deepest = int(np.argmax(overlap))
        if overlap[deepest] > s.max_overlap:
            impact = float(np.max(self._recent_speed, axis=0)[deepest])
            # a quarter of the limit, of the wall contact's reach: the estimate is one corner contact, and a block that
            # lands on a corner swings its face down onto the floor after it (measured: twice the corner's overlap)
            target = 0.25 * s.max_overlap * 0.5 * s.particle_spacing
            advice = overlap_advice(s.law, self._bodies[deepest], impact, target, self._dt,
                                    s.design)
            return Health(float(speed.max()),
                          f"block '{self.names[deepest]}' overlaps a partner by {overlap[deepest]:.3g} of the contact "
                          f"reach (> dem.max_overlap = {s.max_overlap:g}) {where}, at x={position[deepest, 0]:.4g} m, "
                          f"z={position[deepest, 1]:.4g} m, having moved at up to {impact:.3g} m/s: the springs are "
                          f"too soft for that impact; {advice}")
        if overflow:
            return Health(float(speed.max()),
                          f"a block particle has {overflow} simultaneous contacts (capacity {HISTORY_SLOTS}) {where}; "
                          f"blocks are interpenetrating: raise dem.substeps or {self._stiffness_key}")
        return Health(float(speed.max()))

    @property
    def _stiffness_key(self) -> str:
        """The key that sets the normal spring: dem.design_speed (block law) or dem.alpha_kn (particle law)."""
        return "dem.design_speed" if self.settings.law.stiffness == "block" else "dem.alpha_kn"

    # --- the stage's reports ------------------------------------------------------------------------------
    def check_health(self) -> Health:
        return self._report["health"]

    def stable_dt(self) -> float:
        return self.settings.stable_dt(self._report["health"].max_speed)

    def statistic_specs(self):
        return STATISTICS

    def statistics(self) -> dict[str, float]:
        table = self._report["table"]
        return {"block_max_speed": self._report["health"].max_speed, "contact_count": int(table[:, 7].sum()),
                "max_overlap": float(table[:, 6].max())}

    def step_view(self) -> dict[str, object]:
        return {"block_pose": BlockPose(*self.pose)}

    def frame(self) -> dict[str, object]:
        """Host copy of the blocks' state, in block order."""
        f = self.fields
        fields = {"position": f.pos, "angle": f.angle, "velocity": f.vel, "angular_velocity": f.omega,
                  "contact_force": f.force_contact, "contact_torque": f.torque_contact,
                  "external_force": f.force_ext, "external_torque": f.torque_ext}
        state = {key: value.to_numpy().astype(np.float64) for key, value in fields.items()}
        points, forces = self.contacts()
        return {"blocks": BlockState(**state, contact_points=points, contact_forces=forces,
                                     particle_position=self.particle_positions())}

    def counts(self) -> dict[str, int]:
        f = self.fields
        return {"blocks": f.block_count, "block_particles": f.particle_count, "supports": f.support_count}

    def contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """(points [c, 2] [m], forces on the block particles [c, 2] [N/m]) of the last sub-step's contacts."""
        f = self.fields
        count = f.contact_count.to_numpy()[: f.particle_count]
        active = np.arange(HISTORY_SLOTS)[None, :] < count[:, None]
        points = f.contact_point.to_numpy()[: f.particle_count][active]
        forces = f.contact_force.to_numpy()[: f.particle_count][active]
        return points.astype(np.float64), forces.astype(np.float64)

    def particle_positions(self) -> np.ndarray:
        """Block particle positions [P, 2] [m], block by block (``offsets`` delimit the blocks)."""
        f = self.fields
        return f.x.to_numpy()[: f.particle_count].astype(np.float64)
