"""The full state of a running simulation, captured and restored, and written atomically beside a run.

What a checkpoint holds is found by walking the simulation's object graph, not listed by hand, so that a stage
added later is checkpointed without more code:

- every Taichi field (and ndarray) reachable from the simulation, as a NumPy copy: particles with every field
  the next step reads, the pressure solve's warm start, the DEM contact histories, the Boussinesq grid, …;
- every plain Python value held by the package's own objects (the clock, counters, histories, probe and event
  state, a wave maker's phases): numbers, strings, NumPy arrays, frozen dataclasses and containers of them.

Walked: the ``Simulation`` and, recursively, the attributes of objects of this package (and the items of lists,
tuples and dicts that hold such objects or fields). Not walked: recorders (they resume their own files, see
``Recorder.mark``), console progress and the checkpoint writer itself (classes with ``checkpoint_skip = True``),
functions, kernels, modules and other libraries' objects. An object reached twice is stored once, at its first
path; the walk is deterministic, so a simulation built from the same scene has the same paths.

``restore`` needs a simulation built from the same resolved scene by the same code: the file stores the scene
text and the package version and refuses a mismatch. Checkpoints are pickles of NumPy arrays and plain values:
load only files your own runs wrote.
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import pickle
from pathlib import Path

import numpy as np

CHECKPOINT_FILE = "checkpoint.pkl"
FORMAT = "tidemmps-checkpoint/1"
_PACKAGE = "tidemmps."


def _is_field(obj) -> bool:
    from taichi.lang._ndarray import Ndarray
    from taichi.lang.field import Field

    return isinstance(obj, (Field, Ndarray))


def _walkable(obj) -> bool:
    """An object of this package whose attributes hold state (not a frozen dataclass: those are values)."""
    cls = type(obj)
    if not cls.__module__.startswith(_PACKAGE) or getattr(cls, "checkpoint_skip", False):
        return False
    if dataclasses.is_dataclass(obj) and cls.__dataclass_params__.frozen:
        return False
    return hasattr(obj, "__dict__")


def _plain(obj) -> bool:
    """A value stored as it is: numbers, strings, NumPy arrays and generators, frozen dataclasses, containers."""
    if obj is None or isinstance(obj, (bool, int, float, complex, str, bytes, np.generic, np.ndarray,
                                       np.random.Generator)):
        return True
    if isinstance(obj, (list, tuple, set, frozenset)):
        return all(_plain(item) for item in obj)
    if isinstance(obj, dict):
        return all(_plain(k) and _plain(v) for k, v in obj.items())
    cls = type(obj)
    if dataclasses.is_dataclass(obj) and cls.__dataclass_params__.frozen:
        return all(_plain(getattr(obj, f.name)) for f in dataclasses.fields(obj))
    return False


def _children(obj):
    """(key, child) of a walked object or container: attributes, list/tuple indexes or dict keys."""
    if isinstance(obj, dict):
        return list(obj.items())
    if isinstance(obj, (list, tuple)):
        return list(enumerate(obj))
    return list(vars(obj).items())


def capture(root, fields: bool = True) -> dict[tuple, object]:
    """Path → value for every field and plain value reachable from ``root`` (see the module docstring);
    ``fields=False``: the plain values only (no device copies)."""
    state: dict[tuple, object] = {}
    seen: set[int] = set()

    def walk(obj, path: tuple) -> None:
        for key, child in _children(obj):
            here = (*path, key)
            if _is_field(child):
                if id(child) not in seen:
                    seen.add(id(child))
                    if fields:
                        state[here] = ("field", child.to_numpy())
            elif _walkable(child) or (isinstance(child, (list, tuple, dict)) and not _plain(child)):
                if id(child) not in seen:
                    seen.add(id(child))
                    walk(child, here)
            elif _plain(child) and not isinstance(obj, tuple):
                state[here] = ("value", pickle.loads(pickle.dumps(child, protocol=5)))

    walk(root, ())
    return state


def _keyed_callbacks(sim) -> dict[str, tuple]:
    """The simulation's (schedule, callback) pairs keyed by the callback's class and its rank among that class,
    leaving out those that are not checkpointed (progress, the checkpoint writer): a run resumed with or without a
    progress bar finds the same keys."""
    keyed: dict[str, tuple] = {}
    counts: dict[str, int] = {}
    for schedule, callback in sim.callbacks:
        if getattr(type(callback), "checkpoint_skip", False):
            continue
        name = type(callback).__name__
        keyed[f"{name}#{counts.get(name, 0)}"] = (schedule, callback)
        counts[name] = counts.get(name, 0) + 1
    return keyed


@contextlib.contextmanager
def _callbacks_keyed(sim):
    """``sim.callbacks`` as ``_keyed_callbacks`` while the block walks it, then the list again."""
    callbacks, sim.callbacks = sim.callbacks, _keyed_callbacks(sim)
    try:
        yield callbacks
    finally:
        sim.callbacks = callbacks


def capture_simulation(sim, fields: bool = True) -> dict[tuple, object]:
    """``capture`` of a ``Simulation``, its callbacks keyed as in ``_keyed_callbacks``."""
    with _callbacks_keyed(sim):
        return capture(sim, fields)


def settings_changed(built: dict[tuple, object], original: dict[tuple, object]) -> set[tuple]:
    """The plain values that a simulation just built holds differently from the original run's just-built one
    (``capture_simulation(sim, fields=False)`` of each, before any step): what the settings changed on resume (a
    step, a tolerance, a stop time copied into the objects that use it). ``restore_simulation`` leaves these as
    built."""
    return {path for path, value in built.items()
            if path in original and pickle.dumps(value, protocol=5) != pickle.dumps(original[path], protocol=5)}


def restore_simulation(sim, state: dict[tuple, object], keep: set[tuple] = frozenset()) -> None:
    """``restore`` into a ``Simulation`` built from the same scene (callbacks keyed as in ``capture_simulation``);
    the callbacks that are not checkpointed start afresh (``start(sim)``, without running), and no stop request
    carries over. ``keep``: plain values left as built (``settings_changed``)."""
    with _callbacks_keyed(sim) as callbacks:
        restore(sim, {path: value for path, value in state.items() if path not in keep})
    sim.stop_reason = None  # what stopped the earlier run (an interrupt, a wall-time limit) does not carry over
    for schedule, callback in callbacks:
        if getattr(type(callback), "checkpoint_skip", False):
            if hasattr(callback, "start"):
                callback.start(sim)
            schedule.start(sim)  # its clock starts now (a wall-time interval); whether it fires now is not asked


def restore(root, state: dict[tuple, object]) -> None:
    """Put ``state`` (from ``capture`` of a simulation of the same scene) into ``root``; a path that does not exist
    or a field of another shape is a ``CheckpointError``."""
    for path, (kind, value) in state.items():
        parent = root
        for key in path[:-1]:
            parent = _child(parent, key, path)
        key = path[-1]
        if kind == "field":
            field = _child(parent, key, path)
            if not _is_field(field):
                raise CheckpointError(f"{_name(path)} is not a field in this simulation")
            try:
                field.from_numpy(value)
            except (ValueError, AssertionError, TypeError, RuntimeError) as exc:
                raise CheckpointError(f"{_name(path)}: {exc or type(exc).__name__} (another scene or version?)") \
                    from None
        elif isinstance(parent, (dict, list)):
            parent[key] = value
        else:
            setattr(parent, key, value)


def _child(parent, key, path):
    try:
        return parent[key] if isinstance(parent, (list, tuple, dict)) else getattr(parent, key)
    except (KeyError, IndexError, AttributeError):
        raise CheckpointError(f"{_name(path)}: no such part in this simulation (another scene or version?)") from None


def _name(path: tuple) -> str:
    return ".".join(str(p) for p in path)


class CheckpointError(Exception):
    """A checkpoint that does not fit this simulation."""


def write_atomically(path: Path, payload: dict) -> None:
    """Pickle ``payload`` to ``path``: written to a temporary file beside it, fsynced, then renamed over it, so
    that ``path`` is always either the previous checkpoint or the new one, whole."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        with open(tmp, "wb") as f:
            pickle.dump(payload, f, protocol=5)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)  # a full disk leaves the previous checkpoint, whole, and nothing half-written
        raise
    try:  # the rename itself is durable once the folder is synced
        fd = os.open(path.parent, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
    except OSError:
        pass


def read(path: Path) -> dict:
    with open(path, "rb") as f:
        payload = pickle.load(f)
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        raise CheckpointError(f"{path} is not a tidemmps checkpoint ({FORMAT})")
    return payload
