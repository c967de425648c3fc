"""Recorders: one interface (:class:`~tidemmps.contract.recorder.Recorder`), several sinks.

- :class:`HDF5Recorder` -> ``run.h5``, the data of record (layout in ``docs/output.md``); :class:`RunFile` reads it
- :class:`RerunRecorder` -> ``run.rrd``, for looking at a run (optionally live in a viewer)
- :class:`MemoryRecorder` -> Python lists, for tests
- :class:`RecorderSet` -> several of them as one

``HDF5Recorder``, ``RunFile`` and ``RerunRecorder`` are imported on first use, so that importing the package does
not load h5py or rerun (about 0.5 s together) for commands that write nothing.
"""

from __future__ import annotations

from pathlib import Path

from tidemmps.contract.recorder import Recorder
from tidemmps.recorders.colors import map_scalar_to_rgb
from tidemmps.recorders.fanout import RecorderSet
from tidemmps.recorders.memory import MemoryRecorder

__all__ = ["Recorder", "RecorderSet", "HDF5Recorder", "RunFile", "RerunRecorder", "MemoryRecorder",
           "map_scalar_to_rgb", "open_recorders", "HDF5_FILE_NAME", "RERUN_FILE_NAME"]

HDF5_FILE_NAME = "run.h5"
RERUN_FILE_NAME = "run.rrd"


def __getattr__(name: str):
    if name == "HDF5Recorder":
        from tidemmps.recorders.hdf5 import HDF5Recorder

        return HDF5Recorder
    if name == "RunFile":
        from tidemmps.recorders.hdf5_reader import RunFile

        return RunFile
    if name == "RerunRecorder":
        from tidemmps.recorders.rerun import RerunRecorder

        return RerunRecorder
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def open_recorders(out_dir: str | Path, info, *, rerun: bool = True, hdf5: bool = True, live: bool = False,
                   port: int | None = None, resume: list | None = None) -> RecorderSet:
    """The usual recorders of a run writing into ``out_dir``, opened, as one :class:`RecorderSet`; with ``resume``
    (the marks of a checkpoint) reopened to append from there instead.

    Writes ``out_dir/run.h5`` and ``out_dir/run.rrd`` as asked; ``live`` streams the rerun recording to a viewer
    on 127.0.0.1:``port`` (default 9876) when one listens. If one recorder fails to open, those already opened are
    closed and the error propagates.
    """
    out_dir = Path(out_dir)
    recorders: list[Recorder] = []
    if hdf5:
        from tidemmps.recorders.hdf5 import HDF5Recorder

        recorders.append(HDF5Recorder(out_dir / HDF5_FILE_NAME))
    if rerun:
        from tidemmps.recorders.rerun import DEFAULT_PORT, RerunRecorder

        recorders.append(RerunRecorder(out_dir / RERUN_FILE_NAME, live=live,
                                       port=DEFAULT_PORT if port is None else port))
    recorder_set = RecorderSet(recorders)
    if resume is None:
        recorder_set.open(info)
    else:
        recorder_set.resume(info, resume)
    return recorder_set
