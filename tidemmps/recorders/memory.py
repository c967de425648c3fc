"""In-memory recorder: keeps everything a run reports, for tests and notebooks."""

from __future__ import annotations

import numpy as np

from .base import BlockState, Recorder, RunInfo, Snapshot, StepStats, WaveFrame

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

    def record_step(self, stats: StepStats) -> None:
        self.steps.append(stats)

    def record_frame(self, snap: Snapshot) -> None:
        # Copies: a simulation may hand out views of buffers it reuses for the next frame.
        self.frames.append(Snapshot(
            step=snap.step, time=snap.time,
            position=np.array(snap.position, dtype=np.float64),
            velocity=np.array(snap.velocity, dtype=np.float64),
            pressure=np.array(snap.pressure, dtype=np.float64),
            probes={name: np.array(value, dtype=np.float64) for name, value in snap.probes.items()},
            blocks=None if snap.blocks is None else BlockState(**{
                key: None if value is None else np.array(value, dtype=np.float64)
                for key, value in vars(snap.blocks).items()}),
            events=tuple(snap.events),
            mound_mask=None if snap.mound_mask is None else np.array(snap.mound_mask),
            band_mask=None if snap.band_mask is None else np.array(snap.band_mask),
            waves=None if snap.waves is None else WaveFrame(snap.waves.time, np.array(snap.waves.eta),
                                                            np.array(snap.waves.discharge)),
        ))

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
        """(times [s], values [k, ...]) of one ``BlockState`` field of block ``name`` over the frames."""
        index = [b.name for b in self.info.blocks].index(name)
        t = np.array([f.time for f in self.frames], dtype=np.float64)
        return t, np.array([getattr(f.blocks, quantity)[index] for f in self.frames], dtype=np.float64)

    def wave_series(self) -> tuple[np.ndarray, np.ndarray]:
        """(times [s] [k], η [k, cells] m) of the Boussinesq grid over the frames."""
        t = np.array([f.time for f in self.frames], dtype=np.float64)
        return t, np.array([f.waves.eta for f in self.frames], dtype=np.float64)

    def events(self) -> list:
        """Every event of the run, in order."""
        return [event for f in self.frames for event in f.events]

    def solver_series(self, field: str) -> tuple[np.ndarray, np.ndarray]:
        """(times [s], values) of one StepStats field over all recorded steps."""
        if field not in StepStats.__dataclass_fields__:
            raise KeyError(f"StepStats has no field {field!r}")
        t = np.array([s.time for s in self.steps], dtype=np.float64)
        return t, np.array([getattr(s, field) for s in self.steps])
