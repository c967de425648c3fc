"""Water ↔ blocks, the indirect coupling of Gotoh et al. (2008) (docs/physics.md §7), and the consistent variant.

Water particles never see block particles in the MPS sums. Instead, every MPS step:

1. ``apply`` (an MPS body force, right after the predictor): a water particle within (l0 + d0)/2 of a block
   particle feels a quadratic drag on its velocity *normal* to the nearest block face, relative to that block
   particle, u_n ← f(Δt K_b |u_n|) u_n, K_b = ½ C_Db (1 − γ_b)/γ_b / d0 (eq. 20; f as ``mps.porous.drag_factor``,
   stable for any Δt and exact in steady flow). u_n is taken without the predictor's Δt g, which the same step's
   pressure takes out again: a drag on it would act in still water (docs/physics.md §7.4). The momentum
   it removes is summed per block (its reaction, ``drag_force``, acts on the block in the consistent mode).
   Solid blocks (fixed, ``solid = true``: MPS walls) are skipped.
2. ``advance`` (after the pressure solve): the band integral of the water pressure over each block's faces
   (eqs. 18–19, face-only rule). A water particle belongs to the band of face F when its perpendicular foot lies
   on F and it is 0 < s ≤ r_elb outside F (the nearest such face if two qualify); particles inside any block
   outline take no part. Each face is cut into slots of about ``SLOT_LENGTH`` l0; each slot carries its share of
   the face with the mean pressure of its band particles (dividing by the actual count, not the specification's
   ΔA = d0²/r_elb per particle, makes the force independent of how many particles sit in the band). A slot with
   no band water — against a wall, a support, another block, or out of the water — takes the hydrostatic pressure
   of the block's head fit, the least-squares plane through the piezometric heads z + p/(ρ g) of all its band
   particles (docs/physics.md §7.1). Two forces are kept: ``paper`` with the pressures as sampled, and
   ``consistent`` with each band pressure extrapolated hydrostatically to its slot's centre c, p_j + ρ g⃗·(c − r_j)
   (exact buoyancy with α_b = 1 for a linear pressure field).
   The held external load of the DEM becomes α_b F_mode (+ the drag reaction when enabled).

Block outlines must be convex (rectangles and convex polygons): "inside" means behind every face.
"""


import numpy as np
import taichi as ti

from tidemmps import runtime
from tidemmps.contract.frames import BlockLoads
from tidemmps.contract.kinds import FLUID
from tidemmps.contract.stage import Health, Stage
from tidemmps.coupling.outlines import buoyancy_reference, outward_faces
from tidemmps.coupling.settings import CouplingSettings
from tidemmps.mps.porous import drag_factor
from tidemmps.particles.cell_list import CellList
from tidemmps.particles.planar import cross, rotate
from tidemmps.runtime import real_dtype

SLOT_LENGTH = 2.0  # length of a face slot, in water particle spacings l0


