"""``tidemmps check SCENE``: validate a scene and print what it would build, compiling nothing."""

from __future__ import annotations

from tidemmps.scene import load_scene, scene_path
from tidemmps.scene.describe import describe


def command(args) -> int:
    scene = load_scene(scene_path(args.scene), args.overrides)
    info = describe(scene)
    print(f"scene {info['scene']}: valid")
    print_description(info)
    return 0


def print_description(info: dict) -> None:
    """The facts of ``describe(scene)``, indented, one line each (``check`` and, before it steps, ``run``)."""
    if info["fluid"]:
        print_fluid(info)
    if info["blocks"]:
        print_blocks(info["blocks"])
    if info["waves"]:
        print_waves(info["waves"])
    for mound in info["mounds"]:
        print(f"  mound {mound['name'] or '(unnamed)'}: porosity {mound['porosity']:g}, drag constant K = "
              f"{mound['drag_constant_per_m']:.4g} 1/m")
    if info["interface"]:
        print_interface(info["interface"])
    c = info["coupling"]
    if c:
        print(f"  coupling: {c['mode']} mode, alpha_b = {c['alpha_b']:g}, band {c['band_width_m']:.4g} m, overlap "
              f"drag K_b = {c['drag_constant_per_m']:.4g} 1/m, drag reaction {'on' if c['drag_reaction'] else 'off'}")


def print_fluid(info: dict) -> None:
    c = info["particles"]
    print(f"  particles: {c['fluid']} fluid, {c['wall']} wall, {c['dummy']} dummy ({c['total']} total)")
    print(f"  spacing l0 = {info['particle_spacing_m']:.5g} m; n0 = {info['n0_density']:.4f} (density radius), "
          f"{info['n0_laplacian']:.4f} (Laplacian radius); lambda = {info['lambda_over_l0_sq']:.4f} l0^2")
    print(f"  dt_max = {info['dt_max_s']:.3g} s; at the free-fall speed {info['reference_speed_m_s']:.3g} m/s: "
          f"dt = {info['dt_at_reference_speed_s']:.3g} s, Courant {info['courant_at_dt']:.3g} "
          f"(at dt_max {info['courant_at_dt_max']:.3g}), viscous number {info['viscous_number_at_dt']:.3g}")
    print(f"  gravity-wave number dt_max sqrt(g H)/l0 = {info['gravity_wave_number_at_dt_max']:.3g}")
    solver = info["pressure_solver"]
    if solver == "cg":
        solver += f" ({info['preconditioner']} preconditioner)"
    source = f"{info['source']} source"
    if info["source"] == "damped":
        source += f" (T = {info['density_oscillation_time_s'] * 1e3:g} ms)"
    if info["source"] != "hs_ecs":
        source += f", {info['source_weight']} weight"
    print(f"  pressure solver {solver}, tolerance {info['solver_tolerance']:g}; {source}; "
          f"gradient {info['gradient']}" + (" with the correction matrix" if info["gradient_correction"] else ""))
    for warning in info["warnings"]:
        print(f"  WARNING: {warning}")


def print_interface(i: dict) -> None:
    lo, hi = i["stroke_range_m"]
    a, b = i["level_strip_m"]
    print(f"  interface ({i['mode'].replace('_', '-')}): x_I = {i['x_m']:g} m, depth {i['depth_m']:.4g} m; exchange "
          f"every {i['exchange_interval_s']:.4g} s (the wave step; up to {i['mps_steps_per_exchange']} MPS steps); "
          f"piston {i['piston_thickness_m']:.4g} m thick, stroke +-{i['stroke_m']:g} m (face between "
          f"x = {lo:.4g} and {hi:.4g} m); MPS level measured {a - i['x_m']:.3g}-{b - i['x_m']:.3g} m landward of "
          "the face")


def print_blocks(b: dict) -> None:
    basis = "particle mass" if b["stiffness"] == "particle" else "block law, contact mass against a wall"
    solid = f"; solid to the water: {', '.join(b['solid'])}" if b["solid"] else ""
    print(f"  blocks: {b['count']} ({b['particles']} particles, d0 = {b['spacing_m']:.4g} m), "
          f"{b['supports']} support discs, {b['wall_segments']} wall segments; "
          f"mass {b['mass_min_kg_per_m']:.4g}-{b['mass_max_kg_per_m']:.4g} kg/m{solid}")
    print(f"  contacts ({basis} {b['law_mass_kg_per_m']:.4g} kg/m): k_n = {b['kn']:.4g} N/m^2, "
          f"eta_n = {b['eta_n']:.4g} N s/m^2, k_s = {b['ks']:.4g} N/m^2, eta_s = {b['eta_s']:.4g} N s/m^2")
    print(f"  dt_DEM = {b['dt_dem_s']:.3g} s ({b['substeps']} sub-steps); critical step "
          f"{b['critical_dt_s']:.3g} s ({b['critical_contact']} contacts)")


def print_waves(w: dict) -> None:
    print(f"  waves (Boussinesq): {w['cells']} cells, dx = {w['cell_size_m']:.4g} m, dt = {w['dt_s']:.4g} s, "
          f"Courant {w['courant']:.3g}, depth {w['depth_min_m']:.4g}-{w['depth_max_m']:.4g} m, "
          f"breaking {'on' if w['breaking'] else 'off'}")
    for m in w["makers"]:
        if "kh" in m:
            print(f"  wave maker {m['kind']} at x = {m['x_m']:g} m: T = {m['period_s']:.4g} s, kh = {m['kh']:.3f}, "
                  f"L = {m['wavelength_m']:.4g} m = {m['cells_per_wavelength']:.1f} cells, "
                  f"{m['steps_per_period']:.0f} steps per period; sponges {m['sponge_left_wavelengths']:.2g} L "
                  f"(left), {m['sponge_right_wavelengths']:.2g} L (right)")
        else:
            print(f"  wave maker {m['kind']} at x = {m['x_m']:g} m: H/h = {m['height_over_depth']:.3g}")
