"""DEM blocks without water (issue 3) against analytic results, through the scene loader and the recorders.

Incline and toppling references: ``tests/data/dem_block_on_incline_analytic.csv`` and
``dem_block_toppling_analytic.csv``; restitution: the contact law's own continuous-time prediction
(``dem.contact_law.flat_impact_restitution``).
"""

import csv
import math

import numpy as np
import pytest

from tests import tolerances as tol
from tests.conftest import build_scene, load_named_scene, run_in_memory
from tidemmps.dem.contact_law import flat_impact_restitution
from tidemmps.scene.settings import contact_law

D0 = 0.01


def read_csv(path):
    with open(path) as handle:
        return list(csv.DictReader(line for line in handle if not line.startswith("#") and line.strip()))


def incline_rows(reference_data, angle_deg):
    return [row for row in read_csv(reference_data / "dem_block_on_incline_analytic.csv")
            if float(row["alpha_deg"]) == angle_deg]


def slope_travel(recorder, name, angle):
    """(t, distance travelled down the slope [m]) of block ``name``."""
    t, position = recorder.block_series(name, "position")
    down = -np.array([math.cos(angle), math.sin(angle)])
    return t, (position - position[0]) @ down


def fitted_acceleration(t, s, t_from):
    """Least-squares a in s = s0 + v0 t + a t²/2 over t ≥ t_from."""
    keep = t >= t_from
    basis = np.column_stack([np.ones(keep.sum()), t[keep], 0.5 * t[keep] ** 2])
    return float(np.linalg.lstsq(basis, s[keep], rcond=None)[0][2])


INCLINE = math.radians(30.0)


def run_incline(friction, *overrides, stop=1.0):
    scene = load_named_scene("block_on_incline", [f"dem.friction={friction}", f"time.stop={stop}", *overrides])
    _, recorder = run_in_memory(scene)
    return scene, recorder


@pytest.fixture(scope="module")
def incline_30(reference_data):
    return {float(row["mu"]): row for row in incline_rows(reference_data, 30.0)}


@pytest.mark.slow
@pytest.mark.parametrize("friction", [0.2, 0.4])
def test_block_slides_down_the_incline_at_the_coulomb_acceleration(incline_30, friction):
    row = incline_30[friction]
    assert row["state"] == "slides"
    _, recorder = run_incline(friction)
    t, s = slope_travel(recorder, "block_0_0", INCLINE)
    measured = fitted_acceleration(t, s, t_from=0.1)
    expected = float(row["a_m_per_s2"])
    assert abs(measured - expected) / expected < tol.INCLINE_ACCELERATION_REL, (measured, expected)


@pytest.mark.slow
@pytest.mark.parametrize("friction", [0.6, 0.8])
def test_block_sticks_on_the_incline_when_tan_theta_is_below_mu(incline_30, friction):
    assert incline_30[friction]["state"] == "sticks"
    _, recorder = run_incline(friction, stop=5.0)
    t, s = slope_travel(recorder, "block_0_0", INCLINE)
    settled = np.searchsorted(t, 1.0)
    drift = abs(s[-1] - s[settled])
    assert drift < tol.INCLINE_STICK_DRIFT_D0 * D0, drift / D0
    assert abs(s[-1]) < D0  # the settling itself is elastic: well under one spacing

@pytest.mark.slow
def test_incline_result_does_not_depend_on_the_substep_count():
    results = []
    for substeps in (10, 20):
        _, recorder = run_incline(0.4, f"dem.substeps={substeps}")
        t, s = slope_travel(recorder, "block_0_0", INCLINE)
        results.append(fitted_acceleration(t, s, t_from=0.1))
    assert abs(results[1] - results[0]) / results[0] < tol.SUBSTEP_CHANGE_REL, results


def drop(*overrides):
    scene = load_named_scene("block_drop", ["output.interval=0.001", *overrides])
    simulation, recorder = run_in_memory(scene)
    _, velocity = recorder.block_series("block", "velocity")
    _, spin = recorder.block_series("block", "angular_velocity")
    down, up = -velocity[:, 1].min(), velocity[:, 1].max()
    shape = simulation.stage("blocks").shapes[0]
    fall = shape.center[1] - 0.5 * (shape.outline[:, 1].max() - shape.outline[:, 1].min())
    half_width = 0.5 * (shape.outline[:, 0].max() - shape.outline[:, 0].min())
    return scene, shape, down, up, np.abs(spin).max() * half_width / down, fall