@ti.data_oriented
class FluidBlockCoupling(Stage):
    """Band pressure forces and overlap drag between one MPS solver and one DEM solver, the ``fluid_blocks`` stage.

    It sits between the two in the stage list: ``apply`` (the overlap drag) runs inside the MPS step as one of its
    body forces; ``advance`` (after the MPS step, before the DEM step) hands the band pressure to the blocks.
    """

    name = "fluid_blocks"

    def __init__(self, fluid, blocks, settings: CouplingSettings):
        self.fluid, self.blocks, self.settings = fluid, blocks, settings
        shapes = blocks.shapes
        faces = [outward_faces(s.outline) for s in shapes]
        counts = [len(f[0]) for f in faces]
        b, n = len(shapes), fluid.state.count
        dtype = real_dtype()
        self.block_count = b
        self.dem = blocks.fields
        self.porous = ti.field(ti.i32, b)  # 1: water flows through the block (against the overlap drag); 0: solid
        self.porous.from_numpy(np.array([0 if s.solid else 1 for s in shapes], np.int32))
        self.face_a = ti.Vector.field(2, float, sum(counts))
        self.face_b = ti.Vector.field(2, float, sum(counts))
        self.face_n = ti.Vector.field(2, float, sum(counts))
        self.face_begin = ti.field(ti.i32, b + 1)
        self.reach = ti.field(float, b)                  # bounding radius of the outline [m]
        self.face_a.from_numpy(np.concatenate([f[0] for f in faces]).astype(dtype))
        self.face_b.from_numpy(np.concatenate([f[1] for f in faces]).astype(dtype))
        self.face_n.from_numpy(np.concatenate([f[2] for f in faces]).astype(dtype))
        self.face_begin.from_numpy(np.concatenate([[0], np.cumsum(counts)]).astype(np.int32))
        self.reach.from_numpy(np.array([np.linalg.norm(s.outline, axis=1).max() for s in shapes], dtype))
        # every face cut into slots of about SLOT_LENGTH l0 (the unit the band is averaged over)
        lengths = np.concatenate([np.linalg.norm(f[1] - f[0], axis=1) for f in faces])
        slots = np.maximum(1, np.rint(lengths / (SLOT_LENGTH * settings.fluid_spacing))).astype(np.int32)
        self.slot_begin = ti.field(ti.i32, len(slots) + 1)
        self.slot_begin.from_numpy(np.concatenate([[0], np.cumsum(slots)]).astype(np.int32))
        self.slot_count = ti.field(ti.i32, int(slots.sum()))          # band particles of each slot, this step
        self.slot_sums = ti.Vector.field(3, float, int(slots.sum()))  # Σp, Σp t, Σp_centre
        self.head_sums = ti.Vector.field(5, float, b)  # per block: Σ1, Σx, Σx², Σh, Σx h over its band (x from r_G)
        # per block, per step
        self.force_paper = ti.Vector.field(2, float, b)      # band sum with the sampled pressure [N/m]
        self.torque_paper = ti.field(float, b)
        self.force_consistent = ti.Vector.field(2, float, b)  # band sum with the foot pressure [N/m]
        self.torque_consistent = ti.field(float, b)
        self.drag_force = ti.Vector.field(2, float, b)        # reaction of the overlap drag [N/m]
        self.drag_torque = ti.field(float, b)
        # per water particle, scratch
        self.dv = ti.Vector.field(2, float, n)
        self.highlight = ti.field(ti.i32, n)                 # 1: in the band of the highlighted block
        self.paper_mode = int(settings.mode == "paper")
        # the blocks by cell, cells as wide as the largest reach + band: the blocks whose band may hold a water
        # particle are those in the 3 x 3 cells around it, so the band sums cost O(water), not O(water x blocks)
        x0, x1, z0, z1 = fluid.settings.bounds
        margin = fluid.settings.grid_margin
        self.state = fluid.state  # the water, for the band visit
        self.block_cells = CellList(b, (x0 - margin, z0 - margin), (x1 + margin, z1 + margin),
                                    float(self.reach.to_numpy().max()) + settings.band_width, 1)

    # --- 1. overlap drag (an MPS body force) --------------------------------------------------------------
    def apply(self, state, neighbors, dt: float, gravity_step: float) -> None:
        s = self.settings
        d = self.blocks.fields
        _apply_overlap_drag(state, d, self.blocks.cells, self, 0.5 * (s.fluid_spacing + s.block_spacing),
                            s.drag_constant, s.density * s.fluid_spacing**2, dt, gravity_step)

    # --- 2. band pressure force, handed to the DEM as its held load ---------------------------------------
    def advance(self, dt: float, time: float) -> None:
        """The band pressure at t + Δt on the blocks at t, held by the DEM over its sub-steps."""
        s = self.settings
        self.block_cells.sort(self.blocks.fields.pos, self.block_count)
        self._sum_band(s.band_width)
        _hold_fluid_load(self.blocks.fields, self, s.alpha_b, self.paper_mode, int(s.drag_reaction))

    def check_health(self) -> Health:
        return Health()

    def frame(self) -> dict[str, object]:
        """The per-block fluid loads of the scene's mode, before α_b, with the buoyancy reference."""
        paper = self.paper_mode
        force = self.force_paper if paper else self.force_consistent
        torque = self.torque_paper if paper else self.torque_consistent
        s, state, d = self.settings, self.fluid.state, self.blocks.fields
        water = state.x.to_numpy().astype(np.float64)[state.kind.to_numpy() == FLUID]
        reference = buoyancy_reference(self.blocks.shapes, _host(d.pos), _host(d.angle), water, s.fluid_spacing,
                                       s.density * s.gravity)
        band = state.by_id(self.highlight.to_numpy() > 0) if s.highlight_block >= 0 else None
        return {"loads": BlockLoads(_host(force), _host(torque), _host(self.drag_force), _host(self.drag_torque),
                                    reference, band)}

    def band_forces(self, band_width: float | None = None) -> dict[str, np.ndarray]:
        """Both band forces of the last step, [B, 2] [N/m]: ``paper`` and ``consistent``. With ``band_width`` [m]
        (at most the scene's r_elb, which sized the block cells) they are summed over that band instead, from the
        same water: a diagnostic of the band's width; the loads the DEM holds and the recorded ones stay the
        scene's."""
        if band_width is None:
            return {"paper": _host(self.force_paper), "consistent": _host(self.force_consistent)}
        s = self.settings
        if not 0.0 < band_width <= s.band_width:
            raise ValueError(f"band width {band_width:g} m is not in (0, {s.band_width:g}] m, the scene's r_elb")
        self._sum_band(band_width)
        forces = {"paper": _host(self.force_paper), "consistent": _host(self.force_consistent)}
        self._sum_band(s.band_width)  # the scene's sums again, for the recorders
        return forces

    def _sum_band(self, band_width: float) -> None:
        """The band pressure integrals and the face forces of both modes over ``band_width`` [m] (docs/physics.md
        §7.1), from the water and the block poses as they are."""
        s = self.settings
        _integrate_band_pressure(self.fluid.state, self.blocks.fields, self.block_cells, self, band_width,
                                 s.density * s.gravity, s.highlight_block)
        _sum_face_forces(self.blocks.fields, self, s.density * s.gravity, s.fluid_spacing, 0.5 * band_width)


