"""Blocks where they touch solids (issue 13), through the scene loader: buoyancy and contact forces of resting
blocks, a light block rising from the floor, a dense block sinking onto it and resting there, and landings that
stay within their contact overlap at every resolution.
"""

import math

import numpy as np
import pytest

from tests import tolerances as tol
from tests.conftest import build_scene, load_named_scene, run_in_memory
from tidemmps.geometry.blocks import rotation

pytestmark = pytest.mark.slow  # coupled runs of 2-3 s of simulated time

RESTING = ["on_floor", "on_supports", "stack_lower", "stack_upper", "on_obstacle", "leaning"]


@pytest.fixture(scope="module")
def at_rest():
    """``scenes/blocks_at_rest.toml``: per block the time means, after the water settled, of the fluid force
    (α_b × band force + overlap-drag reaction), the contact force, and of the paper-mode band force."""
    from tidemmps.scene.build import build_simulation

    scene = load_named_scene("blocks_at_rest")
    simulation = build_simulation(scene)
    coupling, blocks = simulation.stage("fluid_blocks"), simulation.stage("blocks")
    names = blocks.names
    fluid, contact, paper, torque = [], [], [], []
    while simulation.time < scene.time.stop - 1e-9:
        simulation.step()
        if simulation.time > tol.RESTING_SETTLING_TIME:
            state = blocks.frame()["blocks"]
            fluid.append(state.external_force.copy())
            torque.append(state.external_torque.copy())
            contact.append(state.contact_force.copy())
            paper.append(coupling.band_forces()["paper"])
    shapes = {s.name: s for s in blocks.shapes}
    g, rho = scene.physics.gravity, scene.physics.density
    return {
        "scene": scene, "shapes": shapes, "index": {n: k for k, n in enumerate(names)},
        "fluid": np.mean(fluid, axis=0), "contact": np.mean(contact, axis=0), "paper": np.mean(paper, axis=0),
        "torque": np.mean(torque, axis=0),
        "buoyancy": {n: rho * g * s.mass / s.density for n, s in shapes.items()},  # ρ g V (all submerged)
        "weight": {n: g * s.mass for n, s in shapes.items()},
        "pose": blocks.pose, "initial": {n: (s.center, s.angle) for n, s in shapes.items()},
    }


def report(at_rest, name):
    k = at_rest["index"][name]
    fluid, contact = at_rest["fluid"][k], at_rest["contact"][k]
    b, w = at_rest["buoyancy"][name], at_rest["weight"][name]
    print(f"{name:12s} fluid F = ({fluid[0]:7.2f}, {fluid[1]:7.2f}) N/m, rho g V = {b:6.2f} (F_z/B = "
          f"{fluid[1] / b:.4f}); contact F = ({contact[0]:7.2f}, {contact[1]:7.2f}), W - B = {w - b:6.2f} "
          f"(ratio {contact[1] / (w - b):.4f})")
    return fluid, contact, b, w


@pytest.mark.parametrize("name", ["on_floor", "on_supports", "on_obstacle"])
def test_a_block_resting_on_a_solid_feels_its_buoyancy_and_the_solid_carries_the_rest(at_rest, name):
    fluid, contact, b, w = report(at_rest, name)
    assert abs(fluid[1] / b - 1.0) < tol.RESTING_FORCE_REL
    assert abs(contact[1] / (w - b) - 1.0) < tol.RESTING_FORCE_REL
    assert abs(fluid[0]) < tol.RESTING_FORCE_REL * b  # no sideways push from still water


def test_stacked_blocks_each_carry_what_lies_above_them(at_rest):
    """Upper block: the lower block carries W − B of it. Lower block: its net contact force (floor up, the upper
    block down) is its own W − B."""
    for name in ("stack_upper", "stack_lower"):
        fluid, contact, b, w = report(at_rest, name)
        assert abs(fluid[1] / b - 1.0) < tol.RESTING_FORCE_REL
        assert abs(contact[1] / (w - b) - 1.0) < tol.RESTING_FORCE_REL


def test_a_block_leaning_on_a_wall_is_balanced(at_rest):
    """Fluid force, contact force (floor and wall) and weight sum to zero within 3 % of the weight in water, and
    the fluid force is the buoyancy."""
    fluid, contact, b, w = report(at_rest, "leaning")
    residual = fluid + contact - np.array([0.0, w])
    assert np.linalg.norm(residual) < tol.RESTING_FORCE_REL * (w - b)
    assert abs(fluid[1] / b - 1.0) < tol.RESTING_FORCE_REL
    assert abs(fluid[0]) < tol.RESTING_FORCE_REL * b


