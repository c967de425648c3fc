"""``tidemmps calibrate SCENE``: the still-water buoyancy of the scene's blocks in both coupling modes, and the α_b
that would restore it (docs/physics.md §7.1, "what the paper did").

Every block is held fixed, the scene runs for ``duration`` seconds (water only moves as it settles), and the band
pressure forces of the second half are averaged. The reference is ρ g A_sub, A_sub the block outline below the
local water level. α_b = ρ g A_sub / F_z is the factor that would make the mode's still-water buoyancy right.
Give it a still-water scene (for example ``scenes/block_in_still_water.toml``): in a scene whose water moves,
the forces are not buoyancy alone.
"""

from __future__ import annotations

import json

import numpy as np

from tidemmps import runtime
from tidemmps.errors import SceneError
from tidemmps.scene import load_scene, scene_path
from tidemmps.scene.build import build_simulation
from tidemmps.scene.geometry import has_blocks, has_fluid
from tidemmps.scene.variants import with_fixed_blocks


def calibrate(scene, duration: float, threads: int = 0) -> list[dict]:
    if not (has_fluid(scene) and has_blocks(scene)):
        raise SceneError(scene.source_path, "block", "calibrate needs a scene with water and blocks")
    runtime.init("cpu", "f64", threads)
    simulation = build_simulation(with_fixed_blocks(scene))
    coupling = simulation.stage("fluid_blocks")
    paper, consistent = [], []
    while simulation.time < duration - 1e-12:
        simulation.step()
        if simulation.time >= 0.5 * duration:
            forces = coupling.band_forces()
            paper.append(forces["paper"][:, 1])
            consistent.append(forces["consistent"][:, 1])
    reference = simulation.snapshot().loads.buoyancy_reference
    paper_z, consistent_z = np.mean(paper, axis=0), np.mean(consistent, axis=0)
    rows = []
    for k, shape in enumerate(simulation.stage("blocks").shapes):
        ref = float(reference[k])
        rows.append({"block": shape.name, "buoyancy_reference_N_per_m": ref,
                     "paper_Fz_N_per_m": float(paper_z[k]), "paper_ratio": float(paper_z[k]) / ref if ref else np.nan,
                     "paper_alpha_b": ref / float(paper_z[k]) if paper_z[k] else np.nan,
                     "consistent_Fz_N_per_m": float(consistent_z[k]),
                     "consistent_ratio": float(consistent_z[k]) / ref if ref else np.nan,
                     "consistent_alpha_b": ref / float(consistent_z[k]) if consistent_z[k] else np.nan,
                     "samples": len(paper)})
    return rows


def command(args) -> int:
    scene = load_scene(scene_path(args.scene), args.overrides)
    if not args.time > 0:
        raise SceneError("--time", "", f"must be > 0 (got {args.time:g})")
    rows = calibrate(scene, args.time, args.threads)
    print(f"still-water buoyancy of {scene.name}, blocks held fixed, mean of t = {args.time / 2:g}-{args.time:g} s")
    print(f"{'block':<16} {'rho g V [N/m]':>14} {'paper Fz':>10} {'ratio':>7} {'alpha_b':>8} "
          f"{'consistent Fz':>14} {'ratio':>7} {'alpha_b':>8}")
    for r in rows:
        print(f"{r['block']:<16} {r['buoyancy_reference_N_per_m']:>14.4g} {r['paper_Fz_N_per_m']:>10.4g} "
              f"{r['paper_ratio']:>7.4f} {r['paper_alpha_b']:>8.4f} {r['consistent_Fz_N_per_m']:>14.4g} "
              f"{r['consistent_ratio']:>7.4f} {r['consistent_alpha_b']:>8.4f}")
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(rows, indent=2) + "\n")
        print(f"wrote {args.out}")
    return 0