def _host(field) -> np.ndarray:
    return field.to_numpy().astype(np.float64)


@runtime.float_types
def _types() -> None:
    global Nearest
    Nearest = ti.types.struct(r2=float, index=ti.i32)


@ti.func
def _visit_nearest_block_particle(cp: ti.template(), point, i, k, found):
    """The nearest particle of a porous block so far, its squared distance (supports are not block particles; solid
    blocks are walls to the water)."""
    d = cp.dem
    if k < d.particle_count and cp.porous[d.owner[k]]:
        r2 = (d.x[k] - point).dot(d.x[k] - point)
        if r2 < found.r2:
            found = Nearest(r2=r2, index=k)
    return found


@ti.kernel
def _apply_overlap_drag(state: ti.template(), d: ti.template(), cells: ti.template(), cp: ti.template(),
                        reach: float, k_drag: float, water_mass: float, dt: float, g_dt: float):
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for b in range(cp.block_count):
        cp.drag_force[b] = ti.Vector([0.0, 0.0])
        cp.drag_torque[b] = 0.0
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)  # per-block sums in a fixed order: reproducible runs
    for i in range(state.active[None]):
        cp.dv[i] = ti.Vector([0.0, 0.0])
        if state.kind[i] == FLUID:
            xi = state.x[i]
            nearest = cells.fold_stencil(xi, _visit_nearest_block_particle, cp, i,
                                         Nearest(r2=reach * reach, index=-1)).index
            if nearest >= 0:
                b = d.owner[nearest]
                cs, sn = ti.cos(d.angle[b]), ti.sin(d.angle[b])
                q = rotate(xi - d.pos[b], cs, -sn)  # body frame
                normal = ti.Vector([0.0, 0.0])
                closest = 1e30
                for face in range(cp.face_begin[b], cp.face_begin[b + 1]):
                    a, e = cp.face_a[face], cp.face_b[face]
                    t = ti.math.clamp((q - a).dot(e - a) / (e - a).dot(e - a), 0.0, 1.0)
                    gap = (q - (a + t * (e - a))).norm()
                    if gap < closest:
                        closest, normal = gap, cp.face_n[face]
                n = rotate(normal, cs, sn)
                u_n = (state.v[i] + ti.Vector([0.0, g_dt]) - d.v[nearest]).dot(n)  # u* without its g dt
                change = u_n * (drag_factor(dt * k_drag * ti.abs(u_n)) - 1.0)
                dv = change * n
                cp.dv[i] = dv
                reaction = -water_mass * dv / dt  # force of the water on the block
                cp.drag_force[b] += reaction
                cp.drag_torque[b] += cross(xi - d.pos[b], reaction)
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        state.v[i] += cp.dv[i]
        state.x[i] += dt * cp.dv[i]


