"""``tidemmps calibrate SCENE``: the still-water buoyancy of the scene's blocks in both coupling modes, and the α_b
that would restore it (physics.md §7.1, "what the paper did").

Every block is held fixed, the scene runs for ``duration`` seconds (water only moves as it settles), and the band
pressure forces of the second half are averaged. The reference is ρ g A_sub, A_sub the block outline below the
local water level. α_b = ρ g A_sub / F_z is the factor that would make the mode's still-water buoyancy right.
Give it a still-water scene (for example ``scenes/block_in_still_water.toml``): in a scene whose water moves,
the forces are not buoyancy alone.
"""

from __future__ import annotations

import numpy as np

from tidemmps import runtime
from tidemmps.errors import SceneError
from tidemmps.scene import scene_from_dict
from tidemmps.scene.build import build_simulation, has_blocks, has_fluid


def fixed_blocks(scene):
    """The scene with every block and block row held fixed."""
    data = scene.model_dump(mode="python", exclude_none=True)
    for entry in data.get("block", []) + data.get("block_row", []):
        entry["fixed"] = True
    fixed = scene_from_dict(data, scene.source_path)
    fixed.name = scene.name
    return fixed


def calibrate(scene, duration: float, threads: int = 0) -> list[dict]:
    if not (has_fluid(scene) and has_blocks(scene)):
        raise SceneError(scene.source_path, "block", "calibrate needs a scene with water and blocks")
    runtime.init("cpu", "f64", threads)
    simulation = build_simulation(fixed_blocks(scene))
    coupling = simulation.coupling
    paper, consistent = [], []
    while simulation.time < duration - 1e-12:
        simulation.step()
        if simulation.time >= 0.5 * duration:
            forces = coupling.band_forces()
            paper.append(forces["paper"][:, 1])
            consistent.append(forces["consistent"][:, 1])
    reference = simulation.snapshot().blocks.buoyancy_reference
    paper_z, consistent_z = np.mean(paper, axis=0), np.mean(consistent, axis=0)
    rows = []
    for k, shape in enumerate(simulation.blocks.shapes):
        ref = float(reference[k])
        rows.append({"block": shape.name, "buoyancy_reference_N_per_m": ref,
                     "paper_Fz_N_per_m": float(paper_z[k]), "paper_ratio": float(paper_z[k]) / ref if ref else np.nan,
                     "paper_alpha_b": ref / float(paper_z[k]) if paper_z[k] else np.nan,
                     "consistent_Fz_N_per_m": float(consistent_z[k]),
                     "consistent_ratio": float(consistent_z[k]) / ref if ref else np.nan,
                     "consistent_alpha_b": ref / float(consistent_z[k]) if consistent_z[k] else np.nan,
                     "samples": len(paper)})
    return rows
