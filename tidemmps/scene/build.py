"""The only wiring code: scene → particles and blocks → stages → probes → ``Simulation``.

A scene builds only the physics it has: ``[[fluid]]`` regions (or filled mounds) make the MPS stage ``fluid``,
blocks the DEM stage ``blocks``, both together the exchange ``fluid_blocks`` between them (whose overlap drag
joins the MPS body forces), ``[boussinesq]`` the wave stage ``waves``. They advance in the order fluid,
fluid_blocks, blocks, waves.
"""

from __future__ import annotations

import math

import numpy as np

from tidemmps.contract.kinds import FLUID
from tidemmps.contract.particles import ParticleSet
from tidemmps.coupling.outlines import is_convex
from tidemmps.dem.contact_law import ContactBody, stability_limits
from tidemmps.diagnostics.probes import ProbeContext, build_probe
from tidemmps.errors import SceneError
from tidemmps.geometry.blocks import BlockShape
from tidemmps.scene.geometry import (
    block_shapes,
    block_spacing,
    block_walls,
    has_blocks,
    has_fluid,
    has_interface,
    has_waves,
    particle_set,
    piston_box,
    piston_particles,
    support_discs,
)
from tidemmps.scene.settings import contact_law, coupling_settings, dem_settings, interface_settings, mps_settings
from tidemmps.simulation import Clock, IterationInterval, Simulation, WallTimeLimit


def check_physics(scene, shapes: list[BlockShape]) -> None:
    """The scene has something to simulate, and what it combines can be coupled (``shapes``: its blocks)."""
    if not has_fluid(scene) and not has_blocks(scene) and not has_waves(scene):
        raise SceneError(scene.source_path, "fluid", "the scene has neither [[fluid]] regions, blocks nor a "
                         "[boussinesq] wave model")
    if has_fluid(scene) and has_blocks(scene):
        for shape in shapes:
            if not is_convex(shape.outline):
                raise SceneError(scene.source_path, "block", f"block '{shape.name}' is not convex; the band "
                                 "pressure force needs convex outlines (split it into convex blocks)")


def check_dem_stability(scene, shapes: list[BlockShape]) -> dict:
    """Refuse (SceneError on ``dem.substeps``) a DEM sub-step above the critical step of any contact kind; return
    the margin for ``tidemmps check``."""
    dt_dem = scene.time.dt / scene.dem.substeps
    law = contact_law(scene)
    limits = stability_limits(law, [ContactBody.of(s) for s in shapes], block_pairs=len(shapes) > 1)
    if not limits:  # every block fixed: no contact moves anything
        return {"dt_dem_s": dt_dem, "critical_dt_s": math.inf, "critical_contact": "none (every block fixed)"}
    worst = min(limits, key=lambda limit: limit.critical_dt)
    if dt_dem > worst.critical_dt:
        softer = ("dem.design_speed or dem.damping_ratio, or raise dem.design_overlap" if law.stiffness == "block"
                  else f"dem.alpha_k{worst.component[0]} or dem.alpha_c{worst.component[0]}")
        if not worst.critical_dt > 0.0:  # the damping so far above the spring that the step rounds to 0
            damping = "dem.damping_ratio" if law.stiffness == "block" else f"dem.alpha_c{worst.component[0]}"
            raise SceneError(scene.source_path, "dem.substeps", f"the critical step of {worst.pair} "
                             f"{worst.component} contacts rounds to 0 s (their damping dwarfs their spring): no "
                             f"number of sub-steps is stable; lower {damping}")
        needed = math.ceil(scene.time.dt / worst.critical_dt)
        raise SceneError(
            scene.source_path, "dem.substeps",
            f"dt_DEM = time.dt / dem.substeps = {dt_dem:.3g} s exceeds the critical step {worst.critical_dt:.3g} s "
            f"of {worst.pair} {worst.component} contacts; raise dem.substeps to at least {needed} "
            f"(or lower time.dt, {softer})")
    return {"dt_dem_s": dt_dem, "critical_dt_s": worst.critical_dt, "critical_contact": f"{worst.pair} {worst.component}"}


def mound_drag(scene, particle_count: int):
    from tidemmps.mps.mound_law import mound_drag_coefficient
    from tidemmps.mps.porous import MoundDrag

    l0 = scene.mps.particle_spacing
    return MoundDrag([np.asarray(m.points, float) for m in scene.mound],
                     [mound_drag_coefficient(m.drag_coefficient, m.porosity, l0) for m in scene.mound],
                     l0, particle_count)


