"""The spring–dashpot contact laws of the blocks (docs/physics.md §6.3), their stability bounds and impact overlap,
on the host.

Every constant is a factor times a mass m and a fixed reference step Δt_ref:

    k_n = α_kn m / Δt_ref²,   η_n = α_cn m / Δt_ref,   k_s = α_ks m / Δt_ref²,   η_s = α_cs m / Δt_ref

Two laws choose m and the factors (``dem.stiffness``):

- ``particle`` (the paper's "Tanaka et al. 2007" formulas as reconstructed, option B): m is the mass of the
  *particle* in contact (for two block particles the harmonic mean 2 m_k m_l / (m_k + m_l); against a wall or a
  support disc m_k), the factors the scene's ``alpha_*``. A block of fixed size gets softer as d0 shrinks: its
  mass grows as N_b particles while each contact's spring stays ∝ m_k.
- ``block``: m is the *contact mass* M_c of the blocks in contact, and the factors come from a design impact.
  A block landing on its farthest particle (a corner) moves there like a point of effective mass
  M* = M / (1 + r²/k_g²) (r the particle's distance from the centroid, k_g the radius of gyration; M/4 at the corner
  of a rectangle); M_c = M*_a M*_b / (M*_a + M*_b) for two free blocks, M*_a against a wall, a support or a fixed
  block. With v* = ``design_speed`` and ε = ``design_overlap``: k_n = M_c (v* / (ε d0))², η_n = 2 ζ √(k_n M_c),
  k_s = r_s k_n, η_s = 2 ζ √(k_s M_c) (ζ = ``damping_ratio``, r_s = ``shear_ratio``): an undamped corner impact at v*
  ends after an overlap of ε d0, a damped one earlier, and a face landing flat shares the load among its contacts.
  The overlap on impact is a fixed fraction of d0 whatever the resolution.

Stability: one damped linear contact of stiffness k, damping η and (reduced) mass μ, integrated with
symplectic Euler, is stable for Δt < Δt_crit = (2/ω₀)(√(1+ζ²) − ζ), ω₀ = √(k/μ), ζ = η / (2√(kμ))
(Burns & Hanley 2016). For the particle law the check uses the *particle* masses (μ = m/2 for two block
particles, μ = m_k against a fixed partner), which is conservative: a particle fixed in a block moves with an
effective mass ≥ m_k, and N simultaneous contacts add stiffness N k against a block mass M ≥ N m_k. For the block
law both limits are real and both are checked: one contact at the block's farthest particle (k, η against M*),
and a face lying flat on N contacts (N k, N η against M; N = 1.5 × the particles of the
longest side: on discs or another block's particles a particle can sit in the notch between two).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace


def spring_dashpot_constants(alpha_kn, alpha_cn, alpha_ks, alpha_cs, reference_dt, mass):
    """(k_n, η_n, k_s, η_s) for a contact whose particle mass is ``mass`` [kg/m]; per unit width, k in N/m²
    (force per metre of width per metre of overlap) and η in N s/m². The one statement of the formulas: the
    contact kernel calls it too (as a ``ti.func``, ``kernels_contact.py``)."""
    return (alpha_kn * mass / reference_dt**2, alpha_cn * mass / reference_dt,
            alpha_ks * mass / reference_dt**2, alpha_cs * mass / reference_dt)


@dataclass(frozen=True)
class ContactLaw:
    """The contact constants of the scene's ``[dem]`` table (its descriptions are the documentation)."""

    alpha_kn: float
    alpha_cn: float
    alpha_ks: float
    alpha_cs: float
    reference_dt: float
    friction: float | None  # Coulomb cap |e_s| ≤ μ e_n; None = no cap
    normal_spring: str      # "geometric" or "incremental"
    stiffness: str = "particle"  # the mass m of the formulas: "particle" (paper) or "block" (contact mass M_c)

    def constants(self, mass: float) -> tuple[float, float, float, float]:
        """(k_n, η_n, k_s, η_s) [N/m², N s/m²] for a contact whose particle mass is ``mass`` [kg/m]."""
        return spring_dashpot_constants(self.alpha_kn, self.alpha_cn, self.alpha_ks, self.alpha_cs,
                                        self.reference_dt, mass)


def critical_step(stiffness: float, damping: float, reduced_mass: float) -> float:
    """Δt_crit [s] of a damped linear oscillator under symplectic Euler; ``inf`` without a spring."""
    if stiffness <= 0.0:
        return 2.0 * reduced_mass / damping if damping > 0.0 else math.inf
    omega = math.sqrt(stiffness / reduced_mass)
    zeta = damping / (2.0 * math.sqrt(stiffness * reduced_mass))
    return (2.0 / omega) / (math.sqrt(1.0 + zeta * zeta) + zeta)  # = (2/ω)(√(1+ζ²) − ζ), without its cancellation