@ti.func
def inside_outline(cp, b, q) -> ti.i32:
    inside = 1
    for face in range(cp.face_begin[b], cp.face_begin[b + 1]):
        if (q - cp.face_a[face]).dot(cp.face_n[face]) > 0.0:
            inside = 0
    return inside


@ti.kernel
def _integrate_band_pressure(state: ti.template(), d: ti.template(), cells: ti.template(), cp: ti.template(),
                             band: float, rho_g: float, highlight: ti.i32):
    """Per face slot: the count of band particles, the sums of p and p·t as sampled (t the foot's position along
    the face, 0 at A, 1 at B) and of p extrapolated hydrostatically to the slot's centre; per block, the sums of
    the head fit. The blocks near each water particle come from ``cells`` (the blocks by cell)."""
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for slot in range(cp.slot_count.shape[0]):
        cp.slot_count[slot] = 0
        cp.slot_sums[slot] = ti.Vector([0.0, 0.0, 0.0])
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for b in range(cp.block_count):
        cp.head_sums[b] = ti.Vector([0.0, 0.0, 0.0, 0.0, 0.0])
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)  # per-slot sums in a fixed order: reproducible runs
    for i in range(state.active[None]):
        cp.highlight[i] = 0
        if state.kind[i] == FLUID:
            xi = state.x[i]
            if cells.fold_stencil(xi, _visit_covering_block, cp, i, 0) == 0:
                cells.fold_stencil(xi, _visit_band_of_block, cp, i, ti.Vector([band, rho_g, highlight]))


@ti.func
def _visit_covering_block(cp: ti.template(), x, i, b, covered):
    """covered = 1 once ``x`` lies inside block b's outline (such water takes part in no band)."""
    rel = x - cp.dem.pos[b]
    if covered == 0 and rel.dot(rel) < cp.reach[b] ** 2:
        cs, sn = ti.cos(cp.dem.angle[b]), ti.sin(cp.dem.angle[b])
        if inside_outline(cp, b, rotate(rel, cs, -sn)):
            covered = 1
    return covered


@ti.func
def _visit_band_of_block(cp: ti.template(), xi, i, b, params):
    """Add water particle i to the slot of block b's face whose band holds it; ``params`` = (band [m], ρ g
    [Pa/m], the highlighted block)."""
    band, rho_g = params[0], params[1]
    d = cp.dem
    rel = xi - d.pos[b]
    if rel.dot(rel) < (cp.reach[b] + band) ** 2:
        cs, sn = ti.cos(d.angle[b]), ti.sin(d.angle[b])
        chosen, along = band_face(cp, b, rotate(rel, cs, -sn), band)
        if chosen >= 0:
            p = cp.state.p[i]
            first = cp.slot_begin[chosen]
            slots = cp.slot_begin[chosen + 1] - first
            k = ti.min(ti.cast(along * slots, ti.i32), slots - 1)
            # the pressure extrapolated hydrostatically to the slot's centre c on the face:
            # p + ρ g⃗·(c − r) = p + ρ g (z − z_c)
            a, e = cp.face_a[chosen], cp.face_b[chosen]
            centre = rotate(a + (k + 0.5) / slots * (e - a), cs, sn)  # from r_G, world
            p_centre = p + rho_g * (rel[1] - centre[1])
            cp.slot_count[first + k] += 1
            cp.slot_sums[first + k] += ti.Vector([p, p * along, p_centre])
            head = xi[1] + p / rho_g  # piezometric head z + p/(ρ g) [m]
            cp.head_sums[b] += ti.Vector([1.0, rel[0], rel[0] ** 2, head, rel[0] * head])
            if b == ti.cast(params[2], ti.i32):
                cp.highlight[i] = 1
    return params


@ti.func
def band_face(cp, b, q, band: float):
    """(face, t): the nearest face of block b whose band holds the body-frame point ``q`` (its foot on the face at
    A + t (B − A), 0 < s ≤ ``band`` outside it), or (−1, 0)."""
    best, chosen, along = band, -1, 0.0
    for face in range(cp.face_begin[b], cp.face_begin[b + 1]):
        a, e = cp.face_a[face], cp.face_b[face]
        t = (q - a).dot(e - a) / (e - a).dot(e - a)
        s = (q - a).dot(cp.face_n[face])
        if 0.0 <= t <= 1.0 and 0.0 < s <= best:
            best, chosen, along = s, face, t
    return chosen, along


