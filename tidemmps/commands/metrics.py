"""Named metrics of a run folder (what ``tidemmps run`` wrote): the numbers a sweep charts against each other.

A metric is a function of the run folder that returns one float (NaN where the run does not hold what it needs,
e.g. a stopped run). ``METRICS`` maps each name to its :class:`Metric`; ``tidemmps sweep --metric NAME`` takes
these names. The still-tank metrics read the probes of ``scenes/hydrostatic_tank.toml`` (``p_bottom``, ``p_mid``,
``level``) and compare with ρ g d, d measured from the centres of the top particle row (half a spacing below the
fill height, the Dirichlet line p = 0 of the model; tests/physics/test_hydrostatic.py) after ``SETTLE`` s. The
dam-break metrics are those of ``tidemmps validate`` (Martin & Moyce 1952, n² = 2), the wall-pressure ones its
MARIN comparison (Buchner 2002, sensor P1).
"""

from __future__ import annotations

import functools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tidemmps.errors import SceneError
from tidemmps.recorders.hdf5_reader import RunFile
from tidemmps.scene import load_scene

SETTLE = 0.5  # [s] of the still tank discarded: the column compresses under gravity and rings


@dataclass(frozen=True)
class Metric:
    name: str
    unit: str
    description: str
    function: Callable[[Path], float]


def _summary(run_dir: Path) -> dict:
    return json.loads((run_dir / "run.json").read_text())


def _from_summary(key: str) -> Callable[[Path], float]:
    def metric(run_dir: Path) -> float:
        value = _summary(run_dir).get(key)
        return float(value) if value is not None else math.nan
    return metric


def _scene(run_dir: Path):
    return load_scene(run_dir / "scene.resolved.toml")


def _settled_probe(run_dir: Path, name: str) -> np.ndarray:
    with RunFile(run_dir) as run:
        t, v = run.probe(name)
    return v[t >= SETTLE, 0]


def _still_pressure(run_dir: Path, name: str) -> tuple[np.ndarray, float]:
    """(p after settling, ρ g d at the probe)."""
    scene = _scene(run_dir)
    probe = next((p for p in scene.probe if p.name == name), None)
    if probe is None:
        raise SceneError(str(run_dir / "scene.resolved.toml"), "probe", f"no probe named {name!r} (the still-tank "
                         "metrics read the probes of scenes/hydrostatic_tank.toml)")
    surface = scene.fluid[0].z_max - 0.5 * scene.mps.particle_spacing
    return _settled_probe(run_dir, name), scene.physics.density * scene.physics.gravity * (surface - probe.z)


def still_pressure_bottom(run_dir: Path) -> float:
    p, expected = _still_pressure(run_dir, "p_bottom")
    return float(p.mean() / expected)


def still_pressure_mid(run_dir: Path) -> float:
    p, expected = _still_pressure(run_dir, "p_mid")
    return float(p.mean() / expected)


def still_pressure_noise(run_dir: Path) -> float:
    p, expected = _still_pressure(run_dir, "p_bottom")
    return float(p.std() / expected)


def still_level(run_dir: Path) -> float:
    scene = _scene(run_dir)
    level = _settled_probe(run_dir, "level")
    return float((level.mean() - scene.fluid[0].z_max) / scene.mps.particle_spacing)


def _once_per_run(function: Callable[[Path], dict]) -> Callable[[Path], dict]:
    """``function`` of a run folder, computed once per version of its run.h5 (several metrics read one result)."""
    @functools.lru_cache(maxsize=8)
    def cached(run_dir: str, _h5_mtime: int) -> dict:
        return function(Path(run_dir))

    return lambda run_dir: cached(str(run_dir), (Path(run_dir) / "run.h5").stat().st_mtime_ns)


@_once_per_run
def _dam_break(run_dir: Path) -> dict:
    """``tidemmps validate`` of a run folder (both dam-break metrics read it)."""
    from tidemmps.commands.validate import validate_run

    return validate_run(run_dir, run_dir / "validation")


