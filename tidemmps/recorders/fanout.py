"""Several recorders as one: every call fanned out, every file closed even when one of them fails."""

from __future__ import annotations

import logging
from collections.abc import Sequence

from tidemmps.contract.frames import Snapshot, StepStats
from tidemmps.contract.recorder import Recorder
from tidemmps.contract.run_info import RunInfo

_log = logging.getLogger(__name__)


class RecorderSet(Recorder):
    """Fans every call out to several recorders, in order.

    ``close`` closes every recorder even if some raise, then re-raises the first error. Used as a context manager
    it closes with "completed" on normal exit and "failed: <exception>" when the block raises.
    """

    def __init__(self, recorders: list[Recorder] | tuple[Recorder, ...] = ()):
        self.recorders: list[Recorder] = list(recorders)
        self._closed = False

    def open(self, info: RunInfo) -> None:
        opened: list[Recorder] = []
        try:
            for recorder in self.recorders:
                recorder.open(info)
                opened.append(recorder)
        except BaseException as exc:
            RecorderSet(opened).close(f"failed: {exc}")
            raise

    def mark(self) -> list:
        return [recorder.mark() for recorder in self.recorders]

    def resume(self, info: RunInfo, mark: object) -> None:
        marks = list(mark) if isinstance(mark, (list, tuple)) else []
        if len(marks) != len(self.recorders):
            raise ValueError(f"the checkpoint has {len(marks)} recorder marks, this run {len(self.recorders)} "
                             "recorders")
        resumed: list[Recorder] = []
        try:
            for recorder, one in zip(self.recorders, marks):
                resumed.append(recorder)  # closed too if its own resume fails half-way
                recorder.resume(info, one)
        except BaseException as exc:
            try:
                RecorderSet(resumed).close(f"failed: {exc}")
            except Exception as close_error:  # the resume's own error is the one to report
                _log.error("closing recorders after a failed resume also failed: %s", close_error)
            raise

    def record_steps(self, steps: Sequence[StepStats]) -> None:
        for recorder in self.recorders:
            recorder.record_steps(steps)

    def record_frame(self, snap: Snapshot) -> None:
        for recorder in self.recorders:
            recorder.record_frame(snap)

    def close(self, status: str) -> None:
        if self._closed:
            return
        self._closed = True
        first: BaseException | None = None
        for recorder in self.recorders:
            try:
                recorder.close(status)
            except BaseException as exc:  # keep closing the others; the files they hold matter more
                _log.error("closing %s failed: %s", type(recorder).__name__, exc)
                first = first or exc
        if first is not None:
            raise first

    def __enter__(self) -> RecorderSet:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc is None:
            self.close("completed")
            return
        try:
            self.close(f"failed: {exc}")
        except Exception as close_error:  # the run's own error is the one to report
            _log.error("closing recorders after a failure also failed: %s", close_error)