def test_still_water_puts_no_torque_on_a_resting_block(at_rest):
    """Buoyancy acts at the centroid of a submerged block: the time-mean fluid torque of every resting block is
    below 3 % of ρ g V times half its longest side (the torque that would start to tip it)."""
    for name in RESTING:
        k = at_rest["index"][name]
        shape = at_rest["shapes"][name]
        arm = 0.5 * max(np.ptp(shape.outline[:, 0]), np.ptp(shape.outline[:, 1]))
        scale = at_rest["buoyancy"][name] * arm
        print(f"{name:12s} fluid torque {at_rest['torque'][k]:+.4f} N m/m ({at_rest['torque'][k] / scale:+.4f} of "
              "rho g V x half its longest side)")
        assert abs(at_rest["torque"][k]) < tol.RESTING_FORCE_REL * scale, name


def test_resting_blocks_stay_put(at_rest):
    position, angle = at_rest["pose"]
    for name in RESTING:
        k = at_rest["index"][name]
        center, start_angle = at_rest["initial"][name]
        d0 = at_rest["shapes"][name].spacing
        assert np.linalg.norm(position[k] - center) < 0.5 * d0, name
        assert abs(angle[k] - start_angle) < math.radians(tol.LANDED_FLAT_DEG), name


def test_paper_mode_band_force_on_a_resting_block_keeps_its_band_bias(at_rest):
    """The paper's sampled band pressures with the empty bottom band filled at r_elb/2 below the face, where the
    band means of a full band sit: F_z = ρ g W (H + r_elb), as for a block in open water (docs/physics.md §7.1)."""
    scene = at_rest["scene"]
    shape = at_rest["shapes"]["on_floor"]
    width, height = np.ptp(shape.outline[:, 0]), np.ptp(shape.outline[:, 1])
    band = scene.coupling.band_width * scene.mps.particle_spacing
    expected = scene.physics.density * scene.physics.gravity * width * (height + band)
    paper = at_rest["paper"][at_rest["index"]["on_floor"], 1]
    print(f"paper mode on the floor: F_z = {paper:.2f} N/m, rho g W (H + r_elb) = {expected:.2f}")
    assert abs(paper / expected - 1.0) < tol.BUOYANCY_PAPER_REL


# --- a light block rising, a dense block sinking ----------------------------------------------------------

FINE = 0.005  # [m] l0 = d0: 16 x 8 particles per block (the draft needs it, see FLOATING_DRAFT_REL)


def tank(spacing, depth, block, stop, substeps, width=0.4):
    return build_scene(
        domain={"x_min": 0.0, "x_max": width, "z_min": 0.0, "z_max": depth + 0.12},
        time={"stop": stop, "dt": 1e-3}, mps={"particle_spacing": spacing},
        dem={"friction": 0.6, "stiffness": "block", "substeps": substeps},
        fluid=[{"kind": "box", "x_min": 0.0, "x_max": width, "z_min": 0.0, "z_max": depth}],
        wall=[{"kind": "polyline", "points": [[0.0, depth + 0.12], [0.0, 0.0], [width, 0.0], [width, depth + 0.12]]}],
        block=[block], output={"interval": 0.005})


def water_level_beside(frame, spacing, half_width):
    """The p = 0 line next to the block: the highest fluid particle centre within 1-4 l0 outside either side."""
    x = frame.particles.position
    off = np.abs(x[:, 0] - frame.blocks.position[0, 0])
    beside = (frame.particles.kind == 0) & (off > half_width + spacing) & (off < half_width + 4 * spacing)
    return x[beside, 1].max()


@pytest.fixture(scope="module")
def rising():
    block = {"kind": "rectangle", "name": "light", "center": [0.12, 0.02], "width": 0.08, "height": 0.04,
             "density": 600.0, "release_time": 0.5}
    scene = tank(FINE, 0.15, block, 2.5, 16, width=0.24)  # 8 cm of water on either side, as the floating tank
    _, recorder = run_in_memory(scene)
    return scene, recorder


def test_a_light_block_released_on_the_floor_rises_to_its_floating_draft(rising):
    scene, recorder = rising
    t, position = recorder.block_series("light", "position")
    height, release = 0.04, scene.block[0].release_time
    expected = scene.block[0].density / scene.physics.density * height
    bottom = np.array([f.blocks.position[0, 1] for f in recorder.frames]) - 0.5 * height
    level = np.array([water_level_beside(f, FINE, 0.04) for f in recorder.frames])
    draft = level - bottom
    settled = t > t[-1] - 0.8
    z = position[:, 1]
    z_eq = z[settled].mean()
    rose = t[np.argmax(z > z_eq - 0.5 * height)] - release
    peak = np.argmax(z)
    crossings = t[settled][1:][np.diff(np.sign(z[settled] - z_eq)) != 0]
    period = 2.0 * np.mean(np.diff(crossings)) if len(crossings) > 2 else float("nan")
    print(f"light block (600 kg/m3): draft {draft[settled].mean() * 1e3:.2f} mm against {expected * 1e3:.2f} mm; "
          f"reached the surface {rose:.2f} s after release, overshoot {(z[peak] - z_eq) * 1e3:.1f} mm at "
          f"t = {t[peak]:.2f} s; heave period {period:.2f} s")
    for k in range(0, len(t), 40):
        print(f"  t = {t[k]:.2f} s: z = {z[k] * 1e3:.1f} mm")
    assert abs(draft[settled].mean() / expected - 1.0) < tol.RISING_DRAFT_REL