def block_law(design_speed: float, design_overlap: float, damping_ratio: float, shear_ratio: float,
              spacing: float, reference_dt: float, friction: float | None, normal_spring: str) -> ContactLaw:
    """The ``block`` law: factors such that k_n = M_c (v*/(ε d0))², η_n = 2 ζ √(k_n M_c), k_s = r_s k_n,
    η_s = 2 ζ √(k_s M_c) come out of the common formulas with m = M_c (module docstring)."""
    rate = design_speed / (design_overlap * spacing)  # v*/(ε d0) [1/s]
    return ContactLaw(alpha_kn=(rate * reference_dt) ** 2, alpha_cn=2.0 * damping_ratio * rate * reference_dt,
                      alpha_ks=shear_ratio * (rate * reference_dt) ** 2,
                      alpha_cs=2.0 * damping_ratio * math.sqrt(shear_ratio) * rate * reference_dt,
                      reference_dt=reference_dt, friction=friction, normal_spring=normal_spring, stiffness="block")


@dataclass(frozen=True)
class ContactBody:
    """What the stability bounds and the impact estimate need of one block."""

    particle_mass: float  # m_k [kg/m]
    mass: float           # M [kg/m]
    corner_mass: float    # M / (1 + r²/k_g²): the effective mass at its farthest particle [kg/m]
    face_contacts: int    # particles along its longest side: contacts of a face lying flat on a wall [-]
    fixed: bool
    spacing: float        # d0 [m]

    @classmethod
    def of(cls, shape) -> ContactBody:
        """From a ``geometry.blocks.BlockShape``."""
        far2 = float(max(q @ q for q in shape.offsets))
        gyration2 = shape.inertia / shape.mass
        row = int(round(float((shape.offsets.max(axis=0) - shape.offsets.min(axis=0)).max()) / shape.spacing)) + 1
        return cls(shape.particle_mass, shape.mass, shape.mass / (1.0 + far2 / gyration2), row, bool(shape.fixed),
                   shape.spacing)


def contact_mass(law: ContactLaw, a: ContactBody, b: ContactBody | None) -> float:
    """The m of the formulas for a contact of ``a`` with ``b`` (``None``: a wall or a support), as in the kernel
    (``kernels_contact.law_mass``)."""
    if law.stiffness == "block":
        inverse = sum(1.0 / body.corner_mass for body in (a, b) if body is not None and not body.fixed)
        return 1.0 / inverse if inverse > 0.0 else a.corner_mass
    if b is None:
        return a.particle_mass
    return 2.0 * a.particle_mass * b.particle_mass / (a.particle_mass + b.particle_mass)


@dataclass(frozen=True)
class StabilityLimit:
    pair: str        # "block-block" or "block-wall"
    component: str   # "normal" or "shear"
    critical_dt: float  # [s]


# A face lying flat: one contact per particle on a wall; on support discs or on another block's particles a particle
# can sit in the notch between two, each 30° off the normal (2 cos² 30° = 1.5 contacts' stiffness along it).
FLAT_CONTACTS_PER_PARTICLE = 1.5


def _reduced(*masses: float) -> float:
    return 1.0 / sum(1.0 / m for m in masses)


def stability_limits(law: ContactLaw, bodies: list[ContactBody], block_pairs: bool = True) -> list[StabilityLimit]:
    """The critical step of every contact kind that can occur between the given blocks (block–block kinds only with
    ``block_pairs``, i.e. when the scene has two blocks or more; module docstring for the masses checked)."""
    limits = []
    kinds = sorted(set(bodies), key=lambda body: (body.mass, body.particle_mass, body.corner_mass))
    pairs = [(a, None) for a in kinds]
    if block_pairs:
        pairs += [(a, b) for i, a in enumerate(kinds) for b in kinds[i:] if not (a.fixed and b.fixed)]
    for a, b in pairs:
        if a.fixed and b is None:
            continue
        m = contact_mass(law, a, b)
        kn, en, ks, es = law.constants(m)
        label = "block-wall" if b is None else "block-block"
        for component, k, eta in (("normal", kn, en), ("shear", ks, es)):
            if law.stiffness == "block":
                movers = [body for body in (a, b) if body is not None and not body.fixed]
                corner = _reduced(*(body.corner_mass for body in movers))
                flat = _reduced(*(body.mass for body in movers))
                n = FLAT_CONTACTS_PER_PARTICLE * min(body.face_contacts for body in movers)
                dt = min(critical_step(k, eta, corner), critical_step(n * k, n * eta, flat))
            elif b is None:
                dt = critical_step(k, eta, a.particle_mass)
            else:
                dt = critical_step(k, eta, _reduced(a.particle_mass, b.particle_mass))
            limits.append(StabilityLimit(label, component, dt))
    return limits


