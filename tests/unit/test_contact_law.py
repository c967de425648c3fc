"""The contact law's constants and its stability bound (docs/physics.md §6.3) against direct integration."""

import math

import numpy as np
import pytest

from tests.conftest import build_scene
from tests import tolerances as tol
from tidemmps.dem.contact_law import (
    ContactBody,
    contact_mass,
    critical_step,
    impact_overlap,
    spring_dashpot_constants,
    stability_limits,
)
from tidemmps.geometry.blocks import rectangle_shape
from tidemmps.scene.settings import contact_law


def particle_body(particle_mass):
    """A block of which the particle law reads only the particle mass."""
    return ContactBody(particle_mass, 100 * particle_mass, 25 * particle_mass, 10, False, 0.01)


def symplectic_euler_grows(k, eta, m, dt, steps=4000):
    """Whether a linear spring–dashpot oscillator, integrated like the DEM sub-step, grows instead of decaying."""
    x, v = 1.0, 0.0
    for _ in range(steps):
        v += dt * (-(k * x + eta * v) / m)
        x += dt * v
        if not abs(x) < 1e6:  # diverged (or overflowed to nan)
            return True
    return False


@pytest.mark.parametrize("alpha_k, alpha_c", [(0.1, 5.0), (2.0, 5.0), (1.0, 0.1), (0.1, 0.3)])
def test_critical_step_separates_stable_from_unstable_integration(alpha_k, alpha_c):
    m, ref = 0.23, 1e-3
    k, eta = alpha_k * m / ref**2, alpha_c * m / ref
    dt_crit = critical_step(k, eta, m)
    assert not symplectic_euler_grows(k, eta, m, 0.98 * dt_crit)
    assert symplectic_euler_grows(k, eta, m, 1.02 * dt_crit)


def test_paper_constants_are_stable_with_ten_substeps_and_not_without():
    law = contact_law(build_scene())  # the defaults: alpha_kn 0.1, alpha_cn 5, alpha_ks 2, alpha_cs 5 (Gotoh et al. 2008)
    limits = stability_limits(law, [particle_body(2300 * 0.01**2)])
    worst = min(limit.critical_dt for limit in limits)
    assert 1e-4 < worst < 1e-3  # dt_DEM = dt_MPS / 10 = 1e-4 s passes, 1e-3 s would not (docs/physics.md §6.3)
    kn, eta_n, ks, eta_s = law.constants(0.23)
    assert (kn, eta_n, ks, eta_s) == pytest.approx((0.1 * 0.23e6, 5 * 230.0, 2 * 0.23e6, 5 * 230.0))


def test_block_pairs_are_checked_with_the_reduced_mass():
    law = contact_law(build_scene())
    wall_only = stability_limits(law, [particle_body(0.23)], block_pairs=False)
    both = stability_limits(law, [particle_body(0.23)])
    assert {limit.pair for limit in wall_only} == {"block-wall"}
    assert min(limit.critical_dt for limit in both) < min(limit.critical_dt for limit in wall_only)
    pair = next(limit for limit in both if limit.pair == "block-block" and limit.component == "normal")
    kn, eta_n, _, _ = law.constants(0.23)
    assert pair.critical_dt == pytest.approx(critical_step(kn, eta_n, 0.115))
    assert math.isinf(critical_step(0.0, 0.0, 1.0))
    assert np.isclose(critical_step(0.0, 2.0, 1.0), 1.0)



def test_constants_follow_the_reconstructed_formulas():
    """k = α m/Δt_ref², η = α m/Δt_ref (docs/physics.md §6.3), from the scene's [dem] table; the contact kernel
    evaluates the same function (``spring_dashpot_constants``, as a ti.func), which the restitution tests of
    tests/physics/test_dem_blocks.py check through the dynamics."""
    law = contact_law(build_scene())
    m = 0.23
    assert law.constants(m) == spring_dashpot_constants(0.1, 5.0, 2.0, 5.0, 1e-3, m)
    assert law.constants(m) == (0.1 * m / 1e-3**2, 5.0 * m / 1e-3, 2.0 * m / 1e-3**2, 5.0 * m / 1e-3)


def square_block(spacing, angle=0.0):
    """The issue-13 block: 20 x 20 mm of concrete on the lattice of ``spacing`` d0."""
    return rectangle_shape("b", [0.0, 0.0], 0.02, 0.02, angle, spacing, density=2300.0, velocity=[0.0, 0.0],
                           angular_velocity=0.0, fixed=False, release_time=0.0)