def test_dropped_block_never_rebounds_faster_than_it_hits():
    scene, shape, down, up, spin, fall = drop()
    assert down == pytest.approx(math.sqrt(2 * scene.physics.gravity * fall), rel=0.02)  # free fall before impact
    assert up < down
    assert up / down < 0.05  # the paper's constants are over-damped (docs/physics.md §6.3)
    assert spin < tol.SYMMETRIC_SPIN_REL  # a flat, symmetric impact gives no spin


@pytest.mark.slow
@pytest.mark.parametrize("damping, normal_spring", [(0.1, "geometric"), (0.3, "geometric"), (0.3, "incremental")])
def test_restitution_with_lowered_damping_matches_the_contact_law(damping, normal_spring):
    # Stiffer springs (alpha_kn = 1) keep the impact overlap small at these low dampings. The incremental normal
    # spring (eq. 7) accumulates the same overlap from the first contact on, so the same law predicts it.
    scene, shape, down, up, spin, fall = drop(f"dem.alpha_cn={damping}", "dem.alpha_kn=1.0",
                                              f"dem.normal_spring={normal_spring}")
    bottom_row = int(round((shape.outline[:, 0].max() - shape.outline[:, 0].min()) / D0))
    predicted = flat_impact_restitution(contact_law(scene), shape.particle_mass, shape.mass, bottom_row,
                                        math.sqrt(2 * scene.physics.gravity * fall), scene.physics.gravity)
    assert 0.5 < predicted < 1.0  # the case really bounces
    assert abs(up / down - predicted) / predicted < tol.RESTITUTION_REL, (up / down, predicted)
    assert spin < tol.SYMMETRIC_SPIN_REL

@pytest.mark.slow
def test_stack_on_a_1_to_2_slope_does_not_creep():
    scene = load_named_scene("block_stack")
    _, recorder = run_in_memory(scene)
    t = recorder.frame_times()
    settled = np.searchsorted(t, 1.0)
    assert t[-1] - t[settled] >= 10.0 - 1e-9
    creep = [np.linalg.norm(p[-1] - p[settled])
             for p in (recorder.block_series(b.name, "position")[1] for b in recorder.info.blocks)]
    assert len(creep) == 9
    assert max(creep) < tol.STACK_CREEP_D0 * D0, np.array(creep) / D0
    assert recorder.events() == []  # the motion probe (d0/2, 2 deg) never fired


def tilted_block_scene(tilt_deg, width, height, spacing=D0):
    """A block standing on its lower-left corner on a floor, tilted counter-clockwise by ``tilt_deg``.

    The whole weight rests on one corner particle: with the paper's alpha_kn = 0.1 that one contact would sink by
    a third of d0 (see docs/validation/dem.md), so this case uses springs ten times stiffer.
    """
    tilt = math.radians(tilt_deg)
    corner = np.array([-0.5 * width + 0.5 * spacing, -0.5 * height + 0.5 * spacing])  # lowest particle, body frame
    lowest_z = corner[0] * math.sin(tilt) + corner[1] * math.cos(tilt)
    return build_scene(
        domain={"x_min": 0.0, "x_max": 0.5, "z_min": -0.05, "z_max": 0.3},
        time={"stop": 1.5, "dt": 1e-3}, output={"interval": 0.01},
        dem={"particle_spacing": spacing, "friction": 0.8, "alpha_kn": 1.0},
        wall=[{"kind": "box", "x_min": -0.05, "x_max": 0.55, "z_min": -0.05, "z_max": 0.0}],
        block=[{"kind": "rectangle", "name": "slender", "center": [0.25, 0.5 * spacing - lowest_z],
                "width": width, "height": height, "angle_deg": tilt_deg}])


@pytest.fixture(scope="module")
def tipping(reference_data):
    row = next(r for r in read_csv(reference_data / "dem_block_toppling_analytic.csv") if float(r["b_over_h"]) == 0.5)
    return float(row["alpha_tip_deg"]), float(row["mu_min_to_tip_before_slide"])