@ti.func
def head_fit(sums, spacing: float):
    """(H₀, H_x): the least-squares plane h = H₀ + H_x (x − x_G) through the band's heads; H_x = 0 when the band's
    horizontal spread is under one spacing (a level cannot be told from a slope)."""
    count = ti.max(sums[0], 1.0)
    mean_x, mean_h = sums[1] / count, sums[3] / count
    spread = sums[2] / count - mean_x**2
    slope = 0.0
    if spread > spacing**2:
        slope = (sums[4] / count - mean_x * mean_h) / spread
    return mean_h - slope * mean_x, slope


@ti.kernel
def _sum_face_forces(d: ti.template(), cp: ti.template(), rho_g: float, spacing: float, paper_depth: float):
    """Per block, from the slot sums: each slot carries L/S of its face. ``consistent``: the band-mean pressure
    extrapolated to the slot's centre, acting there. ``paper``: the band-mean pressure as sampled, the torque from
    the particles' feet A + t (B − A). A slot without band water (against a wall, a support, another block, or out
    of the water) takes the hydrostatic pressure of the block's head fit at its centre, max(ρ g (H(x) − z), 0); for
    ``paper`` evaluated ``paper_depth`` = r_elb/2 outside the face, where the band means of a full band sit. Sums
    in the body frame (a 2-D cross product is invariant under rotation)."""
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for b in range(cp.block_count):
        cs, sn = ti.cos(d.angle[b]), ti.sin(d.angle[b])
        force_paper, force_cons = ti.Vector([0.0, 0.0]), ti.Vector([0.0, 0.0])
        torque_paper, torque_cons = 0.0, 0.0
        wet = cp.head_sums[b][0] > 0.0
        level, slope = head_fit(cp.head_sums[b], spacing)
        for face in range(cp.face_begin[b], cp.face_begin[b + 1]):
            a, e, n = cp.face_a[face], cp.face_b[face], cp.face_n[face]
            lever_a = cross(a, n)
            lever_e = cross(e - a, n)
            first = cp.slot_begin[face]
            slots = cp.slot_begin[face + 1] - first
            share = (e - a).norm() / slots  # face length per slot
            for k in range(slots):
                count = cp.slot_count[first + k]
                along = (k + 0.5) / slots
                if count > 0:
                    sums = cp.slot_sums[first + k] / count
                    force_paper += -share * sums[0] * n
                    torque_paper += -share * (sums[0] * lever_a + sums[1] * lever_e)
                    force_cons += -share * sums[2] * n
                    torque_cons += -share * sums[2] * (lever_a + along * lever_e)
                elif wet:
                    centre = rotate(a + along * (e - a), cs, sn)   # from r_G, world
                    head = level + slope * centre[0] - d.pos[b][1] - centre[1]
                    p_cons = rho_g * ti.max(head, 0.0)
                    p_paper = rho_g * ti.max(head - paper_depth * rotate(n, cs, sn)[1], 0.0)
                    force_paper += -share * p_paper * n
                    torque_paper += -share * p_paper * (lever_a + along * lever_e)
                    force_cons += -share * p_cons * n
                    torque_cons += -share * p_cons * (lever_a + along * lever_e)
        cp.force_paper[b] = rotate(force_paper, cs, sn)
        cp.force_consistent[b] = rotate(force_cons, cs, sn)
        cp.torque_paper[b] = torque_paper
        cp.torque_consistent[b] = torque_cons


@ti.kernel
def _hold_fluid_load(d: ti.template(), cp: ti.template(), alpha_b: float, paper: ti.i32, reaction: ti.i32):
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for b in range(cp.block_count):
        force, torque = cp.force_consistent[b], cp.torque_consistent[b]
        if paper:
            force, torque = cp.force_paper[b], cp.torque_paper[b]
        d.force_ext[b] = alpha_b * force
        d.torque_ext[b] = alpha_b * torque
        if reaction:
            d.force_ext[b] += cp.drag_force[b]
            d.torque_ext[b] += cp.drag_torque[b]
