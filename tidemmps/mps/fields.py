"""Work fields of the MPS solver, allocated once at build time, and its constants as one device struct.

Constants live in a 0-d struct field (not Python attributes baked into kernels), so one compiled kernel set
serves every scene of a process and a changed constant can never be silently ignored.
"""

from __future__ import annotations

import taichi as ti

from tidemmps import runtime
from tidemmps.mps.krylov import SparseSystem


@runtime.float_types
def _types() -> None:
    global MPSConstants
    MPSConstants = ti.types.struct(
        l0=float,        # particle spacing [m]
        re_n=float,      # radius of number density and gradient [m]
        re_l=float,      # radius of Laplacian / viscosity / PPE [m]
        n0_n=float,      # lattice number density for re_n [-]
        n0_l=float,      # lattice number density for re_l [-]
        lap_coef=float,  # 2d / (λ n0_l) [1/m²]; with the higher-order Laplacian 2d / Σ r² w_L [-]
        hl=ti.i32,       # 1: the Laplacian's weight is the higher-order w_L = 3 r_e/r³ (Khayyer & Gotoh 2010)
        beta=float,      # free-surface threshold on n*/n0 [-]
        rho=float,       # water density [kg/m³]
        nu=float,        # kinematic viscosity [m²/s]
        gravity=ti.types.vector(2, float),  # [m/s²]
        alpha_c=float,   # artificial compressibility [1/Pa]
        gamma_r=float,   # source relaxation [-]
        source=ti.i32,   # PPE source: SOURCE_DENSITY, SOURCE_MIXED, SOURCE_HS_ECS or SOURCE_DAMPED (kernels_ppe.py)
        gamma_m=float,   # weight of the density deviation in the mixed source [-]
        tau_m=float,     # > 0: that weight is Δt/τ_m (at most 1) [s]
        t_osc=float,     # T [s]: KO96's γ_r = (Δt/T)² when > 0; the damped source's time constant
        source_weight=ti.i32,  # the density error of the source: 0 KO96 weight, 1 smooth (operators.source_deviation)
        n0_s=float,      # lattice sum of the smooth weight of radius re_l [-]
        coll_dist=float,  # collision distance of a fluid pair [m]
        coll_dist_wall=float,  # of a fluid particle and a wall or dummy particle [m] (operators._visit_collision)
        coll_e=float,    # collision restitution [-]
        clip_negative=ti.i32,
        cmps=ti.i32,     # 1: Khayyer–Gotoh (2008) antisymmetric gradient; 0: Koshizuka et al. (1998)
        gc=ti.i32,       # 1: gradient correction matrix (Khayyer & Gotoh 2011) for particles below the surface
        mirror=ti.i32,   # 1: wall particles mirrored (Neumann in the PPE, extrapolated after it); 0: solved rows
    )


@ti.data_oriented
class MPSFields:
    """Per-particle work arrays of one MPS step, shapes ``[count]``, and the pressure equation ``system``
    (at most ``row_capacity`` entries per row)."""

    def __init__(self, count: int, row_capacity: int, rows=None):
        self.count = count
        self.const = MPSConstants.field(shape=())
        self.number_density = ti.field(float, count)        # n* [-]
        self.number_density_start = ti.field(float, count)  # nᵏ at the start of the step [-] (HS + ECS source)
        self.density_rate_start = ti.field(float, count)    # (Dn/Dt)ᵏ at the start of the step [1/s] (HS + ECS)
        self.flag = ti.field(ti.i32, count)                 # UNKNOWN / SURFACE / EXCLUDED / MIRRORED
        self.dv = ti.Vector.field(2, float, count)          # velocity increment [m/s]
        self.p_min = ti.field(float, count)                 # p̂_i [Pa]
        self.x_build = ti.Vector.field(2, float, count)     # positions at the last neighbour build [m]
        # the off-diagonal weights in f32 (docs/validation/mps.md, "Issue 15, second pass"): rounding a kernel weight
        # to 7 digits perturbs the Laplacian 10^4 times less than the solver's tolerance, and at L/80 the step is
        # 9 % faster; the diagonal (the sum of the stored weights), the right-hand side and every vector stay in the
        # run's precision
        self.system = SparseSystem(count, row_capacity, rows, value_dtype=ti.f32)  # A p = b: diag [1/m²], rhs [Pa/m²], entries [1/m²]
