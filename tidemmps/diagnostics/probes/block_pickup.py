"""``[[probe]] kind = "block_pickup"``: what each armour block does under the waves, and what the earlier criterion
of the paper's authors would have predicted for it.

Per block, from its pose after ``settle_time`` (the blocks settling on their supports at the start) to the end of
the run: the time of first motion, the largest rotation (signed: counter-clockwise positive in the
z-up frame of the recordings, so that with the sea on the left a block rolled landward, clockwise, turns
negative), the largest lift of its centroid, its final displacement and rotation, and whether it left its place
(its centroid ended more than ``leave_distance`` from where it started). The rerun event log and the probe's own
HDF5 events get a line at each first motion and each departure; the value per frame is the number of blocks that
have left their place so far. ``results()`` is the table written to ``run.json``, ``/blocks/pickup`` and the end of
``tidemmps run``.

The earlier criterion (Gotoh et al. 2007, docs/physics.md §10.3): the Isbash/CERC stability of armour in a
current, U_c = y √(2 g (S_r − 1) D (cos θ − sin θ)), with D the block's thickness (its smaller side), S_r = ρ_b/ρ,
θ its initial inclination and y the Isbash constant (0.86, an exposed block); U the largest speed of the water
beside the block over the run (the mean speed of the water particles, outside any mound, within the block's
half-diagonal + 2 l0 of its centroid, at the output frames). U/U_c > 1 predicts that it moves.
"""

from __future__ import annotations

from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from tidemmps.contract.frames import Event
from tidemmps.contract.kinds import FLUID
from tidemmps.diagnostics.probes.base import Probe, ProbeTable


class BlockPickupTable(ProbeTable):
    """``[[probe]] kind = "block_pickup"``: per block, first motion, largest rotation and lift, final displacement,
    whether it left its place, and the Isbash/CERC prediction from the water's speed beside it."""

    needs_blocks: ClassVar[bool] = True
    kind: Literal["block_pickup"] = Field("block_pickup", description="Probe type.")
    settle_time: float = Field(0.5, ge=0, description="Time the blocks take to settle on their supports at the "
                               "start [s]: every measure is taken from their pose then.")
    motion_distance: float = Field(0.0, ge=0, description="Centroid shift that counts as first motion [m]; 0 = "
                                   "0.1 d0.")
    motion_rotation_deg: float = Field(1.0, gt=0, description="Rotation that counts as first motion [deg].")
    leave_distance: float = Field(0.0, ge=0, description="Final centroid shift that counts as having left its "
                                  "place [m]; 0 = 2 d0 (half the thickness of the paper's 4 d0 blocks).")
    isbash_constant: float = Field(0.86, gt=0, description="y of the Isbash criterion [-] (0.86 exposed, 1.20 "
                                   "embedded).")
    blocks: list[str] = Field(default_factory=list, description="Blocks watched; empty = every block.")


