"""The interface every output sink implements (HDF5, rerun, in memory).

A run talks to its recorders in four calls: ``open(RunInfo)`` once before the first step, ``record_steps`` with
the statistics of a block of steps, ``record_frame(Snapshot)`` at every output time, and ``close(status)`` once at
the end, whether the run completed or failed. Recorders read these plain containers only; they never see a solver.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence

from tidemmps.contract.frames import Snapshot, StepStats
from tidemmps.contract.run_info import RunInfo


class Recorder(abc.ABC):
    """A sink for one run. ``close`` must be safe to call twice and after a failure, and leaves files readable."""

    @abc.abstractmethod
    def open(self, info: RunInfo) -> None:
        """Start the run's output; called once before the first step."""

    def record_steps(self, steps: Sequence[StepStats]) -> None:  # noqa: B027 - optional hook, no-op by default
        """The statistics of the steps since the previous call, in order."""

    @abc.abstractmethod
    def record_frame(self, snap: Snapshot) -> None:
        """Called at every output time."""

    @abc.abstractmethod
    def close(self, status: str) -> None:
        """End the run; ``status`` is "completed" or the failure message (e.g. "failed: NaN in pressure")."""
