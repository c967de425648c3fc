"""Blocks in water and the permeable mound (issue 4), through the scene loader, against analytic results.

Buoyancy of fixed submerged blocks in both coupling modes, a floating block (its draft, its contact-free support,
its energy; the sinking block is in test_resting_blocks.py), seepage through a mound-filled duct against the drag
law, a dam break through a permeable layer and a dam break pushing a free block.
"""

import numpy as np
import pytest

from tests import tolerances as tol
from tests.conftest import build_scene, load_named_scene, run_in_memory
from tidemmps.geometry.blocks import rotation

pytestmark = pytest.mark.slow  # coupled runs of 0.5-2.5 s of simulated time (about 5 minutes together)

L0 = 0.01
SIZES = [(0.08, 0.04), (0.12, 0.06), (0.06, 0.04)]  # (width, height) [m]: 8 x 4, 12 x 6, 6 x 4 particles


def submerged_blocks_scene(band_width):
    blocks = [{"kind": "rectangle", "name": f"b{k}", "center": [0.15 + 0.2 * k, 0.14], "width": w, "height": h,
               "fixed": True} for k, (w, h) in enumerate(SIZES)]
    return build_scene(
        domain={"x_min": 0.0, "x_max": 0.7, "z_min": 0.0, "z_max": 0.4}, time={"stop": 1.5, "dt": 1e-3},
        mps={"particle_spacing": L0}, coupling={"band_width": band_width},
        fluid=[{"kind": "box", "x_min": 0.0, "x_max": 0.7, "z_min": 0.0, "z_max": 0.28}],
        wall=[{"kind": "polyline", "points": [[0.0, 0.4], [0.0, 0.0], [0.7, 0.0], [0.7, 0.4]]}], block=blocks)


BANDS = (4.0, 2.0)  # r_elb / l0


@pytest.fixture(scope="module")
def submerged():
    """For each band width: the time-mean vertical band forces (paper, consistent) of three fixed blocks over
    ρ g V, after the water settled. One run: the blocks are fixed, so the band's width does not touch the water,
    and each step's band sums are taken over both widths (``FluidBlockCoupling.band_forces``)."""
    from tidemmps.scene.build import build_simulation

    scene = submerged_blocks_scene(max(BANDS))
    simulation = build_simulation(scene)
    coupling = simulation.stage("fluid_blocks")
    samples = {band: ([], []) for band in BANDS}
    while simulation.time < scene.time.stop - 1e-9:
        simulation.step()
        if simulation.time > tol.SETTLING_TIME:
            for band, (paper, consistent) in samples.items():
                forces = coupling.band_forces(None if band == max(BANDS) else band * L0)
                paper.append(forces["paper"][:, 1])
                consistent.append(forces["consistent"][:, 1])
    buoyancy = np.array([scene.physics.density * scene.physics.gravity * w * h for w, h in SIZES])
    return {band: (np.mean(paper, axis=0) / buoyancy, np.mean(consistent, axis=0) / buoyancy)
            for band, (paper, consistent) in samples.items()}


def test_consistent_mode_gives_the_buoyancy_of_a_fixed_submerged_block(submerged):
    print({band: np.round(r[1], 4).tolist() for band, r in submerged.items()})
    worst = max(np.abs(consistent - 1.0).max() for _, consistent in submerged.values())
    assert worst < tol.BUOYANCY_CONSISTENT_REL, {band: r[1] for band, r in submerged.items()}


def test_paper_mode_without_its_alpha_b_overestimates_buoyancy(submerged):
    for band, (paper, _) in submerged.items():
        assert np.all(paper > 1.2), (band, paper)  # the paper mode needs its alpha_b


def test_paper_mode_overestimates_buoyancy_by_the_band_width(submerged):
    for band, (paper, _) in submerged.items():
        expected = np.array([(h + band * L0) / h for _, h in SIZES])  # docs/physics.md §7.1: (H + r_elb) / H
        assert np.abs(paper / expected - 1.0).max() < tol.BUOYANCY_PAPER_REL, (band, paper, expected)
    # the paper's alpha_b = 0.5 restores buoyancy for blocks 4 d0 thick with r_elb = 4 d0
    assert abs(0.5 * submerged[4.0][0][0] - 1.0) < tol.BUOYANCY_PAPER_REL