@pytest.fixture(scope="module")
def sinking():
    depth = 0.3
    block = {"kind": "rectangle", "name": "dense", "center": [0.2, depth - 0.02], "width": 0.08, "height": 0.04,
             "release_time": 0.5}
    scene = tank(0.01, depth, block, 2.0, 10)  # touches down ~0.65 s after its release, then 0.85 s at rest
    _, recorder = run_in_memory(scene)
    return scene, recorder


def falling_time_estimate(scene, distance):
    """Release to touch-down of a rigid 8 x 4 cm block falling broadside from rest [s]:
    (M + C_A ρ π a²) dv/dt = (M − ρ A) g − ½ ρ C_D 2a v², a the half-width across the motion, with the published
    coefficients of a sharp-edged rectangle whose depth along the motion is half its width (tolerances.py)."""
    from scipy.integrate import solve_ivp

    rho, g = scene.physics.density, scene.physics.gravity
    width, height = scene.block[0].width, scene.block[0].height
    mass = scene.block[0].density * width * height
    added = tol.ADDED_MASS_RECTANGLE_2_1 * rho * math.pi * (0.5 * width) ** 2

    def rhs(_t, y):
        return [y[1], ((mass - rho * width * height) * g - 0.5 * rho * tol.DRAG_RECTANGLE_2_1 * width * y[1] ** 2)
                / (mass + added)]

    def landed(_t, y):
        return y[0] - distance
    landed.terminal = True
    return float(solve_ivp(rhs, (0.0, 10.0), [0.0, 0.0], events=landed, max_step=1e-3).t_events[0][0])


def test_a_dense_block_released_at_the_surface_lands_flat(sinking):
    scene, recorder = sinking
    _, angle = recorder.block_series("dense", "angle")
    print(f"dense block: final angle {math.degrees(angle[-1]):.3f} deg, largest on the way "
          f"{math.degrees(np.abs(angle).max()):.2f} deg")
    assert abs(math.degrees(angle[-1])) < tol.LANDED_FLAT_DEG


def test_a_dense_block_comes_to_rest_on_the_floor_that_carries_it(sinking):
    scene, recorder = sinking
    t, position = recorder.block_series("dense", "position")
    spec = recorder.info.blocks[0]
    last = recorder.frames[-1].blocks
    lowest = (last.position[0] + spec.particle_offsets @ rotation(last.angle[0]).T)[:, 1].min()
    l0 = scene.mps.particle_spacing
    assert 0.0 < lowest < 0.5 * l0  # its lowest particles touch the floor (centres d0/2 up, less the overlap)
    assert last.contact_force[0, 1] > 0.0  # carried by the floor
    late = t > t[-1] - 0.5
    assert np.ptp(position[late, 1]) < 0.1 * l0  # and stays down


@pytest.mark.xfail(strict=True, reason="issue 13, measured: release to touch-down 0.655 s at l0 = 1 cm (KO96 and the "
                   "damped default alike) and 0.675 s at l0 = 5 mm (KO96) against the drag-law 0.569 s (+15 %, +19 %); terminal speed 0.50 m/s against 0.61: the "
                   "block of the 2008 model is porous and drags the water inside it along (effective C_D about 4 "
                   "against 2.7 for a solid rectangle); docs/validation/coupling.md")
def test_a_dense_block_falls_as_fast_as_the_drag_law_says(sinking):
    scene, recorder = sinking
    t, position = recorder.block_series("dense", "position")
    release, rest = scene.block[0].release_time, 0.5 * scene.block[0].height
    start = position[0, 1]
    touched = t[(t >= release) & (position[:, 1] < rest + tol.TOUCH_DOWN_GAP)][0]
    model = touched - release
    estimate = falling_time_estimate(scene, start - rest - tol.TOUCH_DOWN_GAP)
    print(f"dense block: fall time {model:.3f} s, drag-law estimate {estimate:.3f} s ({model / estimate - 1:+.1%})")
    assert abs(model / estimate - 1.0) < tol.FALL_TIME_REL
