"""Reading ``run.h5`` back: the layout ``hdf5.py`` writes (``docs/output.md``), as arrays with their meaning.

    with RunFile("recordings/dam_break-…") as run:      # a run folder or the file itself
        t, p = run.probe("p_bottom")                    # [s], [k, components] in the probe's units
        x = run.particle_positions(-1)                  # [N, 2] m, the last frame
        run.status, run.solver("ppe_iterations")

Anything missing or unreadable is a :class:`~tidemmps.errors.SceneError` naming the file and the dataset (the run
folder is the input of ``tidemmps validate`` and of the tests).
"""

from __future__ import annotations

from pathlib import Path

import h5py
import numpy as np

from tidemmps.contract.frames import Event
from tidemmps.contract.kinds import FLUID
from tidemmps.errors import SceneError

FILE_NAME = "run.h5"


class RunFile:
    """An open ``run.h5`` (read-only); use it as a context manager or call ``close``."""

    def __init__(self, path: str | Path):
        path = Path(path)
        self.path = path / FILE_NAME if path.is_dir() else path
        if not self.path.is_file():
            raise SceneError(str(self.path), "", "file not found (expected a run folder written by tidemmps run)")
        try:
            self._file = h5py.File(self.path, "r")
        except OSError as exc:
            raise SceneError(str(self.path), "", f"not a readable HDF5 file ({exc})") from None

    def __enter__(self) -> RunFile:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._file.close()

    def _read(self, key: str) -> np.ndarray:
        try:
            return self._file[key][()]
        except (KeyError, OSError) as exc:
            raise SceneError(str(self.path), f"/{key}", f"cannot read the dataset ({exc})") from None

    def _attribute(self, key: str, name: str):
        try:
            return (self._file[key] if key else self._file).attrs[name]
        except (KeyError, OSError) as exc:
            raise SceneError(str(self.path), f"/{key}", f"cannot read the attribute {name!r} ({exc})") from None

    def has(self, key: str) -> bool:
        return key in self._file

    # --- the run ----------------------------------------------------------------------------------------------
    @property
    def status(self) -> str:
        """``running``, ``completed``, ``stopped: …`` or the failure message."""
        return str(self._attribute("", "status"))

    @property
    def scene_text(self) -> str:
        """The resolved scene TOML the run used."""
        return str(self._attribute("", "scene"))

    def attribute(self, name: str):
        """A root attribute (``format``, ``git_commit``, ``particle_spacing``, …)."""
        return self._attribute("", name)

    @property
    def time(self) -> np.ndarray:
        """Frame times [s], shape [F]."""
        return self._read("time")

    # --- particles --------------------------------------------------------------------------------------------
    @property
    def particle_kind(self) -> np.ndarray:
        return self._read("particles/kind")

    def particle_positions(self, frame: int) -> np.ndarray:
        """Positions [N, 2] m at frame index ``frame`` (negative from the end)."""
        return self._frame("particles/position", frame)

    def particle_pressures(self, frame: int) -> np.ndarray:
        """Pressures [N] Pa at frame index ``frame``."""
        return self._frame("particles/pressure", frame)

    def fluid_positions(self, frame: int) -> np.ndarray:
        """Positions [n, 2] m of the fluid particles at frame index ``frame``."""
        return self.particle_positions(frame)[self.particle_kind == FLUID]

    def _frame(self, key: str, frame: int) -> np.ndarray:
        if not self.has(key):
            raise SceneError(str(self.path), f"/{key}", "not in this run (output.particles = false, or no fluid)")
        frames = self._file[key].shape[0]
        if not -frames <= frame < frames:
            raise SceneError(str(self.path), f"/{key}", f"no frame {frame} (the run has {frames})")
        return self._file[key][frame]

    # --- probes, statistics, blocks, waves ------------------------------------------------------------------
    @property
    def probe_names(self) -> list[str]:
        return list(self._file["probes"]) if self.has("probes") else []

    def probe(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """(times [s] [k], values [k, components]) of probe ``name``, in its units (``probe_units``)."""
        return self._read(f"probes/{name}/time"), self._read(f"probes/{name}/value")

    def probe_units(self, name: str) -> str:
        return str(self._attribute(f"probes/{name}/value", "units"))

    def events(self, name: str) -> list[Event]:
        """The events an event probe (``block_motion``) logged, in order."""
        key = f"probes/{name}/events"
        time, block = self._read(f"{key}/time"), self._read(f"{key}/block")
        shift, turn = self._read(f"{key}/displacement"), self._read(f"{key}/rotation")
        what = self._read(f"{key}/what") if self.has(f"{key}/what") else ["moved"] * len(time)
        text = [w.decode() if isinstance(w, bytes) else str(w) for w in what]
        return [Event(float(t), name, b.decode() if isinstance(b, bytes) else str(b), float(d), float(r), w)
                for t, b, d, r, w in zip(time, block, shift, turn, text)]

    @property
    def solver_names(self) -> list[str]:
        return list(self._file["solver"]) if self.has("solver") else []

    def solver(self, name: str) -> np.ndarray:
        """One step statistic over every step, shape [S] (``step``, ``time``, ``dt``, ``ppe_iterations``, …)."""
        return self._read(f"solver/{name}")

    @property
    def block_names(self) -> list[str]:
        return [str(n) for n in self._file["blocks"].attrs["names"]] if self.has("blocks") else []

    def block(self, name: str, quantity: str) -> np.ndarray:
        """One quantity of block ``name`` over the frames (``position`` [F, 2] m, ``angle`` [F] rad, …)."""
        return self._read(f"blocks/{name}/{quantity}")

    def block_time(self) -> np.ndarray:
        """[F] s: the frame times of the block series."""
        return self._read("blocks/time")

    def block_attribute(self, name: str, attribute: str):
        """An attribute of block ``name`` (``mass``, ``fixed``, …), or of ``/blocks`` itself with ``name = ""``."""
        return self._attribute(f"blocks/{name}" if name else "blocks", attribute)

    def waves(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(frame times [s] [F], cell centres [m] [N], η [m] [F, N]) of the Boussinesq grid."""
        return self._read("waves/time"), self._read("waves/x"), self._read("waves/eta")
