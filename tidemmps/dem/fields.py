"""Device fields of the blocks, their particles, contact histories and fixed boundaries; allocated once.

Particle index ranges: ``[0, particle_count)`` block particles (owner = block index), then
``[particle_count, particle_count + support_count)`` fixed support discs (owner = -1). Contact partners are
identified by an integer id: a particle index, or ``partner_base + g`` for wall segment g.

The contact history is double-buffered: a sub-step reads slot set ``cur`` and writes set ``1 - cur``.
"""

from __future__ import annotations

import taichi as ti

from tidemmps import runtime

HISTORY_SLOTS = 8       # contacts one block particle can hold at once (on a lattice: at most ~4)
CANDIDATE_SLOTS = 24    # particles of other blocks / supports within the list radius of one block particle
# Below this many block particles the per-particle loops run on one thread on CPU: a parallel launch costs more.
SERIAL_PARTICLE_LIMIT = 4096


@runtime.float_types
def _types() -> None:
    global DEMConstants
    DEMConstants = ti.types.struct(
        d0=float,            # particle (contact) diameter [m]
        gravity=ti.types.vector(2, float),  # [m/s²]
        alpha_kn=float, alpha_cn=float, alpha_ks=float, alpha_cs=float,  # [-]
        reference_dt=float,  # Δt_ref of the spring/dashpot formulas [s]
        friction=float,      # Coulomb μ; < 0: no cap
        incremental=ti.i32,  # 1: e_n accumulates k_n Δζ_n; 0: e_n = k_n × overlap
        block_mass=ti.i32,   # 1: the constants scale with the blocks' contact mass ("block" law); 0: the particle's
        block_count=ti.i32,
        particle_count=ti.i32,
        support_count=ti.i32,
        segment_count=ti.i32,
    )


@ti.data_oriented
class DEMFields:
    def __init__(self, block_count: int, particle_count: int, support_count: int, segment_count: int):
        b, p, s = block_count, particle_count, support_count
        self.block_count, self.particle_count, self.support_count = b, p, s
        self.segment_count = segment_count
        self.partner_base = p + s
        self.const = DEMConstants.field(shape=())
        # blocks
        self.pos = ti.Vector.field(2, float, b)          # centroid r_G [m]
        self.angle = ti.field(float, b)                  # θ [rad]
        self.vel = ti.Vector.field(2, float, b)          # V [m/s]
        self.omega = ti.field(float, b)                  # ω [rad/s]
        self.mass = ti.field(float, b)                   # M [kg/m]
        self.inertia = ti.field(float, b)                # I [kg m²/m]
        self.movable = ti.field(ti.i32, b)               # 0: fixed block
        self.corner_mass = ti.field(float, b)            # M* = M / (1 + r²/k_g²) at the farthest particle [kg/m]
        self.inverse_mass = ti.field(float, b)           # 1/M*, 0 for a fixed block (the "block" contact law) [m/kg]
        self.force_ext = ti.Vector.field(2, float, b)    # held external force (fluid), [N/m]
        self.torque_ext = ti.field(float, b)             # held external torque [N m/m]
        self.force_contact = ti.Vector.field(2, float, b)  # contact force of the last sub-step [N/m]
        self.torque_contact = ti.field(float, b)         # contact torque of the last sub-step [N m/m]
        self.max_overlap = ti.field(float, b)            # largest overlap / reach since the last reset [-]
        self.block_contacts = ti.field(ti.i32, b)        # contacts of the block's particles, last sub-step
        self.packed = ti.field(float, (b, 9))           # host-check table, see kernels_contact.pack_block_state
        # particles
        self.x = ti.Vector.field(2, float, p + s)        # positions [m] (supports fixed)
        self.v = ti.Vector.field(2, float, p)    # velocities [m/s]
        self.offset = ti.Vector.field(2, float, p)  # body-frame q⁰_k [m]
        self.owner = ti.field(ti.i32, p + s)             # block index, -1 for supports
        self.particle_mass = ti.field(float, p)  # m_k [kg/m]
        # contact history, double-buffered, and the last sub-step's contacts for output
        self.partner = ti.field(ti.i32, (2, p, HISTORY_SLOTS))
        self.e_n = ti.field(float, (2, p, HISTORY_SLOTS))
        self.e_s = ti.field(float, (2, p, HISTORY_SLOTS))
        self.contact_count = ti.field(ti.i32, p)
        self.contact_point = ti.Vector.field(2, float, (p, HISTORY_SLOTS))
        self.contact_force = ti.Vector.field(2, float, (p, HISTORY_SLOTS))  # force on the block particle
        self.history_overflow = ti.field(ti.i32, ())
        # candidate partners (Verlet list of radius d0 + skin)
        self.candidate_radius = ti.field(float, ())      # [m]
        self.candidates = ti.field(ti.i32, (p, CANDIDATE_SLOTS))
        self.candidate_count = ti.field(ti.i32, p)
        # wall segments
        self.seg_a = ti.Vector.field(2, float, max(segment_count, 1))
        self.seg_b = ti.Vector.field(2, float, max(segment_count, 1))