def water_level_beside(frame, shape_index, recorder, spacing):
    """The p = 0 line next to a block: the highest fluid particle centre within 4 l0 outside either side."""
    spec = recorder.info.blocks[shape_index]
    x_c = frame.blocks.position[shape_index, 0]
    half = 0.5 * np.ptp(spec.outline[:, 0])
    position = frame.particles.position
    x = position[:, 0]
    beside = (np.abs(x - x_c) > half + spacing) & (np.abs(x - x_c) < half + 4 * spacing)
    return position[beside, 1].max()


FINE = 0.005  # [m] the draft test's spacing: 16 x 8 particles per block (see FLOATING_DRAFT_REL)
FINE_DEPTH = 0.15  # [m] of water in the draft test's tank


@pytest.fixture(scope="module")
def still_water_fine():
    """The floating block of the same scene alone at l0 = d0 = 5 mm, in a tank cut to 0.24 m (8 cm of water on
    either side of it) and FINE_DEPTH of water (half the scene's: the floating block feels only the top of it),
    1.5 s after its release (the draft is the mean of the last 0.5 s)."""
    width, top = 0.24, FINE_DEPTH + 0.15
    floating = (f'block=[{{kind="rectangle", name="floating", center=[0.12, {FINE_DEPTH + 0.01}], width=0.08, '
                'height=0.04, density=500.0, release_time=0.5}]')
    scene = load_named_scene("block_in_still_water", [
        f"mps.particle_spacing={FINE}", "time.stop=2.0", f"domain.x_max={width}", f"domain.z_max={top}",
        f"fluid[0].x_max={width}", f"fluid[0].z_max={FINE_DEPTH}",
        f"wall[0].points=[[0.0, {top}], [0.0, 0.0], [{width}, 0.0], [{width}, {top}]]", floating,
        "coupling.highlight_block=floating", "probe=[]"])
    return scene, *run_in_memory(scene)


def test_light_block_floats_at_its_equilibrium_draft(still_water_fine):
    scene, simulation, recorder = still_water_fine
    index = [b.name for b in recorder.info.blocks].index("floating")
    spec = recorder.info.blocks[index]
    height = np.ptp(spec.outline[:, 1])
    expected = spec.density / scene.physics.density * height
    drafts = []
    for frame in recorder.frames:
        if frame.time > scene.time.stop - 0.5:
            # mean draft: the depth of the bottom face's midpoint (the block rolls a few degrees, see tolerances)
            bottom_mid = frame.blocks.position[index] + rotation(frame.blocks.angle[index]) @ [0.0, -0.5 * height]
            drafts.append(water_level_beside(frame, index, recorder, FINE) - bottom_mid[1])
    print(f"floating block: mean draft {np.mean(drafts) * 1e3:.2f} mm against {expected * 1e3:.2f} mm")
    assert abs(np.mean(drafts) - expected) < tol.FLOATING_DRAFT_REL * height, (np.mean(drafts), expected)


def test_light_block_floats_carried_by_the_water_alone(still_water_fine):
    _, _, recorder = still_water_fine
    _, position = recorder.block_series("floating", "position")
    assert np.isfinite(position).all()
    assert abs(position[-1, 1] - FINE_DEPTH) < 0.5 * 0.04  # at the surface, neither sunk nor thrown out
    assert recorder.frames[-1].blocks.contact_force[0, 1] == 0.0  # no contact: the water alone carries it


def test_floating_block_released_off_equilibrium_never_gains_energy(still_water_fine):
    """The fine tank's floating block, released with 1 cm under water, half its floating draft: its mechanical
    energy (with the hydrostatic heave stiffness ρ g W) never exceeds the value at release and has decayed 1.2 s
    later."""
    scene, _, recorder = still_water_fine
    spec = next(b for b in recorder.info.blocks if b.name == "floating")
    t, position = recorder.block_series("floating", "position")
    _, velocity = recorder.block_series("floating", "velocity")
    _, spin = recorder.block_series("floating", "angular_velocity")
    release = scene.block[0].release_time
    after = t >= release
    z_eq = position[t > t[-1] - 0.3, 1].mean()
    stiffness = scene.physics.density * scene.physics.gravity * np.ptp(spec.outline[:, 0])  # ρ g W per unit width
    energy = (0.5 * spec.mass * (velocity**2).sum(axis=1) + 0.5 * spec.inertia * spin**2
              + 0.5 * stiffness * (position[:, 1] - z_eq) ** 2)[after]
    assert energy[0] > 0.0
    print(f"floating block: energy max / release = {energy.max() / energy[0]:.3f}, "
          f"last 0.3 s / release = {energy[t[after] > t[-1] - 0.3].mean() / energy[0]:.3f}")
    assert energy.max() <= (1.0 + tol.ENERGY_GAIN_REL) * energy[0], energy.max() / energy[0]
    assert energy[t[after] > t[-1] - 0.3].mean() < tol.ENERGY_DECAY_FRACTION * energy[0]


