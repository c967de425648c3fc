"""The only wiring code: scene → particles and blocks → solvers → probes → ``Simulation``; the ``check`` summary.

A scene builds only the physics it has: ``[[fluid]]`` regions make an MPS solver, blocks make a DEM solver,
``[boussinesq]`` the offshore wave model (no particle field).
``describe(scene)`` works on the host only (geometry and lattice sums), so ``tidemmps check`` compiles nothing.
"""

from __future__ import annotations

import math

import numpy as np

from tidemmps.dem.contact_law import ContactLaw, stability_limits
from tidemmps.diagnostics.probes import build_probes
from tidemmps.errors import SceneError
from tidemmps.geometry.blocks import block_shapes, block_spacing, scene_support_points, wall_segments
from tidemmps.geometry.lattice import DUMMY, FLUID, WALL, ParticleSet, build_particles, wall_layer_counts
from tidemmps.mps.lattice_constants import lattice_constants
from tidemmps.simulation import Clock, Simulation


def has_fluid(scene) -> bool:
    return bool(scene.fluid) or any(m.fill for m in scene.mound)


def has_blocks(scene) -> bool:
    return bool(scene.block or scene.block_row)


def has_waves(scene) -> bool:
    return scene.boussinesq is not None


def check_physics(scene, shapes) -> None:
    """The scene has something to simulate, and what it combines can be coupled (``shapes``: its blocks)."""
    if not has_fluid(scene) and not has_blocks(scene) and not has_waves(scene):
        raise SceneError(scene.source_path, "fluid", "the scene has neither [[fluid]] regions, blocks nor a "
                         "[boussinesq] wave model")
    if has_fluid(scene) and has_blocks(scene):
        from tidemmps.coupling.fluid_blocks import is_convex

        for shape in shapes:
            if not is_convex(shape.outline):
                raise SceneError(scene.source_path, "block", f"block '{shape.name}' is not convex; the band "
                                 "pressure force needs convex outlines (split it into convex blocks)")


def build_particle_set(scene) -> ParticleSet:
    """The MPS particles (fluid, wall, dummy); empty for a scene without fluid."""
    if not has_fluid(scene):
        empty = np.zeros((0, 2))
        return ParticleSet(empty, empty, np.zeros(0, np.int8))
    m = scene.mps
    wall, total = wall_layer_counts(m.radius_density, m.radius_laplacian)
    return build_particles(scene, wall, total)


def clock_of(scene) -> Clock:
    """Courant limit on the finest spacing present; viscous limit only with fluid."""
    t = scene.time
    spacings = ([scene.mps.particle_spacing] if has_fluid(scene) else []) + \
               ([block_spacing(scene)] if has_blocks(scene) else [])
    return Clock(stop=t.stop, dt_max=t.dt, courant=t.courant, viscous_number=t.viscous_number,
                 spacing=min(spacings or [scene.mps.particle_spacing]),
                 viscosity=scene.physics.viscosity if has_fluid(scene) else 0.0,
                 output_interval=scene.output.interval)


def contact_law(scene) -> ContactLaw:
    d = scene.dem
    return ContactLaw(alpha_kn=d.alpha_kn, alpha_cn=d.alpha_cn, alpha_ks=d.alpha_ks, alpha_cs=d.alpha_cs,
                      reference_dt=d.reference_dt, friction=d.friction, normal_spring=d.normal_spring)


def check_dem_stability(scene, shapes) -> dict:
    """Refuse (SceneError on ``dem.substeps``) a DEM sub-step above the critical step of any contact kind."""
    law = contact_law(scene)
    dt_dem = scene.time.dt / scene.dem.substeps
    limits = stability_limits(law, [s.particle_mass for s in shapes], block_pairs=len(shapes) > 1)
    worst = min(limits, key=lambda limit: limit.critical_dt)
    if dt_dem > worst.critical_dt:
        needed = math.ceil(scene.time.dt / worst.critical_dt)
        raise SceneError(
            scene.source_path, "dem.substeps",
            f"dt_DEM = time.dt / dem.substeps = {dt_dem:.3g} s exceeds the critical step {worst.critical_dt:.3g} s "
            f"of {worst.pair} {worst.component} contacts; raise dem.substeps to at least {needed} "
            f"(or lower time.dt, dem.alpha_k{worst.component[0]} or dem.alpha_c{worst.component[0]})")
    return {"dt_dem_s": dt_dem, "critical_dt_s": worst.critical_dt, "critical_contact": f"{worst.pair} {worst.component}"}