@pytest.mark.slow
@pytest.mark.parametrize("margin_deg, falls", [(3.0, True), (-5.0, False)])
def test_slender_block_topples_past_its_tipping_angle_and_returns_below_it(tipping, margin_deg, falls):
    alpha_tip, mu_needed = tipping
    scene = tilted_block_scene(alpha_tip + margin_deg, 0.04, 0.08)
    assert scene.dem.friction > mu_needed  # tips before it slides
    _, recorder = run_in_memory(scene)
    _, angle = recorder.block_series("slender", "angle")
    final = math.degrees(angle[-1])
    if falls:
        assert final > 80.0, final  # lies on its side
    else:
        assert abs(final) < 1.0, final  # back on its base


def zero_gravity_scene(blocks):
    return build_scene(domain={"x_min": -1.0, "x_max": 1.0, "z_min": -1.0, "z_max": 1.0},
                       physics={"gravity": 0.0}, time={"stop": 0.3, "dt": 1e-3}, output={"interval": 0.01},
                       dem={"particle_spacing": D0, "friction": 0.5}, block=blocks)


def momenta(recorder):
    """(linear [frames, 2], angular about the origin [frames]) of all blocks together."""
    linear, angular = 0.0, 0.0
    for spec in recorder.info.blocks:
        _, r = recorder.block_series(spec.name, "position")
        _, v = recorder.block_series(spec.name, "velocity")
        _, w = recorder.block_series(spec.name, "angular_velocity")
        linear = linear + spec.mass * v
        angular = angular + spec.mass * (r[:, 0] * v[:, 1] - r[:, 1] * v[:, 0]) + spec.inertia * w
    return linear, angular


def test_free_spinning_block_keeps_its_angular_momentum():
    scene = zero_gravity_scene([{"kind": "rectangle", "name": "spinner", "center": [0.0, 0.0], "width": 0.08,
                                 "height": 0.04, "angular_velocity": 7.0, "velocity": [0.1, 0.0]}])
    _, recorder = run_in_memory(scene)
    _, angular = momenta(recorder)
    _, angle = recorder.block_series("spinner", "angle")
    assert angle[-1] == pytest.approx(7.0 * 0.3, rel=1e-9)
    assert np.abs(angular - angular[0]).max() <= tol.MOMENTUM_CONSERVATION_REL * abs(angular[0])


def test_off_centre_collision_conserves_linear_and_angular_momentum():
    scene = zero_gravity_scene([
        {"kind": "rectangle", "name": "a", "center": [-0.1, 0.015], "width": 0.08, "height": 0.04,
         "velocity": [0.5, 0.0]},
        {"kind": "rectangle", "name": "b", "center": [0.1, -0.015], "width": 0.08, "height": 0.04,
         "velocity": [-0.5, 0.0], "angle_deg": 10.0}])
    simulation, recorder = run_in_memory(scene)
    linear, angular = momenta(recorder)
    _, spin = recorder.block_series("a", "angular_velocity")
    assert np.abs(spin).max() > 0.5  # the impact really was off-centre
    assert max(s["contact_count"] for s in recorder.steps) > 0
    assert recorder.steps[-1]["contact_count"] == 0  # they separated again ...
    assert (simulation.stage("blocks").fields.partner.to_numpy() == -1).all()  # ... and the contact history was released
    scale = 2 * 7.36 * 0.5 * 0.1  # |M v r| of one block [kg m²/s per m]
    assert np.abs(linear - linear[0]).max() <= tol.MOMENTUM_CONSERVATION_REL * 2 * 7.36 * 0.5
    assert np.abs(angular - angular[0]).max() <= tol.MOMENTUM_CONSERVATION_REL * scale


def test_rectangle_mass_properties_equal_the_analytic_values():
    scene = load_named_scene("block_stack", ["dem.particle_spacing=0.005", "block_row[0].density=2400.0"])
    from tidemmps.scene.geometry import block_shapes

    shapes = block_shapes(scene)
    width, height, rho = 0.08, 0.04, 2400.0
    for shape in shapes:
        assert shape.particle_count == (width / 0.005) * (height / 0.005)
        assert shape.mass == pytest.approx(rho * width * height, rel=tol.MASS_PROPERTIES_REL)
        assert shape.inertia == pytest.approx(rho * width * height * (width**2 + height**2) / 12,
                                              rel=tol.MASS_PROPERTIES_REL)
        assert np.abs(shape.offsets.mean(axis=0)).max() < 1e-15  # the centroid is the mass centre
    first = shapes[0]
    slope = math.atan2(0.3, 0.6)
    assert first.angle == pytest.approx(slope)
    # the first block's base rests on the slope: its lowest particles sit d0/2 above the line
    base = first.particle_positions() @ np.array([-math.sin(slope), math.cos(slope)])
    toe = np.array([0.1, 0.0]) @ np.array([-math.sin(slope), math.cos(slope)])
    assert base.min() - toe == pytest.approx(0.5 * 0.005, abs=1e-12)


