"""Still water (scenes/hydrostatic_tank.toml): pressure at depth, a steady free surface, no escapes."""

import numpy as np
import pytest

from tests import tolerances as tol
from tests.conftest import run_in_memory
from tidemmps.scene import load_scene

pytestmark = pytest.mark.slow  # 1 s of still water at l0 = 5 mm, twice (about 30 s)

SETTLE = 0.5  # [s] discarded start: the column compresses under gravity and rings


@pytest.fixture(scope="module")
def tank(scene_path):
    scene = load_scene(scene_path("hydrostatic_tank"))
    sim, rec = run_in_memory(scene)
    return scene, sim, rec


def _after_settling(rec, name):
    t, v = rec.probe_series(name)
    keep = t >= SETTLE
    return t[keep], v[keep, 0]


def test_pressure_at_depth_is_hydrostatic(tank):
    scene, _, rec = tank
    # Depth is measured from the Dirichlet line p = 0: the centres of the top particle row, half a spacing
    # below the fill height (the particle-extent surface). Against the fill height itself the model reads
    # about l0/(2 depth) low (2.5 % at mid-depth) by construction, whatever the solver.
    surface = scene.fluid[0].z_max - 0.5 * scene.mps.particle_spacing
    rho_g = scene.physics.density * scene.physics.gravity
    for probe in scene.probe:
        if probe.kind != "pressure":
            continue
        _, p = _after_settling(rec, probe.name)
        expected = rho_g * (surface - probe.z)
        assert abs(p.mean() - expected) / expected < tol.HYDROSTATIC_PRESSURE_REL, (probe.name, p.mean(), expected)


def assert_level_held(scene, rec):
    """The settled level sits at the fill height and does not drift between the record's halves."""
    t, level = _after_settling(rec, "level")
    l0, fill = scene.mps.particle_spacing, scene.fluid[0].z_max
    assert abs(level.mean() - fill) < tol.FREE_SURFACE_OFFSET_L0 * l0
    early, late = level[t < t.mean()].mean(), level[t >= t.mean()].mean()
    assert abs(late - early) < tol.FREE_SURFACE_DRIFT_L0 * l0


def assert_water_still(scene, rec):
    """After settling, the mid-depth speed stays a small fraction of the long-wave speed √(g h)."""
    _, u = rec.probe_series("u_mid")
    wave_speed = np.sqrt(scene.physics.gravity * scene.fluid[0].z_max)
    assert np.abs(u[rec.frame_times() >= SETTLE]).max() < tol.STILL_WATER_SPEED_FRACTION * wave_speed


def test_free_surface_does_not_drift(tank):
    scene, _, rec = tank
    assert_level_held(scene, rec)


def test_no_particle_escapes_and_water_stays_still(tank):
    scene, sim, rec = tank
    assert rec.frames[-1].time == pytest.approx(scene.time.stop, abs=scene.time.dt)
    host = sim.stage("fluid").state.to_host()
    fluid = host["kind"] == 0
    d = scene.domain
    x, z = host["position"][fluid].T
    assert np.all((x > d.x_min) & (x < d.x_max) & (z > d.z_min) & (z < d.z_max))
    assert_water_still(scene, rec)


def test_hs_ecs_source_holds_the_still_water_level(scene_path):
    """The HS + ECS source (mps.source = "hs_ecs") is a velocity-divergence source whose compensating terms must
    hold the volume: no drift of the level, still water, and no escapes (the run would stop with a
    SimulationError). Its mean pressure at mid-depth is 2.7 % high at this Δt, outside HYDROSTATIC_PRESSURE_REL
    (docs/validation/mps.md)."""
    scene = load_scene(scene_path("hydrostatic_tank"), ['mps.source="hs_ecs"'])
    sim, rec = run_in_memory(scene)
    assert_level_held(scene, rec)
    assert_water_still(scene, rec)