def test_the_overlap_drag_acts_on_the_flow_not_on_the_predictors_gravity():
    """The overlap drag (docs/physics.md §7.4) on the water around the fixed submerged block of block_in_still_water,
    applied by the coupling to velocities set by hand after one step. Water at rest after the predictor, u* = Δt g,
    feels none: the step's pressure takes Δt g out again, and a drag on it acted in still water (it made resting
    blocks creep, docs/validation/coupling.md §7f). A horizontal flow U on top of Δt g is dragged by the law: every
    changed velocity is along a face normal n with |Δu| = |u_n| (1 − f(Δt K_b |u_n|)), u_n = U·n, f as
    ``mps.porous.drag_factor``, and the reaction pushes the block downstream."""
    scene = load_named_scene("block_in_still_water", ["time.stop=0.001"])
    simulation, _ = run_in_memory(scene)
    fluid, coupling = simulation.stage("fluid"), simulation.stage("fluid_blocks")
    state, dt, k_drag = fluid.state, scene.time.dt, coupling.settings.drag_constant
    block = next(b for b in scene.block if b.name == "submerged")
    x = state.x.to_numpy()
    margin = 2 * scene.mps.particle_spacing  # the block and two water spacings around it: 12 x 8 particles
    near = ((np.abs(x[:, 0] - block.center[0]) < 0.5 * block.width + margin)
            & (np.abs(x[:, 1] - block.center[1]) < 0.5 * block.height + margin))
    gravity_step = -coupling.settings.gravity * dt

    def dragged(u):
        state.v.from_numpy(np.tile([u, gravity_step], (state.count, 1)).astype(state.v.to_numpy().dtype))
        coupling.apply(state, fluid.neighbors, dt, -gravity_step)
        return coupling.dv.to_numpy().astype(np.float64)[near], coupling.drag_force.to_numpy()[0]

    dv, reaction = dragged(0.0)
    assert np.count_nonzero(near) > 50
    assert np.all(dv == 0.0) and np.all(reaction == 0.0)
    flow = 0.2  # [m/s]
    dv, reaction = dragged(flow)
    changed = np.linalg.norm(dv, axis=1) > 0.0
    assert np.count_nonzero(changed) > 10
    size = np.linalg.norm(dv[changed], axis=1)
    normal = dv[changed] / size[:, None]
    u_n = np.abs(flow * normal[:, 0])
    a = dt * k_drag * u_n
    expected = u_n * (1.0 - np.where(a > 0.5, 0.25 / np.maximum(a, 0.5), 1.0 - a))
    np.testing.assert_allclose(size, expected, rtol=1e-9)
    print(f"overlap drag: {np.count_nonzero(changed)} particles dragged, reaction {reaction} N/m")
    assert reaction[0] > 0.0 and abs(reaction[1]) < 1e-9 * reaction[0]


def test_seepage_through_a_permeable_duct_matches_the_drag_law():
    scene = load_named_scene("porous_channel")
    _, recorder = run_in_memory(scene)
    t, left = recorder.probe_series("level_left")
    _, right = recorder.probe_series("level_right")
    _, velocity = recorder.probe_series("duct_velocity")
    mound = scene.mound[0]
    k = 0.5 * mound.drag_coefficient * (1 - mound.porosity) / mound.porosity / L0  # K of the drag law, restated
    length = np.ptp([p[0] for p in mound.points])
    quasi_steady = t > 0.3
    u = velocity[quasi_steady, 0]
    head_loss = (left[quasi_steady, 0] - right[quasi_steady, 0]).mean()
    predicted = (k * length * np.abs(u) * u).mean() / scene.physics.gravity  # ∫ K|u|u dx / g along the duct
    print(f"seepage: head loss {head_loss:.4f} m, drag-law integral {predicted:.4f} m, ratio {predicted / head_loss:.3f}")
    assert head_loss > 0.1 and u.mean() > 0.05  # a real flow under a real head
    assert abs(predicted / head_loss - 1.0) < tol.SEEPAGE_HEAD_LOSS_REL, (predicted, head_loss)