def test_block_dropped_on_support_discs_rests_in_their_gaps():
    # Mound-top support discs every d0 along z = 0; the block's particle columns fall half-way between them.
    scene = build_scene(
        domain={"x_min": 0.0, "x_max": 0.4, "z_min": -0.05, "z_max": 0.2},
        time={"stop": 0.5, "dt": 1e-3}, output={"interval": 0.002}, dem={"particle_spacing": D0},
        support=[{"points": [[0.0, 0.0], [0.4, 0.0]]}],
        block=[{"kind": "rectangle", "name": "armour", "center": [0.2, 0.04], "width": 0.08, "height": 0.04}])
    simulation, recorder = run_in_memory(scene)
    assert simulation.stage("blocks").fields.support_count == 41
    _, velocity = recorder.block_series("armour", "velocity")
    _, position = recorder.block_series("armour", "position")
    assert velocity[:, 1].max() < tol.SUPPORT_REBOUND_FRACTION * -velocity[:, 1].min()
    assert np.linalg.norm(velocity[-1]) < 1e-3  # at rest
    bottom = position[-1, 1] - 0.5 * 0.04 + 0.5 * D0  # centre height of the lowest particle row
    nested = math.sqrt(1.0 - 0.25) * D0  # resting on two discs: √3/2 d0 above their centres
    assert 0.8 * D0 < bottom < nested  # in the gaps, a little lower by the contact overlap, not through them
    assert abs(position[-1, 0] - 0.2) < 1e-6  # symmetric: no sideways drift


def test_polygon_block_is_filled_on_the_lattice_and_keeps_its_mass_centre():
    from tidemmps.scene.geometry import block_shapes

    triangle = [[0.1, 0.1], [0.2, 0.1], [0.1, 0.205]]  # no lattice site on the slanted edge
    scene = build_scene(dem={"particle_spacing": D0},
                        block=[{"kind": "polygon", "name": "wedge", "points": triangle, "density": 2000.0},
                               {"kind": "polygon", "name": "square", "points": [[0.3, 0.3], [0.38, 0.3],
                                                                                [0.38, 0.34], [0.3, 0.34]]}])
    wedge, square = block_shapes(scene)
    sites = wedge.particle_positions()
    i, k = np.meshgrid(np.arange(10), np.arange(11), indexing="ij")
    inside = (i + 0.5) / 10 + (k + 0.5) / 10.5 < 1.0  # lattice sites (i + ½) d0 inside the right triangle
    assert wedge.particle_count == inside.sum() == 55
    assert ((sites[:, 0] - 0.1) / 0.1 + (sites[:, 1] - 0.1) / 0.105 < 1.0).all()
    assert wedge.mass == pytest.approx(2000.0 * D0**2 * 55)
    np.testing.assert_allclose(wedge.center, sites.mean(axis=0))
    assert square.mass == pytest.approx(2300 * 0.08 * 0.04)
    assert square.inertia == pytest.approx(square.mass * (0.08**2 + 0.04**2) / 12)


# --- landings that stay within the contact at any resolution (issue 13) -------------------------------------

LANDING_SPACINGS = (0.004, 0.002, 0.001)  # [m] d0: 5, 10 and 20 particles across the block
LANDING_SPEEDS = (0.3, 1.0)  # [m/s] a block settling in water; a flume's return flow


