"""``tidemmps bench`` DEM part: cost of one outer step of the blocks (``dem.substeps`` contact sub-steps).

The bench scene is a bed of 8 × 4-particle blocks (32 particles each, d0 = 1 cm, the paper's contact constants,
friction 0.6) in two layers on a floor, settling under gravity, so that every block is in contact with the floor
or the layer below and with its neighbours. Timing starts after a warm-up that compiles the kernels.
"""

from __future__ import annotations

import time

from tidemmps.scene import scene_from_dict
from tidemmps.scene.build import build_simulation

BLOCK_WIDTH, BLOCK_HEIGHT, SPACING = 0.08, 0.04, 0.01
WARMUP_STEPS = 20
LAYERS = 2


def block_bed_scene(block_count: int):
    """``block_count`` blocks (a multiple of the layer count) side by side in LAYERS layers on a floor."""
    per_layer = max(1, block_count // LAYERS)
    length = per_layer * BLOCK_WIDTH
    return scene_from_dict({
        "name": f"bench_blocks_{block_count}",
        "domain": {"x_min": 0.0, "x_max": length + 0.02, "z_min": 0.0, "z_max": 0.05 + LAYERS * BLOCK_HEIGHT},
        "time": {"stop": 10.0, "dt": 1e-3},
        "dem": {"particle_spacing": SPACING, "friction": 0.6},
        "wall": [{"kind": "polyline", "points": [[0.0, 0.0], [length + 0.02, 0.0]]}],
        "block_row": [{"name": "bed", "start": [0.01, 0.0], "end": [length + 0.01, 0.0], "width": BLOCK_WIDTH,
                       "height": BLOCK_HEIGHT, "count": per_layer, "layers": LAYERS}],
    }, "<bench>")


def bench_blocks(block_count: int, steps: int) -> dict:
    sim = build_simulation(block_bed_scene(block_count))
    for _ in range(WARMUP_STEPS):
        sim.step()
    start = time.perf_counter()
    contacts = 0
    for _ in range(steps):
        contacts = sim.step().contact_count
    wall = time.perf_counter() - start
    fields = sim.blocks.fields
    return {"blocks": fields.block_count, "block_particles": fields.particle_count,
            "substeps": sim.blocks.settings.substeps, "contacts": contacts, "steps": steps, "wall_time_s": wall,
            "ms_per_outer_step": 1e3 * wall / steps,
            "us_per_particle_substep": 1e6 * wall / (steps * sim.blocks.settings.substeps * fields.particle_count),
            "candidate_list_builds": sim.blocks.neighbor_builds}


def blocks_in_water_scene(block_count: int):
    """A still-water tank with ``block_count`` fixed 8 × 4 blocks in rows, l0 = d0 = 1 cm (coupling cost)."""
    per_row = 10 if block_count >= 10 else block_count
    rows = -(-block_count // per_row)
    width = per_row * 0.12 + 0.04
    depth = 0.06 + rows * 0.08 + 0.06
    blocks = [{"kind": "rectangle", "name": f"b{k}", "center": [0.08 + 0.12 * (k % per_row), 0.08 + 0.08 * (k // per_row)],
               "width": BLOCK_WIDTH, "height": BLOCK_HEIGHT, "fixed": True} for k in range(block_count)]
    return scene_from_dict({
        "name": f"bench_coupling_{block_count}",
        "domain": {"x_min": 0.0, "x_max": width, "z_min": 0.0, "z_max": depth + 0.05},
        "time": {"stop": 10.0, "dt": 1e-3}, "mps": {"particle_spacing": SPACING},
        "fluid": [{"kind": "box", "x_min": 0.0, "x_max": width, "z_min": 0.0, "z_max": depth}],
        "wall": [{"kind": "polyline", "points": [[0.0, depth + 0.05], [0.0, 0.0], [width, 0.0], [width, depth + 0.05]]}],
        "block": blocks,
    }, "<bench>")


def bench_coupling(block_count: int, steps: int) -> dict:
    """Time per MPS step of the whole coupled step and of its coupling parts (overlap drag + band force)."""
    sim = build_simulation(blocks_in_water_scene(block_count))
    for _ in range(WARMUP_STEPS):
        sim.step()
    coupling, fluid = sim.coupling, sim.fluid
    start = time.perf_counter()
    for _ in range(steps):
        sim.step()
    wall = time.perf_counter() - start
    dt = sim.clock.dt(sim.max_speed)
    start = time.perf_counter()
    for _ in range(steps):  # the coupling's two kernels again on the last state (still water: nothing moves)
        coupling.apply(fluid.state, fluid.neighbors, dt)
        coupling.transfer()
    coupling_wall = time.perf_counter() - start
    return {"blocks": block_count, "fluid_particles": fluid.counts()["fluid"], "particles": fluid.state.count,
            "steps": steps, "ms_per_step": 1e3 * wall / steps, "coupling_ms_per_step": 1e3 * coupling_wall / steps,
            "coupling_fraction_of_step": coupling_wall / wall}
