"""In-memory recorder: keeps everything a run reports, for tests and notebooks."""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np

from tidemmps.contract.frames import Snapshot, StepStats
from tidemmps.contract.recorder import Recorder
from tidemmps.contract.run_info import RunInfo

__all__ = ["MemoryRecorder"]


class MemoryRecorder(Recorder):
    """Keeps the RunInfo, every StepStats and a copy of every Snapshot; ``status`` is set by ``close``."""

    def __init__(self) -> None:
        self.info: RunInfo | None = None
        self.steps: list[StepStats] = []
        self.frames: list[Snapshot] = []
        self.status: str | None = None

    def open(self, info: RunInfo) -> None:
        self.info = info

    def mark(self) -> tuple[int, int]:
        return len(self.steps), len(self.frames)

    def resume(self, info: RunInfo, mark: object) -> None:
        steps, frames = mark
        self.info, self.status = info, None
        del self.steps[steps:], self.frames[frames:]

    def record_steps(self, steps: Sequence[StepStats]) -> None:
        self.steps.extend(steps)

    def record_frame(self, snap: Snapshot) -> None:
        self.frames.append(copy.deepcopy(snap))  # a simulation may hand out views of buffers it reuses

    def close(self, status: str) -> None:
        if self.status is None:
            self.status = status

    @property
    def closed(self) -> bool:
        return self.status is not None

    def frame_times(self) -> np.ndarray:
        """Output times [s], shape [frame_count]."""
        return np.array([f.time for f in self.frames], dtype=np.float64)

    def probe_series(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(times [s] shape [k], values shape [k, component_count]) over the frames that carry probe ``name``."""
        frames = [f for f in self.frames if name in f.probes]
        if self.info is not None:
            components = len(self.info.probe(name).components)  # KeyError for an undeclared probe
        elif frames:
            components = len(frames[0].probes[name])
        else:
            raise KeyError(f"no probe named {name!r} was recorded")
        t = np.array([f.time for f in frames], dtype=np.float64)
        values = np.array([f.probes[name] for f in frames], dtype=np.float64).reshape(len(frames), components)
        return t, values

    def block_series(self, name: str, quantity: str) -> tuple[np.ndarray, np.ndarray]:
        """(times [s], values [k, ...]) of one ``BlockState`` or ``BlockLoads`` field of block ``name``."""
        index = [b.name for b in self.info.blocks].index(name)
        t = np.array([f.time for f in self.frames], dtype=np.float64)
        part = "blocks" if hasattr(self.frames[0].blocks, quantity) else "loads"
        return t, np.array([getattr(getattr(f, part), quantity)[index] for f in self.frames], dtype=np.float64)

    def wave_series(self) -> tuple[np.ndarray, np.ndarray]:
        """(times [s] [k], η [k, cells] m) of the Boussinesq grid over the frames."""
        t = np.array([f.time for f in self.frames], dtype=np.float64)
        return t, np.array([f.waves.eta for f in self.frames], dtype=np.float64)

    def events(self) -> list:
        """Every event of the run, in order."""
        return [event for f in self.frames for event in f.events]

    def solver_series(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(times [s], values) of one step statistic (``dt``, ``ppe_iterations``, …) over all recorded steps."""
        t = np.array([s.time for s in self.steps], dtype=np.float64)
        return t, np.array([s[name] for s in self.steps])