def dem_settings(scene):
    from tidemmps.dem.solver import DEMSettings

    d, dom = scene.dem, scene.domain
    return DEMSettings(particle_spacing=block_spacing(scene), substeps=d.substeps, law=contact_law(scene),
                       gravity=scene.physics.gravity, max_speed=d.max_speed, max_overlap=d.max_overlap,
                       bounds=(dom.x_min, dom.x_max, dom.z_min, dom.z_max))


def mps_settings(scene):
    from tidemmps.mps.solver import MPSSettings

    m, ph, d = scene.mps, scene.physics, scene.domain
    _, total = wall_layer_counts(m.radius_density, m.radius_laplacian)
    return MPSSettings(
        particle_spacing=m.particle_spacing, radius_density=m.radius_density, radius_laplacian=m.radius_laplacian,
        surface_threshold=m.surface_threshold, density=ph.density, viscosity=ph.viscosity, gravity=ph.gravity,
        compressibility=m.compressibility, source_relaxation=m.source_relaxation, source=m.source,
        density_weight=m.density_weight, gradient=m.gradient, gradient_correction=m.gradient_correction,
        collision_distance=m.collision_distance, collision_restitution=m.collision_restitution,
        clip_negative_pressure=m.clip_negative_pressure, pressure_solver=m.pressure_solver,
        solver_tolerance=m.solver_tolerance, solver_max_iterations=m.solver_max_iterations,
        jacobi_relaxation=m.jacobi_relaxation, preconditioner=m.preconditioner, ssor_relaxation=m.ssor_relaxation,
        reorder_interval=m.reorder_interval,
        bounds=(d.x_min, d.x_max, d.z_min, d.z_max), grid_margin=(total + 1) * m.particle_spacing)


def mound_drag(scene, particle_count: int):
    from tidemmps.mps.porous import MoundDrag, mound_drag_coefficient

    l0 = scene.mps.particle_spacing
    return MoundDrag([np.asarray(m.points, float) for m in scene.mound],
                     [mound_drag_coefficient(m.drag_coefficient, m.porosity, l0) for m in scene.mound],
                     l0, particle_count)


def coupling_settings(scene, shapes):
    from tidemmps.coupling.fluid_blocks import CouplingSettings

    c, l0 = scene.coupling, scene.mps.particle_spacing
    names = [s.name for s in shapes]
    return CouplingSettings(
        mode=c.mode, band_width=c.band_width * l0, alpha_b=c.effective_alpha_b, drag_coefficient=c.drag_coefficient,
        block_porosity=c.block_porosity, drag_reaction=c.effective_drag_reaction, density=scene.physics.density,
        gravity=scene.physics.gravity, fluid_spacing=l0, block_spacing=block_spacing(scene),
        highlight_block=names.index(c.highlight_block) if c.highlight_block else -1)


def build_simulation(scene, particles: ParticleSet | None = None) -> Simulation:
    """Allocate the fields and compile-ready solvers for ``scene`` (the Taichi runtime must be initialised).

    Water builds an MPS solver (with the mound drag when there are mounds), blocks a DEM solver, both together
    the fluid–block coupling, whose overlap drag joins the MPS body forces.
    """
    shapes = block_shapes(scene)
    check_physics(scene, shapes)
    fluid = blocks = coupling = mound = None
    if has_fluid(scene):
        from tidemmps.mps.solver import MPSSolver

        particles = build_particle_set(scene) if particles is None else particles
        mound = mound_drag(scene, particles.count) if scene.mound else None
        fluid = MPSSolver(particles, mps_settings(scene), [mound] if mound else [])
    if shapes:
        from tidemmps.dem.solver import DEMSolver

        check_dem_stability(scene, shapes)
        blocks = DEMSolver(shapes, scene_support_points(scene), wall_segments(scene), dem_settings(scene))
    if fluid is not None and blocks is not None:
        from tidemmps.coupling.fluid_blocks import FluidBlockCoupling

        coupling = FluidBlockCoupling(fluid, blocks, coupling_settings(scene, shapes))
        fluid.body_forces.append(coupling)
    waves = None
    if has_waves(scene):
        from tidemmps.boussinesq.build import wave_model

        waves = wave_model(scene)
    return Simulation(fluid, blocks, build_probes(scene, shapes, waves), clock_of(scene), coupling, mound, waves)


def fluid_height(particles: ParticleSet, spacing: float) -> float:
    z = particles.position[particles.kind == FLUID, 1]
    return float(z.max() - z.min() + spacing) if len(z) else 0.0