def landing_scene(spacing, speed, *overrides):
    """A 20 x 20 mm concrete block tilted 30 degrees, arriving corner first at ``speed`` on the floor, with the block
    contact law and the sub-steps that its stability check asks for."""
    from tidemmps.dem.contact_law import ContactBody, stability_limits
    from tidemmps.scene.geometry import block_shapes
    from tidemmps.scene.settings import contact_law

    angle = math.radians(30.0)
    lowest = 0.01 * (math.cos(angle) + math.sin(angle))  # centre height of the outline touching the floor
    tables = dict(
        domain={"x_min": 0.0, "x_max": 0.2, "z_min": 0.0, "z_max": 0.1}, time={"stop": 0.4, "dt": 2e-4},
        mps={"particle_spacing": 0.004}, dem={"particle_spacing": spacing, "friction": 0.6, "stiffness": "block"},
        wall=[{"kind": "polyline", "points": [[0.0, 0.1], [0.0, 0.0], [0.2, 0.0], [0.2, 0.1]]}],
        block=[{"kind": "rectangle", "name": "b", "center": [0.1, lowest + 0.001], "width": 0.02, "height": 0.02,
                "angle_deg": 30.0, "velocity": [0.0, -speed]}], output={"interval": 0.002})
    scene = build_scene(overrides, **tables)
    worst = min(limit.critical_dt for limit in stability_limits(contact_law(scene),
                                                                 [ContactBody.of(s) for s in block_shapes(scene)]))
    tables["dem"]["substeps"] = max(10, math.ceil(scene.time.dt / worst))
    return build_scene(overrides, **tables)


@pytest.fixture(scope="module")
def landings():
    """Per (d0, speed): the largest overlap over the run [fraction of the contact reach], the final speed."""
    results = {}
    for spacing in LANDING_SPACINGS:
        for speed in LANDING_SPEEDS:
            scene = landing_scene(spacing, speed)
            _, recorder = run_in_memory(scene)
            _, overlap = recorder.solver_series("max_overlap")
            _, velocity = recorder.block_series("b", "velocity")
            _, spin = recorder.block_series("b", "angular_velocity")
            results[spacing, speed] = (float(overlap.max()), float(np.linalg.norm(velocity[-1])), float(spin[-1]),
                                       scene.dem.substeps)
    for (spacing, speed), (overlap, v, w, n) in results.items():
        print(f"d0 = {spacing * 1e3:g} mm, {speed:g} m/s: max overlap {overlap:.4f} of the reach "
              f"({overlap * 0.5 * spacing * 1e6:.1f} um), {n} sub-steps, final |V| {v:.2e} m/s, omega {w:.2e} rad/s")
    return results


@pytest.mark.slow
@pytest.mark.parametrize("speed", LANDING_SPEEDS)
def test_block_law_landing_overlap_does_not_grow_as_the_particles_shrink(landings, speed):
    overlaps = [landings[spacing, speed][0] for spacing in LANDING_SPACINGS]
    assert max(overlaps) / min(overlaps) < tol.LANDING_OVERLAP_SPREAD, overlaps
    assert max(overlaps) < 0.5 * 0.5  # a quarter of the reach: far from the guard's 0.5


@pytest.mark.slow
@pytest.mark.parametrize("spacing", LANDING_SPACINGS)
def test_block_law_landings_come_to_rest(landings, spacing):
    for speed in LANDING_SPEEDS:
        _, v, w, _ = landings[spacing, speed]
        assert v < tol.AT_REST_SPEED and abs(w) * 0.01 < tol.AT_REST_SPEED, (spacing, speed, v, w)


def test_particle_law_overlap_guard_says_what_would_pass():
    """The issue-13 run: the paper's law at d0 = 2 mm lets the corner sink past the guard; the message gives the
    spring factor and the block-law design speed that would hold it, each with its sub-steps."""
    from tidemmps.errors import SimulationError

    scene = landing_scene(0.002, 0.3, 'dem.stiffness="particle"')
    with pytest.raises(SimulationError) as error:
        run_in_memory(scene)
    message = str(error.value)
    print(message)
    assert "overlaps a partner" in message and "having moved at up to" in message
    assert "dem.alpha_kn = " in message and 'dem.stiffness = "block" with dem.design_speed = ' in message
    alpha_kn = float(message.split("dem.alpha_kn = ")[1].split()[0])
    alpha_ks = float(message.split("dem.alpha_ks = ")[1].split()[0])
    assert alpha_kn > scene.dem.alpha_kn
    advised = landing_scene(0.002, 0.3, 'dem.stiffness="particle"', f"dem.alpha_kn={alpha_kn}",
                            f"dem.alpha_ks={alpha_ks}")
    _, recorder = run_in_memory(advised)  # the advice holds: the run ends without the guard
    _, overlap = recorder.solver_series("max_overlap")
    print(f"with the advised springs: max overlap {overlap.max():.3f} of the reach")
    assert overlap.max() < advised.dem.max_overlap