class BlockPickupProbe(Probe):
    """Tracks every watched block's pose after each step and the water beside it at each frame."""

    Table, kind, units, events = BlockPickupTable, "block_pickup", "1", True
    observes_steps = True

    def __init__(self, name, names, index, centers, angles, thickness, reach, density, spacing, water,
                 t: BlockPickupTable):
        super().__init__(name)
        self.names, self.index = list(names), np.asarray(index, dtype=int)  # index: the blocks' places in the pose
        self.start, self.start_angle = np.asarray(centers, float), np.asarray(angles, float)
        self.thickness, self.reach, self.density = (np.asarray(a, float) for a in (thickness, reach, density))
        d0, l0 = spacing
        self.l0 = l0
        self.gravity, self.water_density = water  # [m/s²], [kg/m³]
        self.motion_distance = t.motion_distance or 0.1 * d0
        self.motion_rotation = np.radians(t.motion_rotation_deg)
        self.leave_distance = t.leave_distance or 2.0 * d0
        self.y = t.isbash_constant
        self.settle_time = t.settle_time
        n = len(self.names)
        self.first_motion = np.full(n, np.nan)
        self.rotation_max, self.rotation_min = np.zeros(n), np.zeros(n)
        self.lift = np.zeros(n)
        self.position, self.angle = self.start.copy(), self.start_angle.copy()
        self.left = np.zeros(n, dtype=bool)
        self.speed = np.zeros(n)  # largest water speed beside the block [m/s]
        self._pending: list[Event] = []

    @classmethod
    def from_table(cls, t, context):
        names = list(context.block_names)
        watched = [names.index(n) for n in t.blocks] if t.blocks else list(range(len(names)))
        pick = np.asarray(watched, dtype=int)
        return cls(t.name, [names[i] for i in watched], pick, context.block_centers[pick], context.block_angles[pick],
                   np.asarray(context.block_thickness)[pick], np.asarray(context.block_reach)[pick],
                   np.asarray(context.block_density)[pick], (context.block_spacing, context.particle_spacing),
                   (context.gravity, context.water_density), t)

    # --- per step: the pose --------------------------------------------------------------------------------
    def observe_step(self, time, view):
        pose = view["block_pose"]
        position, angle = pose.position[self.index], pose.angle[self.index]
        if time <= self.settle_time:  # the reference pose: the blocks settled on their supports
            self.start, self.start_angle = position.copy(), angle.copy()
            self.position, self.angle = position, angle
            return
        shift = np.linalg.norm(position - self.start, axis=1)
        turn = angle - self.start_angle
        self.rotation_max = np.maximum(self.rotation_max, turn)
        self.rotation_min = np.minimum(self.rotation_min, turn)
        self.lift = np.maximum(self.lift, position[:, 1] - self.start[:, 1])
        moving = np.isnan(self.first_motion) & ((shift > self.motion_distance) | (np.abs(turn) > self.motion_rotation))
        for k in np.flatnonzero(moving):
            self.first_motion[k] = time
            self._pending.append(Event(float(time), self.name, self.names[k], float(shift[k]), float(turn[k])))
        left = ~self.left & (shift > self.leave_distance)
        for k in np.flatnonzero(left):
            self._pending.append(Event(float(time), self.name, self.names[k], float(shift[k]), float(turn[k]),
                                       what="left its place"))
        self.left |= left
        self.position, self.angle = position, angle

    def take_events(self):
        events, self._pending = self._pending, []
        return events

    # --- per frame: the water beside each block --------------------------------------------------------------
    def measure(self, snap):
        p = snap.particles
        if p is not None:
            water = p.kind == FLUID
            if p.mound_mask is not None:
                water &= ~np.asarray(p.mound_mask, dtype=bool)
            x, v = p.position[water], p.velocity[water]
            if len(x):
                from scipy.spatial import cKDTree  # here: every command imports the probes, few run them

                tree = cKDTree(x)  # one tree a frame: the blocks' neighbourhoods cost O(B log N), not O(B N)
                for k, near in enumerate(tree.query_ball_point(self.position, self.reach + 2.0 * self.l0)):
                    if near:
                        self.speed[k] = max(self.speed[k], float(np.linalg.norm(v[near].mean(axis=0))))
        return np.array([float(self.left.sum())])

    # --- the table --------------------------------------------------------------------------------------------
    def critical_speed(self) -> np.ndarray:
        """U_c [m/s] of the Isbash criterion for each block."""
        slope = np.abs(self.start_angle)
        factor = np.clip(np.cos(slope) - np.sin(slope), 0.0, None)
        relative = self.density / self.water_density - 1.0
        return self.y * np.sqrt(2.0 * self.gravity * relative * self.thickness * factor)

    def results(self) -> list[dict]:
        """One row per block (SI; angles in degrees, counter-clockwise positive)."""
        rows = []
        critical = self.critical_speed()
        for k, name in enumerate(self.names):
            larger = abs(self.rotation_max[k]) >= abs(self.rotation_min[k])
            turn = self.rotation_max[k] if larger else self.rotation_min[k]
            rows.append({
                "block": name,
                "first_motion_s": None if np.isnan(self.first_motion[k]) else float(self.first_motion[k]),
                "max_rotation_deg": float(np.degrees(turn)),
                "max_ccw_rotation_deg": float(np.degrees(self.rotation_max[k])),
                "max_cw_rotation_deg": float(np.degrees(self.rotation_min[k])),
                "max_lift_m": float(self.lift[k]),
                "final_displacement_m": float(np.linalg.norm(self.position[k] - self.start[k])),
                "final_rotation_deg": float(np.degrees(self.angle[k] - self.start_angle[k])),
                "left_place": bool(self.left[k]),
                "max_water_speed_m_s": float(self.speed[k]),
                "isbash_critical_speed_m_s": float(critical[k]),
                # None where cos θ − sin θ ≤ 0: the slope alone exceeds what the criterion can hold
                "isbash_ratio": float(self.speed[k] / critical[k]) if critical[k] > 0 else None,
                "isbash_predicts_motion": bool(self.speed[k] > critical[k]),
            })
        return rows


def format_results(rows: list[dict]) -> str:
    """The table printed at the end of ``tidemmps run``."""
    lines = ["block pick-up (rotation counter-clockwise positive, z up; sea on the left: landward roll < 0):",
             f"  {'block':<12} {'moved at':>9} {'max rot':>9} {'max lift':>9} {'final d':>9} {'left':>5} "
             f"{'U/U_c':>6}"]
    for r in rows:
        moved = "-" if r["first_motion_s"] is None else f"{r['first_motion_s']:.3f} s"
        lines.append(f"  {r['block']:<12} {moved:>9} {r['max_rotation_deg']:>7.2f}° {r['max_lift_m'] * 1e3:>6.1f} mm "
                     f"{r['final_displacement_m'] * 1e3:>6.1f} mm {'yes' if r['left_place'] else 'no':>5} "
                     + (f"{r['isbash_ratio']:>6.2f}" if r["isbash_ratio"] is not None else f"{'-':>6}"))
    return "\n".join(lines)
