"""DEM kernels: candidate lists, one contact sub-step (forces + symplectic Euler), rigid rebuild of particles.

Contact forces are gathered per block particle: particle k evaluates every contact it is in and adds the force
on *itself* to its block. A pair of block particles is therefore evaluated from both sides; with the contact
point at the midpoint of the two centres, the normal n_lk = −n_kl, the tangent t_lk = −t_kl and the relative
velocity v_lk = −v_kl are exact negations in floating point, both sides hold the same spring history, and the two
forces are exactly opposite (action = reaction) without any write to the partner. Physics: docs/physics.md §5.3, §6.
"""

import taichi as ti

from tidemmps import runtime
from tidemmps.dem.contact_law import spring_dashpot_constants
from tidemmps.dem.fields import CANDIDATE_SLOTS, HISTORY_SLOTS
from tidemmps.particles.planar import cross, perp, rotate

_constants = ti.func(spring_dashpot_constants)


@ti.func
def point_velocity(f, b, point):
    return f.vel[b] + f.omega[b] * perp(point - f.pos[b])


@ti.func
def _visit_candidate(f: ti.template(), point, k, j, count):
    """Particle j is a candidate partner of block particle k when it belongs to another block or is a support."""
    d = f.x[j] - point
    radius = f.candidate_radius[None]
    if f.owner[j] != f.owner[k] and d.dot(d) < radius * radius:
        if count < CANDIDATE_SLOTS:
            f.candidates[k, count] = j
        count += 1
    return count


@ti.kernel
def gather_candidates(f: ti.template(), cells: ti.template()) -> ti.i32:
    """For every block particle, the particles of *other* blocks and the supports within the candidate radius."""
    overflow = 0
    for k in range(f.particle_count):
        count = cells.fold_stencil(f.x[k], _visit_candidate, f, k, 0)
        if count > CANDIDATE_SLOTS:
            overflow = ti.max(overflow, count)
            count = CANDIDATE_SLOTS
        f.candidate_count[k] = count
    return overflow


@ti.func
def resolve_contact(f, c, cur: ti.i32, k: ti.i32, slot: ti.i32, partner: ti.i32, n, overlap: float, reach: float,
                    point, v_rel, mass: float, dt: float) -> ti.i32:
    """Spring–dashpot force of one contact of particle k (docs/physics.md §6.2); returns the next free slot.

    ``n``: unit normal from k towards its partner; ``overlap`` [m] out of ``reach`` (d0 for a particle pair,
    d0/2 against a wall: at overlap = reach the centres meet or the centre reaches the wall line);
    ``v_rel``: velocity of k relative to the partner at ``point``; ``mass``: the particle mass the constants scale with.
    """
    e_n_old, e_s_old = 0.0, 0.0
    for h in range(HISTORY_SLOTS):
        if f.partner[cur, k, h] == partner:
            e_n_old, e_s_old = f.e_n[cur, k, h], f.e_s[cur, k, h]
    t = perp(n)
    dz_n = v_rel.dot(n) * dt  # > 0 when approaching
    dz_s = v_rel.dot(t) * dt
    kn, eta_n, ks, eta_s = _constants(c.alpha_kn, c.alpha_cn, c.alpha_ks, c.alpha_cs, c.reference_dt, mass)
    e_n = kn * overlap
    if c.incremental:
        e_n = e_n_old + kn * dz_n
    next_slot = slot
    if e_n > 0.0:  # no tension: a released contact forgets its history
        e_s = e_s_old + ks * dz_s
        d_n = eta_n * dz_n / dt
        d_s = eta_s * dz_s / dt
        normal = ti.max(e_n + d_n, 0.0)  # a dashpot never pulls
        if c.friction >= 0.0 and ti.abs(e_s + d_s) > c.friction * normal:  # Coulomb slider
            e_s = ti.math.sign(e_s + d_s) * c.friction * normal
            d_s = 0.0
        force = -normal * n - (e_s + d_s) * t
        if slot < HISTORY_SLOTS:
            out = 1 - cur
            f.partner[out, k, slot] = partner
            f.e_n[out, k, slot] = e_n
            f.e_s[out, k, slot] = e_s
            f.contact_point[k, slot] = point
            f.contact_force[k, slot] = force
        else:
            ti.atomic_max(f.history_overflow[None], slot + 1)
        b = f.owner[k]
        f.force_contact[b] += force
        f.torque_contact[b] += cross(point - f.pos[b], force)
        ti.atomic_max(f.max_overlap[b], overlap / reach)
        f.block_contacts[b] += 1
        next_slot = slot + 1
    return next_slot


@ti.func
def law_mass(f, c, b: ti.i32, partner: ti.i32, particle_mass: float) -> float:
    """The mass the contact constants scale with: ``particle_mass`` for the particle law; for the block law the
    contact mass 1 / (1/M*_b + 1/M*_partner) of block b and its ``partner`` block (−1: a wall or a support disc;
    a fixed block counts as infinitely heavy; M*_b when neither moves), M* the effective mass at a block's corner.
    Host twin: ``contact_law.contact_mass``."""
    mass = particle_mass
    if c.block_mass:
        inverse = f.inverse_mass[b]
        if partner >= 0:
            inverse += f.inverse_mass[partner]
        mass = f.corner_mass[b]
        if inverse > 0.0:
            mass = 1.0 / inverse
    return mass


