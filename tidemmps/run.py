"""A recorded run: output folder, resolved scene, recorders, the time loop, and ``run.json``.

Whatever happens, every file the run opened is closed and readable, and ``run.json`` states how it ended.
"""

from __future__ import annotations

import datetime as dt
import json
import platform
import subprocess
from pathlib import Path

import numpy as np

from tidemmps import __version__, runtime
from tidemmps.errors import SimulationError
from tidemmps.geometry.blocks import scene_support_points, wall_segments
from tidemmps.recorders import RecorderSet, open_recorders
from tidemmps.recorders.base import BlockSpec, ProbeSpec, RunInfo, WaveGridSpec
from tidemmps.scene import resolved_toml, write_resolved
from tidemmps.scene.build import build_particle_set, build_simulation, pressure_color_max

RECORDINGS = Path("recordings")


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def versions() -> dict[str, str]:
    import h5py
    import scipy
    import taichi

    try:
        import rerun
        rerun_version = rerun.__version__
    except ImportError:  # pragma: no cover
        rerun_version = "missing"
    return {"tidemmps": __version__, "git_commit": git_commit(), "python": platform.python_version(),
            "taichi": ".".join(map(str, taichi.__version__)), "numpy": np.__version__, "scipy": scipy.__version__,
            "h5py": h5py.__version__, "rerun_sdk": rerun_version}


def default_out_dir(scene_name: str) -> Path:
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    path = RECORDINGS / f"{scene_name}-{stamp}"
    k = 1
    while path.exists():
        path = RECORDINGS / f"{scene_name}-{stamp}-{k}"
        k += 1
    return path


def block_specs(simulation) -> tuple[BlockSpec, ...]:
    if simulation.blocks is None:
        return ()
    return tuple(BlockSpec(s.name, s.outline, s.offsets, s.mass, s.inertia, s.density, s.fixed)
                 for s in simulation.blocks.shapes)


def contact_force_scale(scene, blocks: tuple[BlockSpec, ...]) -> float:
    """Arrow length per force [m per N/m]: the scene's, or a force equal to the heaviest block's weight drawn as
    long as that block's longest side."""
    if scene.output.contact_force_scale > 0.0 or not blocks:
        return scene.output.contact_force_scale
    heaviest = max(blocks, key=lambda b: b.mass)
    size = float(np.ptp(heaviest.outline, axis=0).max())
    return size / max(heaviest.mass * scene.physics.gravity, 1e-12)


# Automatic vertical exaggeration of the wave drawing: the deepest water spans this fraction of the grid length.
WAVE_DRAWING_DEPTH_FRACTION = 0.2


def wave_grid_spec(scene, simulation) -> WaveGridSpec | None:
    waves = simulation.waves
    if waves is None:
        return None
    grid = waves.grid
    h_max = float(grid.depth.max())
    exaggeration = scene.output.wave_exaggeration or WAVE_DRAWING_DEPTH_FRACTION * (grid.x_max - grid.x_min) / h_max
    gauges = tuple((p.name, p.x) for p in scene.probe if p.kind == "water_level")
    return WaveGridSpec(grid.x, grid.x_faces, grid.depth, waves.settings.still_water_level, grid.cell_size, waves.dt,
                        waves.settings.beta, exaggeration, gauges)


def run_info(scene, particles, simulation) -> RunInfo:
    d = scene.domain
    blocks = block_specs(simulation)
    dem = simulation.blocks
    return RunInfo(
        app_id="tidemmps", run_name=scene.name or "scene", scene_text=resolved_toml(scene),
        package_version=__version__, git_commit=git_commit(), particle_kind=particles.kind.astype(np.int8),
        initial_position=particles.position, particle_spacing=scene.mps.particle_spacing,
        domain=(d.x_min, d.x_max, d.z_min, d.z_max), pressure_color_max=pressure_color_max(scene, particles),
        probes=tuple(ProbeSpec(p.name, p.kind, p.units, p.components, p.component_units)
                     for p in simulation.probes),
        store_particles=scene.output.particles, blocks=blocks,
        block_spacing=dem.settings.particle_spacing if dem else 0.0,
        support_position=scene_support_points(scene) if dem else None,
        wall_segments=wall_segments(scene) if dem else None,
        contact_force_scale=contact_force_scale(scene, blocks), block_particles=scene.output.block_particles,
        contact_arrows=scene.output.contact_arrows,
        mound_polygons=tuple(np.asarray(m.points, float) for m in scene.mound),
        coupled=simulation.coupling is not None, alpha_b=scene.coupling.effective_alpha_b,
        waves=wave_grid_spec(scene, simulation))


def run_scene(scene, out_dir: Path | None = None, *, live: bool = False, progress: bool = True,
              arch: str = "cpu", precision: str = "f64", threads: int = 0) -> dict:
    """Run ``scene`` into ``out_dir`` and return the summary written to ``run.json``.

    A ``SimulationError`` ends the run with status "failed: …" (files closed, summary written) and is re-raised.
    """
    out_dir = Path(out_dir) if out_dir is not None else default_out_dir(scene.name or "scene")
    out_dir.mkdir(parents=True, exist_ok=True)
    write_resolved(scene, out_dir / "scene.resolved.toml")
    config = runtime.init(arch, precision, threads)
    particles = build_particle_set(scene)
    simulation = build_simulation(scene, particles)
    recorders = RecorderSet(open_recorders(out_dir, run_info(scene, particles, simulation),
                                           rerun=scene.output.rerun, hdf5=scene.output.hdf5, live=live,
                                           progress=progress, stop_time=scene.time.stop))
    status, error = "completed", None
    try:
        simulation.run(recorders)
    except SimulationError as exc:
        status, error = f"failed: {exc}", exc
    except KeyboardInterrupt as exc:
        status, error = "interrupted", exc
    finally:
        recorders.close(status)
        summary = {
            "status": status, "scene": scene.name, "out_dir": str(out_dir),
            "sim_time_s": simulation.time, **simulation.statistics.summary(),
            "particle_counts": simulation.counts(),
            "particle_steps_per_s": (simulation.statistics.steps * particles.count
                                     / max(simulation.statistics.wall_time, 1e-9)),
            "neighbor_builds": simulation.fluid.neighbor_builds if simulation.fluid else 0,
            "block_neighbor_builds": simulation.blocks.neighbor_builds if simulation.blocks else 0,
            "arch": config.arch, "precision": config.precision, "versions": versions(),
        }
        (out_dir / "run.json").write_text(json.dumps(summary, indent=2) + "\n")
    if error is not None:
        raise error
    return summary
