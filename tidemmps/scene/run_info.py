"""Scene + built simulation → :class:`~tidemmps.contract.run_info.RunInfo`, what the recorders lay out before the
first step (blocks, wave grid, drawing scales)."""

from __future__ import annotations

import numpy as np

from tidemmps.contract.kinds import FLUID
from tidemmps.contract.particles import ParticleSet
from tidemmps.contract.run_info import BlockSpec, RunInfo, WaveGridSpec
from tidemmps.scene.geometry import block_walls, has_interface, piston_particles, support_discs
from tidemmps.scene.loader import resolved_toml
from tidemmps.version import __version__

# Automatic vertical exaggeration of the wave drawing: the deepest water spans this fraction of the grid length.
WAVE_DRAWING_DEPTH_FRACTION = 0.2


def fluid_height(particles: ParticleSet, spacing: float) -> float:
    z = particles.position[particles.kind == FLUID, 1]
    return float(z.max() - z.min() + spacing) if len(z) else 0.0


def pressure_color_max(scene, particles: ParticleSet) -> float:
    """Top of the fixed pressure colour scale [Pa]: the scene's value, or ρ g × height of the initial fluid."""
    if scene.output.pressure_color_max > 0.0:
        return scene.output.pressure_color_max
    height = fluid_height(particles, scene.mps.particle_spacing)
    return scene.physics.density * scene.physics.gravity * max(height, scene.mps.particle_spacing)


def block_specs(simulation) -> tuple[BlockSpec, ...]:
    if not simulation.has_stage("blocks"):
        return ()
    return tuple(BlockSpec(s.name, s.outline, s.offsets, s.mass, s.inertia, s.density, s.fixed,
                           tuple(float(v) for v in s.center))
                 for s in simulation.stage("blocks").shapes)


def contact_force_scale(scene, blocks: tuple[BlockSpec, ...]) -> float:
    """Arrow length per force [m per N/m]: the scene's, or a force equal to the heaviest block's weight drawn as
    long as that block's longest side."""
    if scene.output.contact_force_scale > 0.0 or not blocks:
        return scene.output.contact_force_scale
    heaviest = max(blocks, key=lambda b: b.mass)
    size = float(np.ptp(heaviest.outline, axis=0).max())
    return size / max(heaviest.mass * scene.physics.gravity, 1e-12)


def wave_grid_spec(scene, simulation) -> WaveGridSpec | None:
    if not simulation.has_stage("waves"):
        return None
    waves = simulation.stage("waves")
    grid = waves.grid
    h_max = float(grid.depth.max())
    exaggeration = scene.output.wave_exaggeration or WAVE_DRAWING_DEPTH_FRACTION * (grid.x_max - grid.x_min) / h_max
    gauges = tuple((p.name, p.x) for p in scene.probe if p.kind == "water_level")
    return WaveGridSpec(grid.x, grid.x_faces, grid.depth, waves.settings.still_water_level, grid.cell_size, waves.dt,
                        waves.settings.dispersion, exaggeration, gauges)


def run_info(scene, particles: ParticleSet, simulation, git_commit: str = "unknown") -> RunInfo:
    d = scene.domain
    blocks = block_specs(simulation)
    dem = simulation.has_stage("blocks")
    return RunInfo(
        app_id="tidemmps", run_name=scene.name or "scene", scene_text=resolved_toml(scene),
        package_version=__version__, git_commit=git_commit, particle_kind=particles.kind.astype(np.int8),
        initial_position=particles.position, particle_spacing=scene.mps.particle_spacing,
        domain=(d.x_min, d.x_max, d.z_min, d.z_max), pressure_color_max=pressure_color_max(scene, particles),
        probes=tuple(p.spec() for p in simulation.probes), store_particles=scene.output.particles,
        statistics=simulation.statistic_specs(), blocks=blocks,
        block_spacing=simulation.stage("blocks").settings.particle_spacing if dem else 0.0,
        support_position=support_discs(scene) if dem else None,
        wall_segments=block_walls(scene) if dem else None,
        contact_force_scale=contact_force_scale(scene, blocks), block_particles=scene.output.block_particles,
        contact_arrows=scene.output.contact_arrows,
        mound_polygons=tuple(np.asarray(m.points, float) for m in scene.mound),
        coupled=simulation.has_stage("fluid_blocks"), alpha_b=scene.coupling.effective_alpha_b,
        drag_reaction=scene.coupling.effective_drag_reaction,
        water_density=scene.physics.density if np.any(particles.kind == FLUID) else 0.0,
        gravity=scene.physics.gravity,
        waves=wave_grid_spec(scene, simulation),
        moving_particles=piston_particles(scene, particles) if has_interface(scene) else None)