def impact_overlap(law: ContactLaw, constant_mass: float, moving_mass: float, contacts: int, speed: float) -> float:
    """Largest overlap [m] of ``contacts`` equal contacts (constants of mass ``constant_mass``) stopping a mass
    ``moving_mass`` [kg/m] that arrives at ``speed`` [m/s], under the continuous normal law (no gravity)."""
    from scipy.integrate import solve_ivp

    kn, eta_n, _, _ = law.constants(constant_mass)
    k, eta = contacts * kn, contacts * eta_n

    def rhs(_t, y):
        return [y[1], -max(k * y[0] + eta * y[1], 0.0) / moving_mass]

    def stopped(_t, y):
        return y[1]
    stopped.terminal, stopped.direction = True, -1

    period = 2.0 * math.pi / math.sqrt(k / moving_mass)
    sol = solve_ivp(rhs, (0.0, 20.0 * period), [0.0, speed], events=stopped, rtol=1e-9, atol=1e-15,
                    max_step=period / 400.0)
    return float(sol.y[0].max())


def stiffer(law: ContactLaw, factor: float) -> ContactLaw:
    """The same law with both springs ``factor`` times stiffer (the dashpots unchanged)."""
    return replace(law, alpha_kn=law.alpha_kn * factor, alpha_ks=law.alpha_ks * factor)


def flat_impact_restitution(law: ContactLaw, particle_mass: float, block_mass: float, contact_count: int,
                            impact_speed: float, gravity: float) -> float:
    """Restitution of a rigid block landing flat on ``contact_count`` simultaneous particle contacts, predicted
    by the continuous contact law (the reference the DEM integration must reproduce).

    Solves M ẍ = M g − N max(k_n x + η_n ẋ, 0) for the overlap x from x = 0, ẋ = ``impact_speed`` (a dashpot never
    pulls, so the block leaves when the force returns to zero), and returns the largest upward speed over the largest
    downward speed along the way. Only the normal law acts (no rotation in a flat, symmetric impact).
    """
    from scipy.integrate import solve_ivp

    kn, eta_n, _, _ = law.constants(particle_mass)
    k, eta = contact_count * kn, contact_count * eta_n

    def rhs(_t, y):
        x, v = y
        force = max(k * x + eta * v, 0.0) if x > 0.0 else 0.0
        return [v, gravity - force / block_mass]

    def released(_t, y):  # the force has returned to zero while the block moves up
        return k * y[0] + eta * y[1] if y[1] < 0.0 else 1.0
    released.terminal, released.direction = True, -1

    period = 2.0 * math.pi / math.sqrt(k / block_mass)
    sol = solve_ivp(rhs, (0.0, 20.0 * period), [0.0, impact_speed], events=released, rtol=1e-10, atol=1e-14,
                    max_step=period / 200.0)
    v = sol.y[1]
    return float(max(0.0, -v.min()) / v.max())


def _smallest_factor(passes, high: float = 1e8) -> float | None:
    """The smallest factor ≥ 1 (to 5 %) for which ``passes(factor)``; None if not even ``high`` passes."""
    if passes(1.0):
        return 1.0
    if not passes(high):
        return None
    low = 1.0
    while high / low > 1.05:
        middle = math.sqrt(low * high)
        low, high = (low, middle) if passes(middle) else (middle, high)
    return high


def _substeps_for(law: ContactLaw, body: ContactBody, dt: float) -> int:
    return math.ceil(dt / min(limit.critical_dt for limit in stability_limits(law, [body])))


def overlap_advice(law: ContactLaw, body: ContactBody, speed: float, target: float, dt: float,
                   design: tuple[float, float, float, float]) -> str:
    """What would keep a corner impact of ``body`` at ``speed`` [m/s] within ``target`` [m] of overlap: the particle
    law's spring factor, or the block law's design speed (``design``: the scene's design_speed, design_overlap,
    damping_ratio, shear_ratio), each with the sub-steps per outer step ``dt`` [s] it needs."""
    def overlap(candidate: ContactLaw) -> float:
        return impact_overlap(candidate, contact_mass(candidate, body, None), body.corner_mass, 1, speed)

    spacing = body.spacing
    design_speed, design_overlap, damping, shear = design
    block = _smallest_factor(lambda s: overlap(block_law(design_speed * s, design_overlap, damping, shear,
                                                         spacing, law.reference_dt, law.friction,
                                                         law.normal_spring)) <= target)
    parts = []
    if law.stiffness == "particle":
        factor = _smallest_factor(lambda s: overlap(stiffer(law, s)) <= target)
        if factor is not None:
            parts.append(f"dem.alpha_kn = {law.alpha_kn * factor:.3g} and dem.alpha_ks = {law.alpha_ks * factor:.3g} "
                         f"(dem.substeps >= {_substeps_for(stiffer(law, factor), body, dt)})")
    if block is not None:
        speed_needed = design_speed * block
        chosen = block_law(speed_needed, design_overlap, damping, shear, spacing, law.reference_dt, law.friction,
                           law.normal_spring)
        parts.append(f'dem.stiffness = "block" with dem.design_speed = {speed_needed:.3g} m/s (dem.substeps >= '
                     f"{_substeps_for(chosen, body, dt)}), which keeps impact overlaps a fixed fraction of d0 at any d0")
    return " or ".join(parts) if parts else "lower the impact speed"