def dam_break_front_error(run_dir: Path) -> float:
    return float(_dam_break(run_dir)["shifted"]["front_max_error"])


def dam_break_height_error(run_dir: Path) -> float:
    return float(_dam_break(run_dir)["unshifted"]["height_max_error"])


def still_buoyancy_error(run_dir: Path) -> float:
    """Blocks in still water: the largest |α_b ⟨F_z⟩ / ⟨ρ g A_sub⟩ − 1| over the fixed blocks, means after
    ``SETTLE`` (the band pressure force against the buoyancy of the outline below the water; docs/physics.md §7.1)."""
    with RunFile(run_dir) as run:
        if not run.has("blocks"):
            return math.nan
        keep = run.block_time() >= SETTLE
        alpha_b = float(run.block_attribute("", "alpha_b"))
        errors = []
        for name in run.block_names:
            if not bool(run.block_attribute(name, "fixed")) or not run.has(f"blocks/{name}/pressure_force"):
                continue
            force = alpha_b * run.block(name, "pressure_force")[keep, 1].mean()
            reference = run.block(name, "buoyancy_reference")[keep].mean()
            if reference > 0:
                errors.append(abs(force / reference - 1.0))
    return float(max(errors)) if errors else math.nan


@_once_per_run
def _wall_pressure(run_dir: Path) -> dict:
    """The MARIN comparison of ``tidemmps validate`` (its features only, nothing written)."""
    from tidemmps.commands.validate_pressure import compare

    return compare(run_dir, _scene(run_dir))[2]


def _marin(key: str) -> Callable[[Path], float]:
    def metric(run_dir: Path) -> float:
        return abs(float(_wall_pressure(run_dir)[key]))
    return metric


METRICS = {m.name: m for m in (
    Metric("wall_time_s", "s", "wall time of the run (run.json)", _from_summary("wall_time_s")),
    Metric("particle_steps_per_s", "1/s", "particles times steps per second of wall time (run.json)",
           _from_summary("particle_steps_per_s")),
    Metric("ppe_iterations_mean", "-", "mean pressure-solver iterations per step (run.json)",
           _from_summary("ppe_iterations_mean")),
    Metric("still_pressure_bottom", "-", "still tank: mean bottom pressure / rho g d after settling",
           still_pressure_bottom),
    Metric("still_pressure_mid", "-", "still tank: mean mid-depth pressure / rho g d after settling",
           still_pressure_mid),
    Metric("still_pressure_noise", "-", "still tank: temporal standard deviation of the bottom pressure / rho g d",
           still_pressure_noise),
    Metric("still_level", "l0", "still tank: mean level after settling less the fill height, in l0",
           still_level),
    Metric("dam_break_front_error", "-", "dam break: largest relative front error at the release shift that "
           "tidemmps validate reports", dam_break_front_error),
    Metric("dam_break_height_error", "-", "dam break: largest relative column-height error, unshifted",
           dam_break_height_error),
    Metric("still_buoyancy_error", "-", "blocks in still water: largest |alpha_b F_z / (rho g A_sub) - 1| over the "
           "fixed blocks after settling", still_buoyancy_error),
    Metric("wall_pressure_impact_error", "t*", "MARIN dam break: |impact time at P1 - measured| (tidemmps validate)",
           _marin("impact_dt")),
    Metric("wall_pressure_plateau_error", "-", "MARIN dam break: |relative error of the P1 plateau, 3.3 < t* < 4.6|",
           _marin("plateau_error")),
    Metric("wall_pressure_secondary_error", "t*", "MARIN dam break: |time of the secondary peak at P1 - measured|",
           _marin("secondary_dt")),
)}


def measure(run_dir: Path, names: list[str]) -> dict[str, float]:
    """The named metrics of a run folder; NaN for one whose records are missing or unfit."""
    values = {}
    for name in names:
        try:
            values[name] = METRICS[name].function(Path(run_dir))
        except (OSError, KeyError, ValueError, StopIteration, SceneError):
            values[name] = math.nan
    return values
