"""The contact law's constants and its stability bound (docs/physics.md §6.3) against direct integration."""

import math

import numpy as np
import pytest

from tests.conftest import build_scene
from tidemmps.dem.contact_law import critical_step, spring_dashpot_constants, stability_limits
from tidemmps.scene.settings import contact_law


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
    limits = stability_limits(law, [2300 * 0.01**2])
    worst = min(limit.critical_dt for limit in limits)
    assert 1e-4 < worst < 1e-3  # dt_DEM = dt_MPS / 10 = 1e-4 s passes, 1e-3 s would not (docs/physics.md §6.3)
    kn, eta_n, ks, eta_s = law.constants(0.23)
    assert (kn, eta_n, ks, eta_s) == pytest.approx((0.1 * 0.23e6, 5 * 230.0, 2 * 0.23e6, 5 * 230.0))


def test_block_pairs_are_checked_with_the_reduced_mass():
    law = contact_law(build_scene())
    wall_only = stability_limits(law, [0.23], block_pairs=False)
    both = stability_limits(law, [0.23])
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
