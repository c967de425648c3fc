"""The spring–dashpot contact law of the blocks (docs/physics.md §6.3) and its stability bound, on the host.

Constants scale with the mass m of the particle in contact and a *fixed* reference step Δt_ref (the paper's
"Tanaka et al. 2007" formulas as reconstructed, option B):

    k_n = α_kn m / Δt_ref²,   η_n = α_cn m / Δt_ref,   k_s = α_ks m / Δt_ref²,   η_s = α_cs m / Δt_ref

For a pair of block particles of masses m_k, m_l the law uses their harmonic mean m = 2 m_k m_l / (m_k + m_l)
(m_k itself when both blocks have the same density); against a wall or a support disc it uses m_k.

Stability: one damped linear contact of stiffness k, damping η and (reduced) mass μ, integrated with
symplectic Euler, is stable for Δt < Δt_crit = (2/ω₀)(√(1+ζ²) − ζ), ω₀ = √(k/μ), ζ = η / (2√(kμ))
(Burns & Hanley 2016). The check uses the *particle* masses (μ = m/2 for two block particles, μ = m_k against a
fixed partner), which is conservative: a particle fixed in a block moves with an effective mass ≥ m_k. Many
simultaneous contacts on one block add stiffness N k against the block mass M ≥ N m_k, which is softer.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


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
    return (2.0 / omega) * (math.sqrt(1.0 + zeta * zeta) - zeta)


@dataclass(frozen=True)
class StabilityLimit:
    pair: str        # "block-block" or "block-wall"
    component: str   # "normal" or "shear"
    critical_dt: float  # [s]


def stability_limits(law: ContactLaw, particle_masses: list[float], block_pairs: bool = True) -> list[StabilityLimit]:
    """The critical step of every contact kind that can occur between particles of the given masses
    (block–block kinds only with ``block_pairs``, i.e. when the scene has two blocks or more)."""
    limits = []
    masses = sorted(set(particle_masses))
    for m in masses:
        kn, en, ks, es = law.constants(m)
        limits.append(StabilityLimit("block-wall", "normal", critical_step(kn, en, m)))
        limits.append(StabilityLimit("block-wall", "shear", critical_step(ks, es, m)))
    for i, mk in enumerate(masses if block_pairs else []):
        for ml in masses[i:]:
            pair_mass = 2.0 * mk * ml / (mk + ml)
            reduced = mk * ml / (mk + ml)
            kn, en, ks, es = law.constants(pair_mass)
            limits.append(StabilityLimit("block-block", "normal", critical_step(kn, en, reduced)))
            limits.append(StabilityLimit("block-block", "shear", critical_step(ks, es, reduced)))
    return limits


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
