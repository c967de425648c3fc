"""The only wiring code: scene → particles → solver → probes → ``Simulation``; and the ``check`` summary.

``describe(scene)`` works on the host only (geometry and lattice sums), so ``tidemmps check`` compiles nothing.
"""

from __future__ import annotations

import math

from tidemmps.diagnostics.probes import build_probes
from tidemmps.geometry.lattice import DUMMY, FLUID, WALL, ParticleSet, build_particles, wall_layer_counts
from tidemmps.mps.lattice_constants import lattice_constants
from tidemmps.simulation import Clock, Simulation


def build_particle_set(scene) -> ParticleSet:
    m = scene.mps
    wall, total = wall_layer_counts(m.radius_density, m.radius_laplacian)
    return build_particles(scene, wall, total)


def clock_of(scene) -> Clock:
    t = scene.time
    return Clock(stop=t.stop, dt_max=t.dt, courant=t.courant, viscous_number=t.viscous_number,
                 spacing=scene.mps.particle_spacing, viscosity=scene.physics.viscosity,
                 output_interval=scene.output.interval)


def mps_settings(scene):
    from tidemmps.mps.solver import MPSSettings

    m, ph, d = scene.mps, scene.physics, scene.domain
    _, total = wall_layer_counts(m.radius_density, m.radius_laplacian)
    return MPSSettings(
        particle_spacing=m.particle_spacing, radius_density=m.radius_density, radius_laplacian=m.radius_laplacian,
        surface_threshold=m.surface_threshold, density=ph.density, viscosity=ph.viscosity, gravity=ph.gravity,
        compressibility=m.compressibility, source_relaxation=m.source_relaxation, gradient=m.gradient,
        collision_distance=m.collision_distance, collision_restitution=m.collision_restitution,
        clip_negative_pressure=m.clip_negative_pressure, pressure_solver=m.pressure_solver,
        solver_tolerance=m.solver_tolerance, solver_max_iterations=m.solver_max_iterations,
        jacobi_relaxation=m.jacobi_relaxation, reorder_interval=m.reorder_interval,
        bounds=(d.x_min, d.x_max, d.z_min, d.z_max), grid_margin=(total + 1) * m.particle_spacing)


def build_simulation(scene, particles: ParticleSet | None = None) -> Simulation:
    """Allocate the fields and compile-ready solver for ``scene`` (the Taichi runtime must be initialised)."""
    from tidemmps.mps.solver import MPSSolver

    particles = build_particle_set(scene) if particles is None else particles
    solver = MPSSolver(particles, mps_settings(scene))
    return Simulation(solver, build_probes(scene), clock_of(scene))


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
    """What ``scene`` would build: particle counts, n0 and λ, Δt and its Courant and viscous numbers."""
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
        "pressure_solver": m.pressure_solver, "solver_tolerance": m.solver_tolerance,
    }
