"""The interface every output sink implements (HDF5, rerun, in memory).

A run talks to its recorders in four calls: ``open(RunInfo)`` once before the first step, ``record_steps`` with
the statistics of a block of steps, ``record_frame(Snapshot)`` at every output time, and ``close(status)`` once at
the end, whether the run completed or failed. A checkpoint asks each recorder for its ``mark()`` (where its output
stands); a resumed run calls ``resume(RunInfo, mark)`` instead of ``open``, and the recorder appends from there,
dropping what it wrote after the mark. Recorders read these plain containers only; they never see a solver.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence

from tidemmps.contract.frames import Snapshot, StepStats
from tidemmps.contract.run_info import RunInfo


class Recorder(abc.ABC):
    """A sink for one run. ``close`` must be safe to call twice and after a failure, and leaves files readable."""

    checkpoint_skip = True  # a checkpoint holds its ``mark``, not its state (tidemmps.simulation.checkpoint)

    @abc.abstractmethod
    def open(self, info: RunInfo) -> None:
        """Start the run's output; called once before the first step."""

    def record_steps(self, steps: Sequence[StepStats]) -> None:  # noqa: B027 - optional hook, no-op by default
        """The statistics of the steps since the previous call, in order."""

    @abc.abstractmethod
    def record_frame(self, snap: Snapshot) -> None:
        """Called at every output time."""

    def mark(self) -> object:
        """Where this recorder's output stands (plain, picklable), for a checkpoint; ``None``: nothing to resume."""
        return None

    def resume(self, info: RunInfo, mark: object) -> None:
        """Reopen the output of an earlier run of ``info`` for appending, cut back to ``mark``."""
        raise NotImplementedError(f"{type(self).__name__} cannot resume a run")

    @abc.abstractmethod
    def close(self, status: str) -> None:
        """End the run; ``status`` is "completed" or the failure message (e.g. "failed: NaN in pressure")."""
