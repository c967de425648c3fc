"""The initial particles of a scene, on the host."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class ParticleSet:
    """Initial particles. position [m] ``[count, 2]``, velocity [m/s] ``[count, 2]``, kind ``[count]`` (int8,
    :mod:`tidemmps.contract.kinds`)."""

    position: np.ndarray
    velocity: np.ndarray
    kind: np.ndarray

    @property
    def count(self) -> int:
        return len(self.kind)

    def count_of(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind == kind))

    @classmethod
    def empty(cls) -> ParticleSet:
        return cls(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, np.int8))
