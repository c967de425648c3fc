"""``tidemmps run --resume RUN``: the scene and the checkpoint of an earlier run, checked against each other.

A resumed run is the same run: its scene is the run's own ``scene.resolved.toml``. ``--set`` may change only the
keys that leave the state's make-up alone (:data:`RESUMABLE_KEYS`: the stop time, the step limits, the solver
tolerance, the output and checkpoint intervals), e.g. to run a finished run further or to retry a failed one with a
smaller step.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from tidemmps.errors import SceneError
from tidemmps.scene import load_scene
from tidemmps.scene.loader import scene_from_dict
from tidemmps.simulation import checkpoint as checkpoints
from tidemmps.version import __version__

# Not output.interval: the frame schedule counts in units of its interval, so another one would leave a gap or a
# burst of frames at the resume.
RESUMABLE_KEYS = ("time.stop", "time.dt", "time.courant", "time.wall_time_limit", "mps.solver_tolerance",
                  "mps.solver_max_iterations", "output.checkpoint_interval", "output.checkpoint_wall_interval")


def _key(override: str) -> str:
    return override.split("=", 1)[0].strip()


def _without_resumable(dump: dict) -> dict:
    out = {table: (dict(values) if isinstance(values, dict) else values) for table, values in dump.items()}
    for key in RESUMABLE_KEYS:
        table, name = key.split(".")
        if isinstance(out.get(table), dict):
            out[table].pop(name, None)
    return out


def load_resume(run_dir: Path, overrides, threads: int, precision: str) -> tuple[object, dict]:
    """(scene, checkpoint payload) of the run in ``run_dir``; every mismatch is a ``SceneError`` (exit 2)."""
    run_dir = Path(run_dir)
    path, scene_file = run_dir / checkpoints.CHECKPOINT_FILE, run_dir / "scene.resolved.toml"
    if not path.is_file():
        raise SceneError(str(run_dir), "--resume", f"no {checkpoints.CHECKPOINT_FILE} here: a run writes one when "
                         "interrupted, or every output.checkpoint_interval seconds")
    for override in overrides:
        if _key(override) not in RESUMABLE_KEYS:
            raise SceneError("command line", _key(override), "cannot change when resuming (only "
                             f"{', '.join(RESUMABLE_KEYS)}); start a new run instead")
    try:
        payload = checkpoints.read(path)
    except Exception as exc:  # a truncated or foreign file, or one whose classes this version no longer has
        raise SceneError(str(path), "--resume", f"unreadable checkpoint ({type(exc).__name__}: {exc}); a "
                         "checkpoint is read by the tidemmps version that wrote it") from None
    if payload["package_version"] != __version__:
        raise SceneError(str(path), "--resume", f"written by tidemmps {payload['package_version']}, this is "
                         f"{__version__}, whose steps or records differ (CHANGELOG.md): resume with that version, "
                         "or run the scene again")
    if payload["precision"] != precision:
        raise SceneError(str(path), "--precision", f"the run is {payload['precision']}: resume with --precision "
                         f"{payload['precision']}")
    scene = load_scene(scene_file, list(overrides))
    saved = scene_from_dict(tomllib.loads(payload["scene_text"]), str(path))
    if _without_resumable(saved.model_dump(mode="json")) != _without_resumable(scene.model_dump(mode="json")):
        raise SceneError(str(scene_file), "--resume", "differs from the scene of the checkpoint (edited since?); "
                         "start a new run instead")
    if scene.time.stop < payload["time"]:
        raise SceneError("command line", "time.stop", f"{scene.time.stop:g} s is before the checkpoint's "
                         f"t = {payload['time']:.6g} s")
    if threads != payload["threads"]:
        print(f"warning: the run used --threads {payload['threads']}; with --threads {threads} the rest of the run "
              "is not bit-identical to an uninterrupted one (parallel sums add in another order)", flush=True)
    return scene, payload