def block_law_scene(spacing, *extra):
    return build_scene([f"dem.particle_spacing={spacing}", 'dem.stiffness="block"', *extra])


def test_corner_mass_of_a_rectangle_is_a_quarter_of_its_mass():
    # M* = M / (1 + r²/k_g²); at the corner of a W x H rectangle r² = (W² + H²)/4, k_g² = (W² + H²)/12: M/4, less the
    # lattice's corner particle sitting d0/2 inside the corner (r a little smaller)
    for spacing in (0.004, 0.002, 0.001):
        shape = square_block(spacing)
        body = ContactBody.of(shape)
        r2 = 2 * (0.01 - 0.5 * spacing) ** 2
        assert body.corner_mass == pytest.approx(shape.mass / (1 + r2 / (shape.inertia / shape.mass)), rel=1e-12)
        assert body.face_contacts == round(0.02 / spacing)


@pytest.mark.parametrize("spacing", [0.004, 0.002, 0.001])
def test_block_law_stops_a_corner_impact_within_the_design_overlap_at_any_spacing(spacing):
    """Undamped (damping_ratio 0), a corner impact at the design speed overlaps by design_overlap x d0 exactly;
    the particle law's overlap grows as d0 shrinks (the issue-13 complaint)."""
    body = ContactBody.of(square_block(spacing))
    law = contact_law(block_law_scene(spacing, "dem.damping_ratio=0.0", "dem.design_speed=1.0",
                                      "dem.design_overlap=0.05"))
    overlap = impact_overlap(law, contact_mass(law, body, None), body.corner_mass, 1, 1.0)
    assert overlap / spacing == pytest.approx(0.05, rel=tol.IMPACT_OVERLAP_REL)
    damped = contact_law(block_law_scene(spacing))
    assert impact_overlap(damped, contact_mass(damped, body, None), body.corner_mass, 1, 1.0) < overlap
    paper = contact_law(build_scene([f"dem.particle_spacing={spacing}"]))
    paper_overlap = impact_overlap(paper, contact_mass(paper, body, None), body.corner_mass, 1, 0.3)
    print(f"d0 = {spacing * 1e3:g} mm: corner impact overlap / d0, block law at 1 m/s {overlap / spacing:.4f}, "
          f"paper law at 0.3 m/s {paper_overlap / spacing:.3f}")


def test_block_law_constants_scale_with_the_contact_mass():
    spacing = 0.002
    law = contact_law(block_law_scene(spacing, "dem.design_speed=0.5", "dem.design_overlap=0.1",
                                      "dem.damping_ratio=0.7", "dem.shear_ratio=0.4"))
    a, b = ContactBody.of(square_block(spacing)), ContactBody.of(square_block(spacing))
    m_c = a.corner_mass * b.corner_mass / (a.corner_mass + b.corner_mass)
    assert contact_mass(law, a, b) == pytest.approx(m_c, rel=1e-12)
    kn, eta_n, ks, eta_s = law.constants(m_c)
    rate = 0.5 / (0.1 * spacing)
    assert kn == pytest.approx(m_c * rate**2, rel=1e-12)
    assert eta_n == pytest.approx(2 * 0.7 * math.sqrt(kn * m_c), rel=1e-12)
    assert ks == pytest.approx(0.4 * kn, rel=1e-12)
    assert eta_s == pytest.approx(2 * 0.7 * math.sqrt(ks * m_c), rel=1e-12)


def test_block_law_stability_covers_the_corner_and_the_flat_face():
    """The limits are those of the corner contact (k, η on M*) and of a flat face on 1.5 n contacts (n k, n η on M),
    each checked against the integration itself."""
    spacing = 0.002
    law = contact_law(block_law_scene(spacing))
    body = ContactBody.of(square_block(spacing))
    kn, eta_n, _, _ = law.constants(contact_mass(law, body, None))
    wall_normal = next(limit for limit in stability_limits(law, [body], block_pairs=False)
                       if limit.component == "normal")
    corner = critical_step(kn, eta_n, body.corner_mass)
    n = 1.5 * body.face_contacts
    flat = critical_step(n * kn, n * eta_n, body.mass)
    assert wall_normal.critical_dt == pytest.approx(min(corner, flat), rel=1e-12)
    assert not symplectic_euler_grows(n * kn, n * eta_n, body.mass, 0.98 * flat)
    assert symplectic_euler_grows(n * kn, n * eta_n, body.mass, 1.02 * flat)