def build_stages(scene, particles: ParticleSet | None = None) -> list:
    """The scene's stages, in the order they advance (the Taichi runtime must be initialised): with an interface,
    the wave model and the piston it drives first, so that the MPS steps take the discharge that covers them."""
    shapes = block_shapes(scene)
    check_physics(scene, shapes)
    stages, fluid, blocks = [], None, None
    if has_fluid(scene):
        from tidemmps.mps.solver import MPSSolver

        particles = particle_set(scene) if particles is None else particles
        body_forces = [mound_drag(scene, particles.count)] if scene.mound else []
        piston = None
        if has_interface(scene):
            from tidemmps.mps.moving_wall import MovingWall

            check_interface_water(scene, particles)
            piston = MovingWall(piston_particles(scene, particles), particles.count)
        l0 = scene.mps.particle_spacing
        fluid = MPSSolver(particles, mps_settings(scene), body_forces, [piston] if piston is not None else [],
                          [drain.box() for drain in scene.drain],
                          scene.domain.max_lost_fraction * particles.count_of(FLUID) * l0 * l0)
        if piston is not None:
            from tidemmps.coupling.waves_fluid import interface_stages
            from tidemmps.scene.wave_model import wave_model

            stages += interface_stages(fluid, lambda surface: wave_model(scene, surface), piston,
                                       interface_settings(scene))
        stages.append(fluid)
    if shapes:
        from tidemmps.dem.solver import DEMSolver

        check_dem_stability(scene, shapes)
        blocks = DEMSolver(shapes, support_discs(scene), block_walls(scene), dem_settings(scene))
    if fluid is not None and blocks is not None:
        from tidemmps.coupling.fluid_blocks import FluidBlockCoupling

        coupling = FluidBlockCoupling(fluid, blocks, coupling_settings(scene, [s.name for s in shapes]))
        fluid.body_forces.append(coupling)
        stages.append(coupling)
    if blocks is not None:
        stages.append(blocks)
    if has_waves(scene) and not has_interface(scene):
        from tidemmps.scene.wave_model import wave_model

        stages.append(wave_model(scene))
    return stages


def check_interface_water(scene, particles: ParticleSet) -> None:
    """The MPS water beside the interface stands at the wave model's still-water level over its depth there
    (SceneError on ``interface`` otherwise)."""
    b, l0 = scene.boussinesq, scene.mps.particle_spacing
    x_i = b.x_max
    box = piston_box(scene)
    x, z = particles.position[:, 0], particles.position[:, 1]
    column = (particles.kind == FLUID) & (x > x_i) & (x < x_i + 2 * l0)
    if not column.any():
        raise SceneError(scene.source_path, "interface", f"no MPS water beside the interface x_I = {x_i:g} m: the "
                         "[[fluid]] regions must start there")
    top, bottom = z[column].max() + 0.5 * l0, z[column].min() - 0.5 * l0
    if abs(top - b.still_water_level) > 0.5 * l0 or abs(bottom - box.z_min) > 0.5 * l0:
        raise SceneError(scene.source_path, "interface", f"the MPS water beside x_I = {x_i:g} m stands from "
                         f"z = {bottom:.4g} to {top:.4g} m; the wave model's water there from {box.z_min:.4g} "
                         f"(the still-water level less its depth) to {b.still_water_level:.4g} m: make them agree")


def probe_context(scene, stages) -> ProbeContext:
    """What the probes need from the rest of the scene: l0, the floor, the blocks, the wave grid."""
    named = {stage.name: stage for stage in stages}
    shapes = named["blocks"].shapes if "blocks" in named else []
    waves = named.get("waves")
    return ProbeContext(
        particle_spacing=scene.mps.particle_spacing, floor=scene.domain.z_min,
        block_names=tuple(s.name for s in shapes), block_centers=np.array([s.center for s in shapes]).reshape(-1, 2),
        block_angles=np.array([s.angle for s in shapes]), block_spacing=block_spacing(scene),
        block_thickness=np.array([np.ptp(s.outline, axis=0).min() for s in shapes]),
        block_reach=np.array([np.linalg.norm(s.outline, axis=1).max() for s in shapes]),
        block_density=np.array([s.density for s in shapes]),
        wave_x=waves.grid.x if waves is not None else None,
        still_water_level=waves.settings.still_water_level if waves is not None else 0.0,
        interface_x=scene.boussinesq.x_max if has_interface(scene) else None,
        gravity=scene.physics.gravity, water_density=scene.physics.density)


def build_simulation(scene, particles: ParticleSet | None = None) -> Simulation:
    """The scene's stages and probes on its clock, with its stop rules; recorders are attached by the caller
    (``simulation.add_output``)."""
    stages = build_stages(scene, particles)
    context = probe_context(scene, stages)
    probes = [build_probe(table, context) for table in scene.probe]
    simulation = Simulation(stages, Clock(stop=scene.time.stop, dt_max=scene.time.dt), probes)
    if scene.time.wall_time_limit > 0.0:
        simulation.add_callback(WallTimeLimit(scene.time.wall_time_limit), IterationInterval(1))
    return simulation
