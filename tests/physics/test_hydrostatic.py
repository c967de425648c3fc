"""Still water (scenes/hydrostatic_tank.toml): pressure at depth, a steady free surface, no escapes."""

import numpy as np
import pytest

from tests import tolerances as tol
from tests.conftest import run_in_memory
from tidemmps.scene import load_scene

pytestmark = pytest.mark.slow  # 1 s of still water at l0 = 5 mm, three times (about 30 s)

SETTLE = 0.5  # [s] discarded start: the column compresses under gravity and rings


@pytest.fixture(scope="module")
def tank(scene_path):
    """The shipped tank with the default source (the damped one with the smooth weight, docs/physics.md §2.8-2.9)."""
    scene = load_scene(scene_path("hydrostatic_tank"))
    sim, rec = run_in_memory(scene)
    return scene, sim, rec


@pytest.fixture(scope="module")
def ko96_tank(scene_path):
    """The same tank with the standard KO96 source (γ_r = 0.2, the KO96 weight): the noise reference."""
    scene = load_scene(scene_path("hydrostatic_tank"), ['mps.source="density"'])
    _, rec = run_in_memory(scene)
    return scene, rec


def _after_settling(rec, name):
    t, v = rec.probe_series(name)
    keep = t >= SETTLE
    return t[keep], v[keep, 0]


def hydrostatic_pressure(scene, probe):
    """ρ g depth at ``probe``. Depth is measured from the Dirichlet line p = 0: the centres of the top particle row,
    half a spacing below the fill height (the particle-extent surface). Against the fill height itself the model
    reads about l0/(2 depth) low (2.5 % at mid-depth) by construction, whatever the solver."""
    surface = scene.fluid[0].z_max - 0.5 * scene.mps.particle_spacing
    return scene.physics.density * scene.physics.gravity * (surface - probe.z)


def assert_pressures_hydrostatic(scene, rec, rel) -> dict[str, float]:
    """The time-mean pressure of every pressure probe after settling within ``rel`` of ρ g depth; returns each
    probe's mean over ρ g depth."""
    ratios = {}
    for probe in scene.probe:
        if probe.kind != "pressure":
            continue
        _, p = _after_settling(rec, probe.name)
        expected = hydrostatic_pressure(scene, probe)
        assert abs(p.mean() - expected) / expected < rel, (probe.name, p.mean(), expected)
        ratios[probe.name] = p.mean() / expected
    return ratios


def test_pressure_at_depth_is_hydrostatic(tank):
    scene, _, rec = tank
    assert_pressures_hydrostatic(scene, rec, tol.HYDROSTATIC_PRESSURE_REL)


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
    _, rec = run_in_memory(scene)
    assert_level_held(scene, rec)
    assert_water_still(scene, rec)


def _bottom_noise(scene, rec):
    """The temporal standard deviation of the bottom probe's pressure after settling, over ρ g depth (the
    still_pressure_noise metric of `tidemmps sweep`)."""
    _, p = _after_settling(rec, "p_bottom")
    return p.std() / hydrostatic_pressure(scene, next(probe for probe in scene.probe if probe.name == "p_bottom"))


def test_the_default_source_meets_the_still_tank_criteria(tank, ko96_tank):
    """The default source, critically damped with the smooth density error (mps.source = "damped", T = 3 ms;
    mps.source_weight = "smooth", docs/physics.md §2.8-2.9), at the shipped tank's Δt: issue 15's still-tank
    criteria, the mean pressures within 1 % of ρ g depth, the level within 0.25 l0, and a bottom-pressure noise at
    least 3 times below the KO96 source's at equal settings. Measured as the default (2026-12-24, dilu, an AMD
    EPYC machine): 1.001 and 1.001 ρ g depth, +0.00 l0, a noise of 0.0045 against KO96's 0.0261 (5.8 times);
    before, on the SSOR path, 1.001 and 1.000, -0.05 l0, 0.0040 against 0.0250 (6.3 times). The 1.5-s sweep of
    docs/validation/mps.md (eleventh pass) meets the same at every point of l0 = 5, 2.5 mm × three steps (means
    within 0.4 %, level within 0.06 l0, 5.8-199 times); at T = 2 ms this point was 2.8 times, and without the
    first two rules of §2.9 near the free surface the noise was 9 times KO96's.
    """
    scene, _, rec = tank
    ko96_scene, ko96_rec = ko96_tank
    resolved = [(m.source, m.effective_density_oscillation_time, m.effective_source_weight)
                for m in (scene.mps, ko96_scene.mps)]
    assert resolved == [("damped", 0.003, "smooth"), ("density", 0.0, "ko96")]
    ratios = assert_pressures_hydrostatic(scene, rec, tol.STILL_TANK_PRESSURE_REL)
    _, level = _after_settling(rec, "level")
    l0 = scene.mps.particle_spacing
    rise = level.mean() - scene.fluid[0].z_max
    assert abs(rise) < tol.STILL_TANK_LEVEL_L0 * l0
    noise, ko96_noise = _bottom_noise(scene, rec), _bottom_noise(ko96_scene, ko96_rec)
    means = ", ".join(f"{name} {ratio:.4f}" for name, ratio in ratios.items())
    print(f"default ({scene.mps.source}): {means} of ρ g depth, level {rise / l0:+.3f} l0,"
          f" noise {noise:.4f} against KO96's {ko96_noise:.4f} ({ko96_noise / noise:.1f} times)")
    assert noise * tol.STILL_TANK_NOISE_RATIO < ko96_noise
    assert_water_still(scene, rec)


