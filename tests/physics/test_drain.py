"""Water leaving the MPS domain (issue 14): a drain removes the water that enters it and counts it, the arrays
stay compact, and the water that leaves through an open side is counted as lost, up to a bound that stops the run.
Through the scene loader, on the dam break at L/20."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import load_named_scene, run_in_memory
from tidemmps.contract.kinds import FLUID, REMOVED
from tidemmps.errors import SimulationError

COARSE = ["mps.particle_spacing=0.0073", "time.dt=4e-4", "output.interval=0.02"]
# a drain in the far corner of the tank, where the front arrives at t ≈ 0.25 s
DRAIN = ["drain=[{name='corner', x_min=0.45, x_max=0.584, z_min=0.0, z_max=0.08}]"]


@pytest.fixture(scope="module")
def drained():
    simulation, recorder = run_in_memory(load_named_scene("dam_break", COARSE + DRAIN + ["time.stop=0.5"]))
    return simulation, recorder


def test_drain_removes_and_counts_the_water_that_enters_it(drained):
    """Every particle is either water in the domain or drained: the count of water plus the drained volume / l0²
    is the count at the start, at every frame; the drain took a good part of the water."""
    simulation, recorder = drained
    fluid = simulation.stage("fluid")
    l0 = fluid.settings.particle_spacing
    start = int(np.count_nonzero(recorder.frames[0].particles.kind == FLUID))
    t, drained_volume = recorder.solver_series("drained_volume")
    assert np.all(np.diff(drained_volume) >= 0.0)
    for frame in recorder.frames:
        water = int(np.count_nonzero(frame.particles.kind == FLUID))
        removed = int(np.count_nonzero(frame.particles.kind == REMOVED))
        assert water + removed == start
        gone = frame.particles.position[frame.particles.kind == REMOVED]
        assert np.isnan(gone).all()  # a removed particle has no position
    assert fluid.sinks.drained * l0 * l0 == pytest.approx(drained_volume[-1])
    assert fluid.sinks.drained == removed and fluid.sinks.lost == 0
    print(f"drained {fluid.sinks.drained} of {start} particles ({drained_volume[-1]:.4g} m^2 per metre)")
    assert 0.1 * start < fluid.sinks.drained < start


def test_removed_particles_leave_no_hole_in_the_arrays(drained):
    """The solver's active slots are exactly the particles still in the simulation; the removed ones are parked
    past them, so that no kernel visits them."""
    simulation, _ = drained
    state = simulation.stage("fluid").state
    kind = state.kind.to_numpy()
    n = state.active_count
    assert int(state.active[None]) == n
    assert not np.any(kind[:n] == REMOVED) and np.all(kind[n:] == REMOVED)
    assert n == state.count - simulation.stage("fluid").sinks.drained


def scene_water(scene) -> int:
    from tidemmps.scene.geometry import particle_set

    return particle_set(scene).count_of(FLUID)


def test_water_out_of_an_open_side_is_lost_up_to_the_bound():
    """The tank without its right wall: the water that runs out is removed and counted as lost (also in the step
    statistics); past domain.max_lost_fraction the run stops with the lost volume in the message."""
    from tidemmps.scene.build import build_simulation

    open_end = ["wall[0].points=[[0.0, 0.73], [0.0, 0.0], [0.584, 0.0]]"]
    scene = load_named_scene("dam_break", COARSE + open_end + ["time.stop=0.6", "domain.max_lost_fraction=0.05"])
    simulation = build_simulation(scene)
    with pytest.raises(SimulationError, match=r"left the domain .*domain\.max_lost_fraction"):
        simulation.run()
    sinks = simulation.stage("fluid").sinks
    start = scene_water(scene)
    assert sinks.lost_volume > 0.05 * start * 0.0073**2 and sinks.drained == 0
    assert simulation.last_step["lost_volume"] == pytest.approx(sinks.lost_volume)


def test_reinjection_puts_drained_water_back_beside_the_piston():
    """The coupled wall with a drain over the water's top layer near the wall (put in after the start, as
    overtopping would): once a column's worth has drained, the piston steps back by l0 and a column of water
    takes the gap; the water in the domain plus the drained less the re-injected is the water at the start."""
    from tidemmps.mps.sinks import ParticleSinks

    scene = load_named_scene("coupled_wall", ["time.stop=0.6", "output.interval=0.05"])
    from tidemmps.scene.build import build_simulation
    from tidemmps.scene.geometry import particle_set

    particles = particle_set(scene)
    simulation = build_simulation(scene, particles)
    fluid, interface = simulation.stage("fluid"), simulation.stage("waves_fluid")
    l0 = scene.mps.particle_spacing
    start = particles.count_of(FLUID)
    old = fluid.sinks
    fluid.sinks = ParticleSinks([(12.0, 13.0, 0.37, 0.8)], old.lo, old.hi, old.particle_volume, old.max_lost)
    simulation.run()
    # the exchange due next: what drained after the last one (the drain takes about a particle per exchange) goes back
    interface.reinjection.apply(interface.surface.last, interface.velocity)
    kind = fluid.state.kind.to_numpy()[: fluid.state.active_count]
    water = int(np.count_nonzero(kind == FLUID))
    drained, injected = fluid.sinks.drained, interface.reinjection.particles
    column = round(0.4 / l0)
    print(f"drained {drained}, re-injected {injected} particles; piston at {interface.displacement:+.4f} m")
    assert drained >= column and injected >= column and injected % column == 0
    assert water + drained - injected == start
    assert drained - injected < column  # every whole column went back
    assert interface.displacement < -0.9 * l0 * (injected // column)  # stepped back by l0 per column
