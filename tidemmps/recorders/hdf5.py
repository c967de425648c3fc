"""HDF5 output of a run (``run.h5``), written incrementally so that a crashed run leaves a readable file.

Every per-frame dataset is resizable along its first axis and grows by one row per frame; the file is flushed
after every frame. Step statistics arrive in blocks (``record_steps``) and are appended as they come. Dataset
handles are looked up once. Every dataset carries a non-empty ``units`` attribute ("1" = dimensionless).
The layout is documented in ``docs/output.md``; :mod:`tidemmps.recorders.hdf5_reader` reads it back.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path

import h5py
import numpy as np

from tidemmps.contract.frames import Snapshot, StepStats
from tidemmps.contract.kinds import PARTICLE_KIND_LEGEND
from tidemmps.contract.recorder import Recorder
from tidemmps.contract.run_info import RunInfo, StatisticSpec

__all__ = ["HDF5Recorder", "FORMAT", "BLOCK_DATASETS", "LOAD_DATASETS", "solver_datasets"]

_log = logging.getLogger(__name__)

FORMAT = "tidemmps-run/1"

# The statistics of every step, whatever the stages: /solver/step, /solver/time, /solver/dt.
STEP_STATISTICS = (StatisticSpec("step", "1", integer=True), StatisticSpec("time", "s"), StatisticSpec("dt", "s"))

# BlockState field -> (row shape, units) of /blocks/<name>/<field>.
BLOCK_DATASETS: dict[str, tuple[tuple[int, ...], str]] = {
    "position": ((2,), "m"),
    "angle": ((), "rad"),
    "velocity": ((2,), "m/s"),
    "angular_velocity": ((), "rad/s"),
    "contact_force": ((2,), "N/m"),
    "contact_torque": ((), "N m/m"),
    "external_force": ((2,), "N/m"),
    "external_torque": ((), "N m/m"),
}
# With water: the fluid load split into its parts (BlockLoads fields), /blocks/<name>/<field>.
LOAD_DATASETS: dict[str, tuple[tuple[int, ...], str]] = {
    "pressure_force": ((2,), "N/m"),
    "pressure_torque": ((), "N m/m"),
    "drag_force": ((2,), "N/m"),
    "drag_torque": ((), "N m/m"),
    "buoyancy_reference": ((), "N/m"),
}

# Rows up to 4 KiB (scalars, probes, small particle sets) are grouped into chunks of about 64 KiB; larger rows
# (particle arrays) get one frame per chunk, split along particles so that no chunk exceeds 1 MiB, the default
# HDF5 chunk cache.
_SMALL_ROW_BYTES = 4 << 10
_SMALL_CHUNK_BYTES = 64 << 10
_LARGE_CHUNK_BYTES = 1 << 20


class HDF5Recorder(Recorder):
    """Writes ``/time``, ``/step``, ``/particles/*``, ``/probes/<name>/*``, ``/blocks/*``, ``/waves/*`` and
    ``/solver/*`` to ``path``."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._file: h5py.File | None = None
        self._info: RunInfo | None = None
        self._closed = False
        self._datasets: dict[str, h5py.Dataset] = {}

    def open(self, info: RunInfo) -> None:
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._info = info
        f = self._file = h5py.File(self.path, "w")
        f.attrs["format"] = FORMAT
        f.attrs["status"] = "running"
        f.attrs["app_id"] = info.app_id
        f.attrs["run_name"] = info.run_name
        f.attrs["scene"] = info.scene_text
        f.attrs["package_version"] = info.package_version
        f.attrs["git_commit"] = info.git_commit
        f.attrs["particle_spacing"] = float(info.particle_spacing)
        f.attrs["domain"] = np.asarray(info.domain, dtype=np.float64)
        f.attrs["pressure_color_max"] = float(info.pressure_color_max)

        n = info.particle_count
        _series(f, "time", (), np.float64, "s")
        _series(f, "step", (), np.int64, "1")

        particles = f.create_group("particles")
        kind = particles.create_dataset("kind", data=np.asarray(info.particle_kind, dtype=np.int8))
        kind.attrs["units"] = "1"
        kind.attrs["legend"] = PARTICLE_KIND_LEGEND
        initial = particles.create_dataset(
            "initial_position", data=np.asarray(info.initial_position, dtype=np.float64))
        initial.attrs["units"] = "m"
        if info.store_particles and info.particle_count > 0:
            _series(particles, "position", (n, 2), np.float64, "m")
            _series(particles, "velocity", (n, 2), np.float64, "m/s")
            _series(particles, "pressure", (n,), np.float64, "Pa")

        probes = f.create_group("probes")
        for spec in info.probes:
            group = probes.create_group(spec.name)
            group.attrs["kind"] = spec.kind
            group.attrs["units"] = spec.units
            group.attrs["components"] = list(spec.components)
            _series(group, "time", (), np.float64, "s")
            value = _series(group, "value", (len(spec.components),), np.float64, spec.units)
            value.attrs["kind"] = spec.kind
            value.attrs["components"] = list(spec.components)
            if spec.component_units:
                value.attrs["units"] = ", ".join(spec.component_units)
                value.attrs["component_units"] = list(spec.component_units)
            if spec.events:
                _open_event_log(group)

        if info.blocks:
            self._open_blocks(f, info)
        if info.waves is not None:
            self._open_waves(f, info)

        solver = f.create_group("solver")
        for spec in solver_datasets(info):
            _series(solver, spec.name, (), np.int64 if spec.integer else np.float64, spec.units)
        f.flush()

    def mark(self) -> dict[str, int]:
        """The length of every growing dataset (path -> rows), after a flush that reaches the disk (the checkpoint
        that holds the mark is fsynced too)."""
        f = self._require_file()
        f.flush()
        try:
            os.fsync(f.id.get_vfd_handle())
        except (OSError, TypeError, ValueError):  # a driver without a file descriptor: the flush must do
            pass
        lengths: dict[str, int] = {}

        def visit(name, item):
            if isinstance(item, h5py.Dataset) and item.maxshape and item.maxshape[0] is None:
                lengths[name] = int(item.shape[0])

        f.visititems(visit)
        return lengths

    def resume(self, info: RunInfo, mark: object) -> None:
        """Reopen ``path`` for appending, every growing dataset cut back to its length in ``mark``."""
        if not isinstance(mark, dict):
            raise ValueError(f"{self.path}: the checkpoint has no HDF5 mark")
        self._info = info
        if not self.path.is_file():
            raise ValueError(f"{self.path} is missing")
        f = h5py.File(self.path, "r+")
        try:  # every mark checked before any dataset is cut
            if f.attrs.get("format") != FORMAT:
                raise ValueError(f"{self.path} is not a {FORMAT} file")
            for name, rows in mark.items():
                if name not in f:
                    raise ValueError(f"{self.path}: /{name} is missing (the file changed since the checkpoint)")
                if f[name].shape[0] < rows:
                    raise ValueError(f"{self.path}: /{name} has {f[name].shape[0]} rows, the checkpoint {rows}")
        except BaseException:
            f.close()
            raise
        self._file = f
        for name, rows in mark.items():
            f[name].resize(rows, axis=0)
        f.attrs["status"] = "running"
        f.flush()

    @staticmethod
    def _open_blocks(f: h5py.File, info: RunInfo) -> None:
        blocks = f.create_group("blocks")
        blocks.attrs["particle_spacing"] = float(info.block_spacing)
        blocks.attrs["alpha_b"] = float(info.alpha_b)
        blocks.attrs["names"] = [b.name for b in info.blocks]
        _series(blocks, "time", (), np.float64, "s")
        for spec in info.blocks:
            group = blocks.create_group(spec.name)
            group.attrs["mass"], group.attrs["mass_units"] = spec.mass, "kg/m"
            group.attrs["inertia"], group.attrs["inertia_units"] = spec.inertia, "kg m^2/m"
            group.attrs["density"], group.attrs["density_units"] = spec.density, "kg/m^3"
            group.attrs["particle_count"] = len(spec.particle_offsets)
            group.attrs["fixed"] = bool(spec.fixed)
            for name, data in (("outline", spec.outline), ("particle_offsets", spec.particle_offsets)):
                dataset = group.create_dataset(name, data=np.asarray(data, dtype=np.float64))
                dataset.attrs["units"] = "m"
                dataset.attrs["frame"] = "body frame, relative to the centroid"
            for name, (shape, units) in _block_datasets(info).items():
                _series(group, name, shape, np.float64, units)
        if info.block_particles:
            count = sum(len(b.particle_offsets) for b in info.blocks)
            _series(blocks, "particle_position", (count, 2), np.float64, "m")
        if info.support_position is not None:
            data = blocks.create_dataset("support_position", data=np.asarray(info.support_position, np.float64)
                                         .reshape(-1, 2))
            data.attrs["units"] = "m"
        if info.wall_segments is not None:
            data = blocks.create_dataset("wall_segments", data=np.asarray(info.wall_segments, np.float64)
                                         .reshape(-1, 2, 2))
            data.attrs["units"] = "m"

    @staticmethod
    def _open_waves(f: h5py.File, info: RunInfo) -> None:
        spec = info.waves
        waves = f.create_group("waves")
        waves.attrs["cell_size"], waves.attrs["dt"] = spec.cell_size, spec.dt
        waves.attrs["still_water_level"], waves.attrs["dispersion"] = spec.still_water_level, spec.dispersion
        for name, data, units in (("x", spec.x, "m"), ("x_faces", spec.x_faces, "m"), ("depth", spec.depth, "m")):
            dataset = waves.create_dataset(name, data=np.asarray(data, dtype=np.float64))
            dataset.attrs["units"] = units
        _series(waves, "time", (), np.float64, "s")
        eta = _series(waves, "eta", (len(spec.x),), np.float64, "m")
        eta.attrs["description"] = "surface elevation above the still water at the cell centres /waves/x"
        discharge = _series(waves, "discharge", (len(spec.x_faces),), np.float64, "m^2/s")
        discharge.attrs["description"] = "line discharge P at the faces /waves/x_faces, half a step after /waves/time"

    def _write_blocks(self, snap: Snapshot) -> None:
        info, state = self._info, snap.blocks
        if state is None or (info.coupled and snap.loads is None):
            raise ValueError("snapshot has no block state (or no fluid loads) but the run has blocks (in water)")
        _append(self._dataset("blocks/time"), snap.time)
        for index, spec in enumerate(info.blocks):
            for name in _block_datasets(info):
                part = state if name in BLOCK_DATASETS else snap.loads
                _append(self._dataset(f"blocks/{spec.name}/{name}"),
                        np.asarray(getattr(part, name), dtype=np.float64)[index])
        if info.block_particles and state.particle_position is not None:
            _append(self._dataset("blocks/particle_position"), state.particle_position)

    def record_steps(self, steps: Sequence[StepStats]) -> None:
        f = self._require_file()
        for spec in solver_datasets(self._info):
            _append_block(self._dataset(f"solver/{spec.name}"), np.array([s[spec.name] for s in steps]))
        f.flush()

    def _dataset(self, path: str) -> h5py.Dataset:
        """The dataset at ``path``, its handle cached (a group lookup costs ~50 µs)."""
        dataset = self._datasets.get(path)
        if dataset is None:
            dataset = self._datasets[path] = self._require_file()[path]
        return dataset

    def record_frame(self, snap: Snapshot) -> None:
        f = self._require_file()
        info = self._info
        _append(self._dataset("time"), snap.time)
        _append(self._dataset("step"), snap.step)
        if info.store_particles and info.particle_count > 0:
            n, p = info.particle_count, snap.particles
            _append(self._dataset("particles/position"), _checked(p.position, (n, 2), "position"))
            _append(self._dataset("particles/velocity"), _checked(p.velocity, (n, 2), "velocity"))
            _append(self._dataset("particles/pressure"), _checked(p.pressure, (n,), "pressure"))
        for name, value in snap.probes.items():
            spec = info.probe(name)
            _append(self._dataset(f"probes/{name}/time"), snap.time)
            _append(self._dataset(f"probes/{name}/value"), _checked(value, (len(spec.components),), f"probe {name!r}"))
        for event in snap.events:
            _append_event(f["probes"][event.probe]["events"], event)
        if info.blocks:
            self._write_blocks(snap)
        if info.waves is not None:
            if snap.waves is None:
                raise ValueError("snapshot has no wave state but the run has a wave model")
            _append(self._dataset("waves/time"), snap.time)
            _append(self._dataset("waves/eta"), _checked(snap.waves.eta, (len(info.waves.x),), "waves eta"))
            _append(self._dataset("waves/discharge"), _checked(snap.waves.discharge, (len(info.waves.x_faces),),
                                                               "waves discharge"))
        f.flush()

    def close(self, status: str) -> None:
        if self._closed:
            return
        self._closed = True
        f, self._file = self._file, None
        self._datasets.clear()
        if f is None:
            return
        try:
            f.attrs["status"] = status
        except Exception as exc:  # the frames already written are worth more than the status line
            _log.error("%s: could not write the status: %s", self.path, exc)
        finally:
            f.close()

    def _require_file(self) -> h5py.File:
        if self._file is None:
            raise RuntimeError(f"HDF5Recorder({self.path}) is not open")
        return self._file


def _block_datasets(info: RunInfo) -> dict[str, tuple[tuple[int, ...], str]]:
    return {**BLOCK_DATASETS, **(LOAD_DATASETS if info.coupled else {})}


def solver_datasets(info: RunInfo) -> tuple[StatisticSpec, ...]:
    """The /solver datasets of a run: step, time, dt and the statistics its stages report."""
    return STEP_STATISTICS + tuple(info.statistics)


def _open_event_log(group: h5py.Group) -> None:
    """``events/`` of an event probe: one row per event (time, block, what, displacement, rotation)."""
    events = group.create_group("events")
    _series(events, "time", (), np.float64, "s")
    _series(events, "block", (), h5py.string_dtype(), "1")
    _series(events, "what", (), h5py.string_dtype(), "1")
    _series(events, "displacement", (), np.float64, "m")
    _series(events, "rotation", (), np.float64, "rad")


def _append_event(events: h5py.Group, event) -> None:
    _append(events["time"], event.time)
    _append(events["block"], event.block)
    _append(events["what"], event.what)
    _append(events["displacement"], event.displacement)
    _append(events["rotation"], event.rotation)


def _series(group: h5py.Group, name: str, row_shape: tuple[int, ...], dtype, units: str) -> h5py.Dataset:
    """An empty dataset that grows by rows along axis 0, with a ``units`` attribute."""
    dataset = group.create_dataset(
        name, shape=(0, *row_shape), maxshape=(None, *row_shape), dtype=dtype,
        chunks=_chunk_shape(row_shape, np.dtype(dtype).itemsize))
    dataset.attrs["units"] = units
    return dataset


def _chunk_shape(row_shape: tuple[int, ...], itemsize: int) -> tuple[int, ...]:
    row_bytes = itemsize * int(np.prod(row_shape, dtype=np.int64))
    if row_bytes <= _SMALL_ROW_BYTES:
        return (max(1, _SMALL_CHUNK_BYTES // max(1, row_bytes)), *row_shape)
    particles_per_chunk = max(1, _LARGE_CHUNK_BYTES // (row_bytes // row_shape[0]))
    return (1, min(row_shape[0], particles_per_chunk), *row_shape[1:])


def _append(dataset: h5py.Dataset, row) -> None:
    k = dataset.shape[0]
    dataset.resize(k + 1, axis=0)
    dataset[k] = row


def _append_block(dataset: h5py.Dataset, rows: np.ndarray) -> None:
    k = dataset.shape[0]
    dataset.resize(k + len(rows), axis=0)
    dataset[k:] = rows


def _checked(array, shape: tuple[int, ...], what: str) -> np.ndarray:
    array = np.asarray(array, dtype=np.float64)
    if array.shape != shape:
        raise ValueError(f"snapshot {what}: expected shape {shape}, got {array.shape}")
    return array


def write_table(path, group: str, rows: list[dict]) -> None:
    """Append a table of results (one dict per row, the same keys) to a closed ``run.h5`` as ``group/<key>``
    datasets, one value per row (None stored as NaN, strings as UTF-8)."""
    if not rows:
        return
    with h5py.File(path, "a") as f:
        if group in f:
            del f[group]
        g = f.create_group(group)
        for key in rows[0]:
            values = [row[key] for row in rows]
            if all(isinstance(v, str) for v in values):
                g.create_dataset(key, data=np.array(values, dtype=object), dtype=h5py.string_dtype())
            else:
                g.create_dataset(key, data=np.array([np.nan if v is None else v for v in values], dtype=np.float64))