def test_the_ko96_source_holds_the_still_water_at_the_shipped_step(ko96_tank):
    """The standard KO96 source still meets the looser checks at the shipped tank's Δt (1 ms): mean pressures
    within HYDROSTATIC_PRESSURE_REL, the level held, still water. It fails the still-tank criteria at smaller Δt
    (docs/validation/mps.md), which is why it is not the default."""
    scene, rec = ko96_tank
    assert_pressures_hydrostatic(scene, rec, tol.HYDROSTATIC_PRESSURE_REL)
    assert_level_held(scene, rec)
    assert_water_still(scene, rec)


def _wall_pressure_ratios(scene, rec, faces) -> dict[str, float]:
    """The time-mean pressure after settling of the wall particles on each face (name: mask of positions), over
    ρ g depth at each particle's own height (below the Dirichlet line of ``hydrostatic_pressure``)."""
    surface = scene.fluid[0].z_max - 0.5 * scene.mps.particle_spacing
    rho_g = scene.physics.density * scene.physics.gravity
    ratios = {name: [] for name in faces}
    for frame in rec.frames:
        if frame.time < SETTLE:
            continue
        particles = frame.particles
        x, z = particles.position.T
        for name, face in faces.items():
            on = (particles.kind == 1) & face(x, z)
            ratios[name].append(np.mean(particles.pressure[on] / (rho_g * (surface - z[on]))))
    return {name: float(np.mean(values)) for name, values in ratios.items()}


def test_mirrored_walls_hold_the_still_water_and_read_its_pressure(scene_path):
    """``mps.wall_pressure = "mirrored"`` (docs/physics.md §1.5): no wall particle has a row of the pressure equation;
    a fluid row reads its wall neighbours through the hydrostatic Neumann condition, and the walls' pressures are
    extrapolated from the water after the solve. The water's probes read ρ g depth within HYDROSTATIC_PRESSURE_REL, the
    level holds, and the wall particles of the floor's first layer and of the side walls' first layer between 10 and
    90 % of the depth read ρ g depth at their own height within the same bound (measured 2026-12-24: 1.0026 and
    1.0058; with solved walls 0.9983 and 1.0053). The wall rows and columns of the assembled matrix hold only the
    diagonal."""
    scene = load_scene(scene_path("hydrostatic_tank"), ['mps.wall_pressure="mirrored"'])
    sim, rec = run_in_memory(scene)
    solver = sim.stage("fluid")
    matrix, rhs = solver.assembled_system()
    wall = solver.state.kind.to_numpy()[:matrix.shape[0]] == 1
    assert np.all(matrix.diagonal()[wall] == 1.0) and np.all(rhs[wall] == 0.0)
    assert matrix[wall].nnz == matrix[:, wall].nnz == np.count_nonzero(wall)  # wall rows and columns: the diagonal
    assert_pressures_hydrostatic(scene, rec, tol.HYDROSTATIC_PRESSURE_REL)
    assert_level_held(scene, rec)
    assert_water_still(scene, rec)
    l0, depth = scene.mps.particle_spacing, scene.fluid[0].z_max
    d = scene.domain
    faces = {"floor": lambda x, z: (z > d.z_min - l0) & (z < d.z_min) & (x > d.x_min) & (x < d.x_max),
             "sides": lambda x, z: (((x > d.x_min - l0) & (x < d.x_min)) | ((x > d.x_max) & (x < d.x_max + l0)))
             & (z > 0.1 * depth) & (z < 0.9 * depth)}
    ratios = _wall_pressure_ratios(scene, rec, faces)
    print("mirrored walls, p / (ρ g depth):", ", ".join(f"{name} {ratio:.4f}" for name, ratio in ratios.items()))
    for name, ratio in ratios.items():
        assert abs(ratio - 1.0) < tol.HYDROSTATIC_PRESSURE_REL, (name, ratio)