@ti.func
def particle_contacts(f, c, cur: ti.i32, k: ti.i32, dt: float, slot: ti.i32) -> ti.i32:
    """The contacts of block particle k with the particles of other blocks and the support discs (its candidates);
    returns the next free history slot."""
    b = f.owner[k]
    xk = f.x[k]
    mk = f.particle_mass[k]
    for s in range(f.candidate_count[k]):
        l = f.candidates[k, s]
        d = f.x[l] - xk
        dist = d.norm()
        if 0.0 < dist < c.d0:
            n = d / dist
            point = xk + 0.5 * dist * n
            v_rel = point_velocity(f, b, point)
            mass = mk
            bl = -1
            if l < f.particle_count:
                bl = f.owner[l]
                v_rel -= point_velocity(f, bl, point)
                ml = f.particle_mass[l]
                mass = 2.0 * mk * ml / (mk + ml)
            slot = resolve_contact(f, c, cur, k, slot, l, n, c.d0 - dist, c.d0, point, v_rel,
                                   law_mass(f, c, b, bl, mass), dt)
    return slot


@ti.func
def wall_contacts(f, c, cur: ti.i32, k: ti.i32, dt: float, slot: ti.i32) -> ti.i32:
    """The contacts of block particle k with the wall segments (reach d0/2 from its centre); returns the next slot."""
    b = f.owner[k]
    xk = f.x[k]
    for g in range(c.segment_count):
        a, e = f.seg_a[g], f.seg_b[g]
        ab = e - a
        u = ti.math.clamp((xk - a).dot(ab) / ab.dot(ab), 0.0, 1.0)
        foot = a + u * ab
        d = foot - xk
        dist = d.norm()
        if 0.0 < dist < 0.5 * c.d0:
            n = d / dist
            slot = resolve_contact(f, c, cur, k, slot, f.particle_count + c.support_count + g, n,
                                   0.5 * c.d0 - dist, 0.5 * c.d0, foot, point_velocity(f, b, foot),
                                   law_mass(f, c, b, -1, f.particle_mass[k]), dt)
    return slot


@ti.func
def integrate_block(f, c, b: ti.i32, dt: float):
    """Symplectic Euler of block b: V += Δt F/M, ω += Δt N/I, then r_G += Δt V, θ += Δt ω (the new velocities)."""
    force = f.force_contact[b] + f.force_ext[b] + f.mass[b] * c.gravity
    torque = f.torque_contact[b] + f.torque_ext[b]
    f.vel[b] += dt * force / f.mass[b]
    f.omega[b] += dt * torque / f.inertia[b]
    f.pos[b] += dt * f.vel[b]
    f.angle[b] += dt * f.omega[b]


@ti.func
def _substep(f, c, cur: ti.i32, dt: float):
    """One DEM sub-step: contact forces from history set ``cur`` (new history into ``1 - cur``), then
    V += Δt F/M, ω += Δt N/I, r_G += Δt V, θ += Δt ω for movable blocks, then particles rebuilt from the poses.
    At a kernel's top level its particle loops run in parallel; inside a serial loop, on its thread."""
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for b in range(f.block_count):
        f.force_contact[b] = ti.Vector([0.0, 0.0])
        f.torque_contact[b] = 0.0
        f.block_contacts[b] = 0
    for k in range(f.particle_count):
        slot = particle_contacts(f, c, cur, k, dt, 0)
        slot = wall_contacts(f, c, cur, k, dt, slot)
        for h in range(HISTORY_SLOTS):
            if h >= slot:
                f.partner[1 - cur, k, h] = -1
        f.contact_count[k] = ti.min(slot, HISTORY_SLOTS)
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for b in range(f.block_count):
        if f.movable[b]:
            integrate_block(f, c, b, dt)
    for k in range(f.particle_count):
        place_particle(f, k)


@ti.kernel
def substep(f: ti.template(), cur: ti.i32, dt: float):
    """One sub-step (``_substep``) with parallel particle loops."""
    _substep(f, f.const[None], cur, dt)


@ti.kernel
def serial_substeps(f: ti.template(), cur: ti.i32, dt: float, count: ti.i32):
    """``count`` sub-steps on one thread in one launch, the history sets alternating from ``cur``: below
    SERIAL_PARTICLE_LIMIT particles, one launch instead of one per sub-step (docs/validation/dem.md)."""
    c = f.const[None]
    ti.loop_config(serialize=True)
    for n in range(count):
        _substep(f, c, (cur + n) % 2, dt)


@ti.func
def place_particle(f, k):
    """r_k = r_G + R(θ) q⁰_k, u_k = V + ω ẑ × R(θ) q⁰_k: particles follow their block, never integrated alone."""
    b = f.owner[k]
    arm = rotate(f.offset[k], ti.cos(f.angle[b]), ti.sin(f.angle[b]))
    f.x[k] = f.pos[b] + arm
    f.v[k] = f.vel[b] + f.omega[b] * perp(arm)


@ti.kernel
def rebuild_particles(f: ti.template()):
    for k in range(f.particle_count):
        place_particle(f, k)


@ti.kernel
def reset_max_overlap(f: ti.template()):
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for b in range(f.block_count):
        f.max_overlap[b] = 0.0


@ti.kernel
def pack_block_state(f: ti.template()):
    """Copy what the host checks every step into one table (one device→host copy): per block
    x, z, θ, u, w, ω, max overlap [fraction of the reach], contact count; the history overflow count in row 0 of the last column."""
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for b in range(f.block_count):
        f.packed[b, 0], f.packed[b, 1] = f.pos[b][0], f.pos[b][1]
        f.packed[b, 2] = f.angle[b]
        f.packed[b, 3], f.packed[b, 4] = f.vel[b][0], f.vel[b][1]
        f.packed[b, 5] = f.omega[b]
        f.packed[b, 6] = f.max_overlap[b]
        f.packed[b, 7] = ti.cast(f.block_contacts[b], float)
        f.packed[b, 8] = 0.0
    f.packed[0, 8] = ti.cast(f.history_overflow[None], float)
