"""Rigid blocks under spring–dashpot contacts, sub-stepped (physics.md §5–6):

    advance(Δt):  make sure the candidate lists are valid for the whole step
                  repeat substeps times (Δt_DEM = Δt / substeps):
                      contact forces (history kept per pair, released on separation) → block sums
                      → V, ω, r_G, θ by symplectic Euler → particles rebuilt from the poses
                  check the blocks' health (NaN, speed, overlap)

External forces on the blocks (the fluid's, written into ``fields.force_ext`` by the coupling) are held
constant over the sub-steps. Candidate partners come from a Verlet list of radius d0 (1 + SKIN), rebuilt whenever a
particle could otherwise move more than SKIN d0 / 2 before the next check.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import taichi as ti

from tidemmps.dem import kernels_contact as K
from tidemmps.dem.contact_law import ContactLaw
from tidemmps import runtime
from tidemmps.dem.fields import CANDIDATE_SLOTS, HISTORY_SLOTS, SERIAL_PARTICLE_LIMIT, DEMFields
from tidemmps.errors import SimulationError
from tidemmps.geometry.blocks import BlockShape
from tidemmps.particles.cell_list import CellList
from tidemmps.runtime import real_dtype

SKIN = 0.5  # Verlet skin [d0]


@dataclass(frozen=True)
class DEMSettings:
    particle_spacing: float                     # d0 [m]
    substeps: int = 10
    law: ContactLaw = field(default_factory=ContactLaw)
    gravity: float = 9.81                       # [m/s²], towards −z
    max_speed: float = 20.0                     # [m/s]
    max_overlap: float = 0.5                    # [fraction of the contact reach]
    bounds: tuple[float, float, float, float] = (0.0, 1.0, 0.0, 1.0)  # domain [m]


@dataclass(frozen=True)
class DEMReport:
    max_speed: float        # fastest block particle [m/s]
    contact_count: int      # active particle contacts in the last sub-step
    max_overlap: float      # largest overlap during the step, as a fraction of the contact reach [-]


class DEMSolver:
    """Blocks, support discs and wall segments; ``advance(dt)`` runs one outer step of sub-steps."""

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
        self.cells = CellList(p + sup, (x0 - margin, z0 - margin), (x1 + margin, z1 + margin), self.list_radius,
                              CANDIDATE_SLOTS)
        self.serial = bool(runtime.LIGHT_LOOPS_SERIAL and p <= SERIAL_PARTICLE_LIMIT)
        self.cur = 0
        self.neighbor_builds = 0
        self.steps = 0
        self._build_pose = None
        self._read_state()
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
        c[None].block_count, c[None].particle_count = f.block_count, f.particle_count
        c[None].support_count, c[None].segment_count = f.support_count, f.segment_count
        f.pos.from_numpy(np.array([b.center for b in shapes], dtype))
        f.angle.from_numpy(np.array([b.angle for b in shapes], dtype))
        held = [b.fixed or b.release_time > 0 for b in shapes]
        f.vel.from_numpy(np.array([(0.0, 0.0) if h else b.velocity for b, h in zip(shapes, held)], dtype))
        f.omega.from_numpy(np.array([0.0 if h else b.angular_velocity for b, h in zip(shapes, held)], dtype))
        f.mass.from_numpy(np.array([b.mass for b in shapes], dtype))
        f.inertia.from_numpy(np.array([b.inertia for b in shapes], dtype))
        f.movable.from_numpy(np.array([0 if b.fixed or b.release_time > 0 else 1 for b in shapes], np.int32))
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
        overflow = K.gather_candidates(f, self.cells, self.list_radius)
        if overflow:
            raise SimulationError(
                f"DEM candidate list overflow: a block particle has {overflow} partners within "
                f"{self.list_radius:.4g} m (capacity {CANDIDATE_SLOTS}); blocks are interpenetrating — "
                "raise dem.substeps or dem.alpha_kn")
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

    def advance(self, dt: float, time: float = 0.0) -> DEMReport:
        """One outer step of ``dt`` starting at ``time`` [s]."""
        f = self.fields
        if self._pending_release:
            self.release(time)
        self._ensure_candidates(dt)
        K.reset_max_overlap(f)
        h = dt / self.settings.substeps
        for _ in range(self.settings.substeps):
            K.substep(f, self.serial, self.cur, h)
            self.cur = 1 - self.cur
        self.steps += 1
        return self.check_health()

    def _read_state(self) -> np.ndarray:
        """One device→host copy of the blocks' pose, velocity and overlap; keeps ``pose`` (centroids [B, 2] [m],
        angles [B] [rad]) for the probes and the candidate-list check."""
        K.pack_block_state(self.fields)
        table = self.fields.packed.to_numpy().astype(np.float64)
        self.pose = (table[:, 0:2], table[:, 2])
        self._velocity = (table[:, 3:5], table[:, 5])
        return table

    def check_health(self) -> DEMReport:
        """Max block-particle speed etc.; raises SimulationError naming the block on NaN, speed or overlap."""
        f, s = self.fields, self.settings
        table = self._read_state()
        position, angle, velocity, omega = table[:, 0:2], table[:, 2], table[:, 3:5], table[:, 5]
        overlap = table[:, 6]
        overflow = int(table[0, 8])
        speed = np.linalg.norm(velocity, axis=1) + self._radius * np.abs(omega)
        finite = np.isfinite(position).all(axis=1) & np.isfinite(angle) & np.isfinite(speed)
        where = f"after DEM step {self.steps}"
        if not finite.all():
            name = self.names[int(np.flatnonzero(~finite)[0])]
            raise SimulationError(f"block '{name}' has a non-finite pose or velocity {where}; "
                                  "raise dem.substeps or lower time.dt")
        fastest = int(np.argmax(speed))
        if speed[fastest] > s.max_speed:
            raise SimulationError(
                f"block '{self.names[fastest]}' moves at {speed[fastest]:.3g} m/s (> dem.max_speed = "
                f"{s.max_speed:g}) {where}, at x={position[fastest, 0]:.4g} m, z={position[fastest, 1]:.4g} m; "
                "the contacts are unstable: raise dem.substeps or lower dem.alpha_kn")
        deepest = int(np.argmax(overlap))
        if overlap[deepest] > s.max_overlap:
            raise SimulationError(
                f"block '{self.names[deepest]}' overlaps a partner by {overlap[deepest]:.3g} of the contact reach "
                f"(> dem.max_overlap = {s.max_overlap:g}) {where}, at x={position[deepest, 0]:.4g} m, "
                f"z={position[deepest, 1]:.4g} m; the springs are too soft for the impact: raise dem.alpha_kn "
                "(and dem.substeps if the check asks)")
        if overflow:
            raise SimulationError(
                f"a block particle has {overflow} simultaneous contacts (capacity {HISTORY_SLOTS}) {where}; "
                "blocks are interpenetrating: raise dem.alpha_kn or dem.substeps")
        return DEMReport(float(speed.max()), int(table[:, 7].sum()), float(overlap.max()))

    # --- output -------------------------------------------------------------------------------------------
    def frame(self) -> dict[str, np.ndarray]:
        """Host copy of the blocks' state, in block order (keys and units as ``recorders.base.BlockState``)."""
        f = self.fields
        fields = {"position": f.pos, "angle": f.angle, "velocity": f.vel, "angular_velocity": f.omega,
                  "contact_force": f.force_contact, "contact_torque": f.torque_contact,
                  "external_force": f.force_ext, "external_torque": f.torque_ext}
        return {key: value.to_numpy().astype(np.float64) for key, value in fields.items()}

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