def interior_cell_area(position, fluid_interior, surface, spacing, radius):
    """The mean Voronoi cell area, over l0², of the water particles in ``fluid_interior`` farther than ``radius``
    (r_e,n) from every particle in ``surface``, in the tessellation of all ``position`` (water and wall). A reading
    of the positions alone: exactly 1 on the initial lattice, above 1 where the water spreads apart, whatever
    number density the PPE's source holds at n0 (docs/validation/mps.md, ninth to eleventh passes). Cells over
    2 l0² (up to 6 of ~570 in a frame, up to 8 l0²) border a void and are left out; fewer than 3 % may be."""
    from scipy.spatial import Voronoi, cKDTree

    deep = fluid_interior.copy()
    if surface.any():
        distance, _ = cKDTree(position[surface]).query(position[deep], k=1)
        deep[np.flatnonzero(deep)[distance < radius]] = False
    tessellation = Voronoi(position)
    areas = []
    for i in np.flatnonzero(deep):
        region = tessellation.regions[tessellation.point_region[i]]
        if -1 in region or not region:  # unbounded: not a deep-interior cell after all
            continue
        x, z = tessellation.vertices[region].T
        areas.append(0.5 * abs(np.dot(x, np.roll(z, 1)) - np.dot(z, np.roll(x, 1))))
    areas = np.array(areas) / spacing**2
    spacing_cells = areas[areas < 2.0]  # a larger cell borders a void (a pocket of air), not the water's spacing
    assert len(spacing_cells) > 100 and len(areas) - len(spacing_cells) < 0.03 * len(areas), (len(areas), len(spacing_cells))
    return spacing_cells.mean()


def test_dam_break_flows_through_the_permeable_layer_and_keeps_its_volume():
    """The water's volume per particle, read from the positions of the deep-interior water every 20 steps
    (``interior_cell_area``), stays within POROUS_VOLUME_REL of l0² while the column runs through the mound. A
    number-density reading (n0 over the mean n) cannot serve here: each reads the source that holds its own weight
    at n0 as exact (docs/validation/mps.md, ninth pass)."""
    from tidemmps.contract.kinds import FLUID, REMOVED
    from tidemmps.mps.operators import SURFACE
    from tidemmps.scene.build import build_simulation

    scene = load_named_scene("porous_dam_break", ["time.stop=1.0"])
    simulation = build_simulation(scene)
    fluid = simulation.stage("fluid")
    l0 = scene.mps.particle_spacing
    inside_counts, volumes = [], []
    while simulation.time < scene.time.stop - 1e-9:
        simulation.step()
        if simulation.iteration % 20 == 0:
            kind, flag = fluid.state.kind.to_numpy(), fluid.fields.flag.to_numpy()
            present = kind != REMOVED  # a droplet over the far wall leaves the domain (domain.max_lost_fraction)
            water, position = kind[present] == FLUID, fluid.state.x.to_numpy()[present]
            on_surface = flag[present] == SURFACE
            volumes.append(interior_cell_area(position, water & ~on_surface, water & on_surface, l0,
                                              scene.mps.radius_density * l0))
            inside_counts.append(fluid.mound.inside_mask().sum())
    volume = np.array(volumes)
    print(f"porous dam break: area per deep-interior particle {volume.min():.4f}-{volume.max():.4f} l0²")
    assert np.abs(volume - 1.0).max() < tol.POROUS_VOLUME_REL, (volume.min(), volume.max())
    host = fluid.state.to_host()
    water = host["position"][host["kind"] == FLUID]
    mound_end = max(p[0] for p in scene.mound[0].points)
    assert (water[:, 0] > mound_end).sum() > 50  # water came out on the far side of the mound
    assert max(inside_counts) > min(inside_counts)  # and the mound took water in on the way
    assert np.isfinite(host["velocity"][host["kind"] != REMOVED]).all()


def test_dam_break_pushes_a_free_block_downstream_and_stays_stable():
    scene = load_named_scene("dam_break_block")
    simulation, recorder = run_in_memory(scene)
    t, position = recorder.block_series("block", "position")
    print(f"dam break block: moved {position[-1, 0] - position[0, 0]:.3f} m downstream")
    assert position[-1, 0] - position[0, 0] > 0.08  # moved downstream by more than its own width
    assert np.isfinite(position).all()
    host = simulation.stage("fluid").state.to_host()
    assert np.isfinite(host["position"]).all() and np.isfinite(host["pressure"]).all()
    assert [e.block for e in recorder.events()] == ["block"]
    assert simulation.time >= scene.time.stop