def pressure_color_max(scene, particles: ParticleSet) -> float:
    """Top of the fixed pressure colour scale [Pa]: the scene's value, or ρ g × height of the initial fluid."""
    if scene.output.pressure_color_max > 0.0:
        return scene.output.pressure_color_max
    height = fluid_height(particles, scene.mps.particle_spacing)
    return scene.physics.density * scene.physics.gravity * max(height, scene.mps.particle_spacing)


def describe(scene, particles: ParticleSet | None = None) -> dict:
    """What ``scene`` would build: particle counts, n0 and λ, Δt and its Courant and viscous numbers; blocks."""
    shapes = block_shapes(scene)
    check_physics(scene, shapes)
    particles = build_particle_set(scene) if particles is None else particles
    m, l0 = scene.mps, scene.mps.particle_spacing
    cn, cl = lattice_constants(m.radius_density, l0), lattice_constants(m.radius_laplacian, l0)
    clock = clock_of(scene)
    height = fluid_height(particles, l0)
    speed = math.sqrt(2.0 * scene.physics.gravity * height)  # free-fall speed over the fluid height
    dt = clock.dt(speed)
    return {
        "scene": scene.name,
        "particles": {"fluid": particles.count_of(FLUID), "wall": particles.count_of(WALL),
                      "dummy": particles.count_of(DUMMY), "total": particles.count},
        "particle_spacing_m": l0,
        "n0_density": cn.n0, "n0_laplacian": cl.n0, "lambda_m2": cl.lam, "lambda_over_l0_sq": cl.lam / l0**2,
        "reference_speed_m_s": speed,
        "dt_max_s": clock.dt_max, "dt_at_reference_speed_s": dt,
        "courant_at_dt_max": speed * clock.dt_max / l0, "courant_at_dt": speed * dt / l0,
        "viscous_number_at_dt": scene.physics.viscosity * dt / l0**2,
        # Δt √(g H)/l0 at dt_max, against simulation.GRAVITY_WAVE_LIMIT
        "gravity_wave_number_at_dt_max": clock.dt_max * math.sqrt(scene.physics.gravity * height) / l0,
        "pressure_solver": m.pressure_solver, "solver_tolerance": m.solver_tolerance,
        "preconditioner": m.preconditioner, "source": m.source,
        "gradient": m.gradient, "gradient_correction": m.gradient_correction,
        "fluid": has_fluid(scene), "blocks": describe_blocks(scene, shapes), "waves": describe_waves(scene),
        "coupling": describe_coupling(scene, shapes),
        "mounds": [{"name": m.name, "drag_constant_per_m": 0.5 * m.drag_coefficient * (1 - m.porosity) / m.porosity / l0,
                    "porosity": m.porosity} for m in scene.mound],
    }


def describe_coupling(scene, shapes) -> dict | None:
    """Mode, α_b, band width, overlap-drag constant and drag reaction; ``None`` unless water and blocks meet."""
    if not (has_fluid(scene) and has_blocks(scene)):
        return None
    c = coupling_settings(scene, shapes)
    return {"mode": c.mode, "alpha_b": c.alpha_b, "band_width_m": c.band_width, "drag_constant_per_m": c.drag_constant,
            "drag_reaction": c.drag_reaction}


def describe_blocks(scene, shapes) -> dict | None:
    """Block counts, masses, contact constants and the DEM stability margin; ``None`` without blocks."""
    if not shapes:
        return None
    law = contact_law(scene)
    m = min(s.particle_mass for s in shapes)
    kn, eta_n, ks, eta_s = law.constants(m)
    return {"count": len(shapes), "particles": sum(s.particle_count for s in shapes),
            "supports": len(scene_support_points(scene)), "wall_segments": len(wall_segments(scene)),
            "spacing_m": block_spacing(scene), "mass_min_kg_per_m": min(s.mass for s in shapes),
            "mass_max_kg_per_m": max(s.mass for s in shapes), "particle_mass_kg_per_m": m,
            "kn": kn, "eta_n": eta_n, "ks": ks, "eta_s": eta_s, "substeps": scene.dem.substeps,
            **check_dem_stability(scene, shapes)}


def describe_waves(scene) -> dict | None:
    """Grid, step and wave makers of the Boussinesq model; ``None`` without one (host only, nothing compiles)."""
    if not has_waves(scene):
        return None
    from tidemmps.boussinesq.build import describe_wave_model

    return describe_wave_model(scene)
