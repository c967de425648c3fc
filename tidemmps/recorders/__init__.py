"""Recorders: one interface (:class:`Recorder`), several sinks.

- :class:`HDF5Recorder` -> ``run.h5``, the data of record (layout in ``docs/output.md``)
- :class:`RerunRecorder` -> ``run.rrd``, for looking at a run (optionally live in a viewer)
- :class:`MemoryRecorder` -> Python lists, for tests
- :class:`ProgressRecorder` -> the console

``HDF5Recorder`` and ``RerunRecorder`` are imported on first use, so that importing the package does not load
h5py or rerun (about 0.5 s together) for commands that write nothing.
"""

from __future__ import annotations

from pathlib import Path

from .base import (
    DUMMY,
    FLUID,
    PARTICLE_KIND_LEGEND,
    PROBE_KINDS,
    WALL,
    ProbeSpec,
    Recorder,
    RecorderSet,
    RunInfo,
    Snapshot,
    StepStats,
)
from .colors import map_scalar_to_rgb
from .memory import MemoryRecorder
from .progress import ProgressRecorder

__all__ = [
    "FLUID",
    "WALL",
    "DUMMY",
    "PARTICLE_KIND_LEGEND",
    "PROBE_KINDS",
    "ProbeSpec",
    "RunInfo",
    "StepStats",
    "Snapshot",
    "Recorder",
    "RecorderSet",
    "HDF5Recorder",
    "RerunRecorder",
    "MemoryRecorder",
    "ProgressRecorder",
    "map_scalar_to_rgb",
    "open_recorders",
    "HDF5_FILE_NAME",
    "RERUN_FILE_NAME",
]

HDF5_FILE_NAME = "run.h5"
RERUN_FILE_NAME = "run.rrd"


def __getattr__(name: str):
    if name == "HDF5Recorder":
        from .hdf5 import HDF5Recorder

        return HDF5Recorder
    if name == "RerunRecorder":
        from .rerun import RerunRecorder

        return RerunRecorder
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def open_recorders(out_dir: str | Path, info: RunInfo, *, rerun: bool = True, hdf5: bool = True,
                   live: bool = False, port: int | None = None, progress: bool = True,
                   stop_time: float | None = None) -> list[Recorder]:
    """Create and open the usual recorders of a run writing into ``out_dir``.

    Writes ``out_dir/run.h5`` and ``out_dir/run.rrd`` as asked; ``live`` streams the rerun recording to a viewer
    on 127.0.0.1:``port`` (default 9876) when one listens; ``progress`` (needs ``stop_time`` [s]) reports on
    stderr. If one recorder fails to open, those already opened are closed and the error propagates.
    Wrap the result in :class:`RecorderSet` to fan calls out and close them all.
    """
    if progress and stop_time is None:
        raise ValueError("open_recorders: progress=True needs stop_time [s]")
    out_dir = Path(out_dir)
    recorders: list[Recorder] = []
    if hdf5:
        from .hdf5 import HDF5Recorder

        recorders.append(HDF5Recorder(out_dir / HDF5_FILE_NAME))
    if rerun:
        from .rerun import DEFAULT_PORT, RerunRecorder

        recorders.append(RerunRecorder(out_dir / RERUN_FILE_NAME, live=live,
                                       port=DEFAULT_PORT if port is None else port))
    if progress:
        recorders.append(ProgressRecorder(stop_time))
    RecorderSet(recorders).open(info)
    return recorders
