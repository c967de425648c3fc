"""What a scene would build, for ``tidemmps check``: on the host only (geometry and lattice sums), so nothing
compiles and Taichi is not imported."""

from __future__ import annotations

import math

from tidemmps.contract.kinds import DUMMY, FLUID, WALL
from tidemmps.dem.contact_law import ContactBody, contact_mass
from tidemmps.mps.lattice_constants import lattice_constants
from tidemmps.mps.mound_law import mound_drag_coefficient
from tidemmps.mps.stability import stability_warnings
from tidemmps.scene import geometry
from tidemmps.scene.build import check_dem_stability, check_interface_water, check_physics
from tidemmps.scene.run_info import fluid_height
from tidemmps.scene.settings import contact_law, coupling_settings, mps_settings
from tidemmps.scene.wave_model import describe_wave_model


def describe(scene, particles=None) -> dict:
    """Particle counts, n0 and λ, Δt with its Courant, viscous and gravity-wave numbers; blocks, coupling, mounds
    and the wave model, each ``None`` when absent. ``particles``: the scene's particle set if already built."""
    shapes = geometry.block_shapes(scene)
    check_physics(scene, shapes)
    waves = describe_waves(scene)
    particles = geometry.particle_set(scene) if particles is None else particles
    if geometry.has_interface(scene):
        check_interface_water(scene, particles)  # as the build does: check refuses what run would
    m, l0 = scene.mps, scene.mps.particle_spacing
    cn, cl = lattice_constants(m.radius_density, l0), lattice_constants(m.radius_laplacian, l0)
    height = fluid_height(particles, l0)
    speed = math.sqrt(2.0 * scene.physics.gravity * height)  # free-fall speed over the fluid height
    wave = gravity_wave_number(scene, particles)
    dt_max = scene.time.dt
    dt = min(dt_max, mps_settings(scene).stable_dt(speed))
    return {
        "scene": scene.name,
        "particles": {"fluid": particles.count_of(FLUID), "wall": particles.count_of(WALL),
                      "dummy": particles.count_of(DUMMY), "total": particles.count},
        "particle_spacing_m": l0,
        "n0_density": cn.n0, "n0_laplacian": cl.n0, "lambda_m2": cl.lam, "lambda_over_l0_sq": cl.lam / l0**2,
        "reference_speed_m_s": speed,
        "dt_max_s": dt_max, "dt_at_reference_speed_s": dt,
        "courant_at_dt_max": speed * dt_max / l0, "courant_at_dt": speed * dt / l0,
        "viscous_number_at_dt": scene.physics.viscosity * dt / l0**2,
        "gravity_wave_number_at_dt_max": wave,
        "warnings": water_warnings(scene, particles),
        "pressure_solver": m.pressure_solver, "solver_tolerance": m.solver_tolerance,
        "preconditioner": m.preconditioner, "source": m.source, "source_weight": m.effective_source_weight,
        "density_oscillation_time_s": m.effective_density_oscillation_time,
        "gradient": m.gradient, "gradient_correction": m.gradient_correction,
        "fluid": geometry.has_fluid(scene), "blocks": describe_blocks(scene, shapes), "waves": waves,
        "coupling": describe_coupling(scene, shapes), "interface": describe_interface(scene, waves),
        "mounds": [{"name": mound.name, "porosity": mound.porosity,
                    "drag_constant_per_m": mound_drag_coefficient(mound.drag_coefficient, mound.porosity, l0)}
                   for mound in scene.mound],
    }


def gravity_wave_number(scene, particles) -> float:
    """Δt_max √(g H)/l0, H the height of the initial water (against ``mps.stability.GRAVITY_WAVE_LIMIT``)."""
    l0 = scene.mps.particle_spacing
    return scene.time.dt * math.sqrt(scene.physics.gravity * fluid_height(particles, l0)) / l0


def water_warnings(scene, particles) -> list[str]:
    """``mps.stability.stability_warnings`` of the scene's water (none without water); ``check`` and ``run``
    print them."""
    if not geometry.has_fluid(scene):
        return []
    return stability_warnings(gravity_wave_number(scene, particles), scene.mps.solver_tolerance)


def describe_coupling(scene, shapes) -> dict | None:
    """Mode, α_b, band width, overlap-drag constant and drag reaction; ``None`` unless water and blocks meet."""
    if not (geometry.has_fluid(scene) and geometry.has_blocks(scene)):
        return None
    c = coupling_settings(scene, [s.name for s in shapes])
    return {"mode": c.mode, "alpha_b": c.alpha_b, "band_width_m": c.band_width, "drag_constant_per_m": c.drag_constant,
            "drag_reaction": c.drag_reaction}


def describe_interface(scene, waves: dict | None) -> dict | None:
    """Where the wave model meets the MPS water, how often they exchange (the wave step of ``waves``, the
    description of the wave model) and how far the piston may travel; ``None`` without an ``[interface]``."""
    if not geometry.has_interface(scene):
        return None
    i, box = scene.interface, geometry.piston_box(scene)
    wave_dt = waves["dt_s"]
    return {"mode": i.mode, "x_m": box.x_max, "depth_m": scene.boussinesq.still_water_level - box.z_min,
            "exchange_interval_s": wave_dt, "mps_steps_per_exchange": math.ceil(wave_dt / scene.time.dt - 1e-9),
            "piston_thickness_m": box.x_max - box.x_min, "stroke_m": i.max_stroke,
            "stroke_range_m": (box.x_max - i.max_stroke, box.x_max + i.max_stroke),
            "level_strip_m": (box.x_max + i.level_offset * scene.mps.particle_spacing,
                              box.x_max + (i.level_offset + i.level_width) * scene.mps.particle_spacing)}


def describe_blocks(scene, shapes) -> dict | None:
    """Block counts, masses, the contact law and its constants against a wall (for the lightest block) and the DEM
    stability margin; ``None`` without blocks."""
    if not shapes:
        return None
    law = contact_law(scene)
    lightest = ContactBody.of(min(shapes, key=lambda s: (s.mass, s.particle_mass)))
    kn, eta_n, ks, eta_s = law.constants(contact_mass(law, lightest, None))
    return {"count": len(shapes), "particles": sum(s.particle_count for s in shapes),
            "supports": len(geometry.support_discs(scene)), "wall_segments": len(geometry.block_walls(scene)),
            "solid": [s.name for s in shapes if s.solid],
            "spacing_m": geometry.block_spacing(scene), "mass_min_kg_per_m": min(s.mass for s in shapes),
            "mass_max_kg_per_m": max(s.mass for s in shapes), "law_mass_kg_per_m": contact_mass(law, lightest, None),
            "stiffness": law.stiffness, "kn": kn, "eta_n": eta_n, "ks": ks, "eta_s": eta_s,
            "substeps": scene.dem.substeps, **check_dem_stability(scene, shapes)}


def describe_waves(scene) -> dict | None:
    """Grid, step and wave makers of the Boussinesq model; ``None`` without one."""
    return describe_wave_model(scene) if geometry.has_waves(scene) else None
