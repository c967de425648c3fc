"""The spring–dashpot contact law of the blocks (physics.md §6.3) and its stability bound, on the host.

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


@dataclass(frozen=True)
class ContactLaw:
    alpha_kn: float = 0.1
    alpha_cn: float = 5.0
    alpha_ks: float = 2.0
    alpha_cs: float = 5.0
    reference_dt: float = 1.0e-3
    friction: float | None = None  # Coulomb cap |e_s| ≤ μ e_n; None = no cap
    normal_spring: str = "geometric"

    def constants(self, mass: float) -> tuple[float, float, float, float]:
        """(k_n [N/m²... per unit width], η_n, k_s, η_s) for a contact whose particle mass is ``mass`` [kg/m]."""
        t = self.reference_dt
        return (self.alpha_kn * mass / t**2, self.alpha_cn * mass / t,
                self.alpha_ks * mass / t**2, self.alpha_cs * mass / t)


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


def stability_limits(law: ContactLaw, particle_masses: list[float]) -> list[StabilityLimit]:
    """The critical step of every contact kind that can occur between particles of the given masses."""
    limits = []
    masses = sorted(set(particle_masses))
    for m in masses:
        kn, en, ks, es = law.constants(m)
        limits.append(StabilityLimit("block-wall", "normal", critical_step(kn, en, m)))
        limits.append(StabilityLimit("block-wall", "shear", critical_step(ks, es, m)))
    for i, mk in enumerate(masses):
        for ml in masses[i:]:
            pair_mass = 2.0 * mk * ml / (mk + ml)
            reduced = mk * ml / (mk + ml)
            kn, en, ks, es = law.constants(pair_mass)
            limits.append(StabilityLimit("block-block", "normal", critical_step(kn, en, reduced)))
            limits.append(StabilityLimit("block-block", "shear", critical_step(ks, es, reduced)))
    return limits


def restitution(law: ContactLaw, mass: float, fixed_partner: bool = True) -> float:
    """Coefficient of restitution of a head-on normal impact predicted by the linear spring–dashpot law.

    Continuous-time result for an under-damped contact released when the force (spring + dashpot) returns to zero
    is approximated by the classic e = exp(−ζ π / √(1 − ζ²)); an over-damped contact (ζ ≥ 1) gives e = 0.
    """
    kn, en, _, _ = law.constants(mass)
    mu = mass if fixed_partner else mass / 2.0
    zeta = en / (2.0 * math.sqrt(kn * mu))
    if zeta >= 1.0:
        return 0.0
    return math.exp(-zeta * math.pi / math.sqrt(1.0 - zeta * zeta))
