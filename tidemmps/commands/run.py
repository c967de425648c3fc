"""``tidemmps run [SCENE]``: a recorded run — output folder, resolved scene, recorders, the loop, ``run.json``;
``tidemmps run --resume RUN``: the same run continued from its last checkpoint.

Whatever happens, every file the run opened is closed and readable, and ``run.json`` states how it ended. Ctrl-C or
SIGTERM ends the current step, writes a checkpoint, closes the files and says how to resume; a second one stops at
once (files closed, no checkpoint).
"""

from __future__ import annotations

import datetime as dt
import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

from tidemmps import runtime
from tidemmps.commands.check import print_description
from tidemmps.diagnostics.probes.block_pickup import format_results
from tidemmps.errors import OutputError, RunInterrupted, SceneError, SimulationError
from tidemmps.recorders import HDF5_FILE_NAME, RERUN_FILE_NAME, open_recorders
from tidemmps.recorders.hdf5 import write_table
from tidemmps.recorders.live_viewer import start_viewer
from tidemmps.scene import load_scene, scene_path, write_resolved
from tidemmps.scene.build import build_simulation
from tidemmps.scene.describe import describe, water_warnings
from tidemmps.scene.geometry import particle_set
from tidemmps.scene.loader import resolved_toml
from tidemmps.scene.run_info import run_info
from tidemmps.scene.settings import run_settings
from tidemmps.scene.waves import maker_period
from tidemmps.simulation import IterationInterval, ProgressReport, add_output
from tidemmps.simulation import checkpoint as checkpoints
from tidemmps.simulation.interrupts import EXIT_STATUS, Interrupts
from tidemmps.simulation.schedules import TimeReached, WallTimeInterval
from tidemmps.version import __version__

RECORDINGS = Path("recordings")
# What a run writes.
RUN_FILES = ("run.json", HDF5_FILE_NAME, RERUN_FILE_NAME, "scene.resolved.toml", checkpoints.CHECKPOINT_FILE)
# Tries a command as written, in a few steps (the docs-examples test): a run ends, "stopped", after this many steps.
MAX_STEPS_ENV = "TIDEMMPS_MAX_STEPS"


def step_limit() -> int | None:
    """The ``TIDEMMPS_MAX_STEPS`` limit on a run's steps, or ``None`` (unset or empty)."""
    value = os.environ.get(MAX_STEPS_ENV, "").strip()
    if not value:
        return None
    if not (value.isascii() and value.isdigit()) or int(value) < 1:
        raise SceneError("environment", MAX_STEPS_ENV, f"must be a whole number of steps >= 1, got {value!r}")
    return int(value)


def git_commit() -> str:
    try:
        out = subprocess.run(["git", "rev-parse", "--short=12", "HEAD"], cwd=Path(__file__).parent,
                             capture_output=True, text=True, timeout=5)
        return out.stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def versions() -> dict[str, str]:
    import h5py
    import scipy
    import taichi

    try:
        import rerun
        rerun_version = rerun.__version__
    except ImportError:  # pragma: no cover
        rerun_version = "missing"
    return {"tidemmps": __version__, "git_commit": git_commit(), "python": platform.python_version(),
            "taichi": ".".join(map(str, taichi.__version__)), "numpy": np.__version__, "scipy": scipy.__version__,
            "h5py": h5py.__version__, "rerun_sdk": rerun_version}


def default_out_dir(scene_name: str) -> Path:
    stamp = dt.datetime.now().strftime("%Y%m%d-%H%M%S")
    path = RECORDINGS / f"{scene_name}-{stamp}"
    k = 1
    while path.exists():
        path = RECORDINGS / f"{scene_name}-{stamp}-{k}"
        k += 1
    return path


def earlier_run_files(out_dir: Path, overwrite: bool) -> list[Path]:
    """The files of an earlier run in ``out_dir``; refused (SceneError on ``--out``) unless ``overwrite``."""
    earlier = [out_dir / name for name in RUN_FILES if (out_dir / name).exists()]
    if earlier and not overwrite:
        raise SceneError(str(out_dir), "--out", f"holds a run already ({earlier[0].name}): choose another folder or "
                         "pass --overwrite")
    return earlier


def check_writable(out_dir: Path) -> None:
    """Refuse (SceneError on ``--out``, exit 2) a folder that cannot be created or written, before anything runs."""
    existing = Path(out_dir)
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise SceneError(str(out_dir), "--out", f"cannot be a folder: {existing} is a file")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise SceneError(str(out_dir), "--out", f"cannot write in {existing} (permission denied)")


def prepare_out_dir(out_dir: Path, earlier: list[Path]) -> None:
    """Create ``out_dir``, removing the ``earlier`` run's files (those of ``earlier_run_files``; nothing else)."""
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
        probe = out_dir / ".tidemmps-write-test"
        probe.write_bytes(b"")
        probe.unlink()
        for path in earlier:
            path.unlink(missing_ok=True)
    except OSError as exc:
        raise SceneError(str(out_dir), "--out", f"cannot write here ({exc.strerror or exc})") from None


class RecordedRun:
    """A scene built into a ``Simulation`` with its output folder, resolved scene and recorders open: ``tidemmps run``
    steps it to the end, ``tidemmps play`` a frame at a time. ``close(status)`` closes every file and writes
    ``run.json``; call it once, whatever happened.

    ``record=False``: no folder and no files (``play --no-record``). ``announce``: print what was built and its
    warnings before stepping; ``progress``: a progress bar or lines while stepping.
    """

    def __init__(self, scene, out_dir: Path | None = None, *, live: bool = False, announce: bool = True,
                 progress: bool = True, arch: str = "cpu", precision: str = "f64", threads: int = 0,
                 overwrite: bool = False, record: bool = True, resume: dict | None = None):
        self.scene, self.plan, self.record = scene, run_settings(scene), record
        self.out_dir = (Path(out_dir) if out_dir is not None else default_out_dir(self.plan.name)) if record else None
        self.resumed_from = resume["time"] if resume is not None else None
        earlier = earlier_run_files(self.out_dir, overwrite) if record and resume is None else []
        if record:
            check_writable(self.out_dir)
        self.threads = threads
        self.config = runtime.init(arch, precision, threads)
        self.particles = particle_set(scene)
        # The facts of check only when they are printed: describing repeats the build's own checks.
        facts = describe(scene, self.particles) if announce else None
        self.warnings = list(facts["warnings"]) if facts else water_warnings(scene, self.particles)
        if self.config.fell_back:
            self.warnings.insert(0, f"--arch {arch} is not available here: running on {self.config.arch}")
        if announce:
            where = f"into {self.out_dir}" if record else "not recorded"
            if resume is not None:
                where = f"resumed at t = {resume['time']:.6g} s (step {resume['step']}) in {self.out_dir}"
            print(f"scene {self.plan.name}: {self.config.arch}, {self.config.precision}, {where}")
            print_description({**facts, "warnings": []})
        for warning in self.warnings:
            print(f"warning: {warning}", flush=True)
        # What only the built scene shows is refused before any file is written.
        self.simulation = build_simulation(scene, self.particles)
        self.info = run_info(scene, self.particles, self.simulation, git_commit())
        self.recorders = None
        if record:
            if live and self.plan.rerun:
                reason = start_viewer()
                if reason is not None:
                    self.warnings.append(f"--live: {reason}; writing the file only")
                    print(f"warning: {self.warnings[-1]}", flush=True)
                    live = False
            if resume is None:
                prepare_out_dir(self.out_dir, earlier)
                write_resolved(scene, self.out_dir / "scene.resolved.toml")
            try:
                self.recorders = open_recorders(self.out_dir, self.info, rerun=self.plan.rerun, hdf5=self.plan.hdf5,
                                                live=live, resume=None if resume is None else resume["recorders"])
            except (OSError, ValueError) as exc:
                key = "--out" if resume is None else "--resume"
                raise SceneError(str(self.out_dir), key, f"cannot open the run's files ({exc})") from None
            self.statistics = add_output(self.simulation, self.recorders, self.plan.interval)
            if scene.output.checkpoint_interval > 0:
                self.simulation.add_callback(PeriodicCheckpoint(self), TimeReached(scene.output.checkpoint_interval))
            if scene.output.checkpoint_wall_interval > 0:
                self.simulation.add_callback(PeriodicCheckpoint(self),
                                             WallTimeInterval(scene.output.checkpoint_wall_interval))
        if progress:
            self.simulation.add_callback(ProgressReport(self.plan.stop, self.plan.name), IterationInterval(1))
        # The plain values as built, before any step: what a resumed run compares to find what its settings change.
        self.built_values = checkpoints.capture_simulation(self.simulation, fields=False)
        if resume is not None:
            changed = checkpoints.settings_changed(self.built_values, resume["built_values"])
            try:
                checkpoints.restore_simulation(self.simulation, resume["state"], keep=changed)
            except checkpoints.CheckpointError as exc:
                if self.recorders is not None:
                    self.recorders.close(f"failed: {exc}")
                raise SceneError(str(self.out_dir), "--resume", f"the checkpoint does not fit this build ({exc})") \
                    from None
            if record:  # the run's scene is now the one with its --set changes
                write_resolved(scene, self.out_dir / "scene.resolved.toml")
        self.last_checkpoint: float | None = self.resumed_from
        self._closed = False

    @property
    def checkpoint_path(self) -> Path:
        return self.out_dir / checkpoints.CHECKPOINT_FILE

    def write_checkpoint(self) -> None:
        """The full state now, and where every recorder stands, to ``checkpoint.pkl`` (atomically); a resumed run
        continues from here bit for bit (same build, threads and precision)."""
        if not self.record:
            return
        sim = self.simulation
        self.statistics.flush()
        payload = {
            "format": checkpoints.FORMAT, "package_version": __version__, "scene_text": resolved_toml(self.scene),
            "time": sim.time, "step": sim.iteration, "threads": self.threads, "precision": self.config.precision,
            "arch": self.config.arch, "recorders": self.recorders.mark(), "built_values": self.built_values,
            "state": checkpoints.capture_simulation(sim),
        }
        payload["state"][("wall_time",)] = ("value", sim.elapsed_wall_time())  # including the run() under way
        checkpoints.write_atomically(self.checkpoint_path, payload)
        self.last_checkpoint = sim.time

    @property
    def at_end(self) -> bool:
        """Whether the run has reached its stop time or a stop rule ended it."""
        sim = self.simulation
        return sim.stop_reason is not None or sim.time >= self.plan.stop - sim.time_tolerance

    def fail(self, exc: BaseException) -> dict:
        """``close`` with the status that names ``exc`` (``failure_status``)."""
        return self.close(failure_status(exc))

    def close(self, status: str) -> dict:
        """End the run with ``status``: callbacks finished, recorders closed, ``run.json`` written (when recording);
        returns the summary."""
        if self._closed:
            raise RuntimeError("this run is closed already")
        self._closed = True
        simulation, plan, out_dir = self.simulation, self.plan, self.out_dir
        try:
            simulation.finish(status)
        finally:
            if self.recorders is not None:
                try:
                    self.recorders.close(status)
                except OSError as exc:  # a full disk: what was written stays; say so and go on to run.json
                    print(f"warning: closing the run's files: {exc}", file=sys.stderr)
        fluid, blocks = (simulation.stage(n) if simulation.has_stage(n) else None for n in ("fluid", "blocks"))
        summary = {
            "status": status, "scene": plan.name, "out_dir": str(out_dir), "sim_time_s": simulation.time,
            "steps": simulation.iteration, "wall_time_s": round(simulation.wall_time, 3),
            **simulation.summary.summary(), "particle_counts": simulation.counts(),
            "particle_steps_per_s": simulation.iteration * self.particles.count / max(simulation.wall_time, 1e-9),
            "neighbor_builds": fluid.neighbor_builds if fluid else 0,
            "block_neighbor_builds": blocks.neighbor_builds if blocks else 0,
            "arch": self.config.arch, "precision": self.config.precision, "threads": self.threads,
            "versions": versions(), "warnings": self.warnings,
        }
        if self.last_checkpoint is not None:
            summary["checkpoint"] = {"file": str(self.checkpoint_path), "time_s": self.last_checkpoint}
        if self.resumed_from is not None:
            summary["resumed_from_s"] = self.resumed_from
        if fluid is not None:
            summary["water"] = water_balance(simulation, self.scene)
        pickup = {probe.name: probe.results() for probe in simulation.probes if hasattr(probe, "results")}
        if pickup:
            summary["block_pickup"] = pickup
            if self.record and plan.hdf5 and (out_dir / HDF5_FILE_NAME).exists():
                try:
                    for name, rows in pickup.items():
                        write_table(out_dir / HDF5_FILE_NAME, f"blocks/pickup/{name}", rows)
                except (OSError, RuntimeError) as exc:  # a full disk: run.json still gets the table
                    print(f"warning: could not add the pick-up table to {out_dir / HDF5_FILE_NAME}: {exc}",
                          file=sys.stderr)
        if self.record:
            try:
                (out_dir / "run.json").write_text(json.dumps(summary, indent=2) + "\n")
            except OSError as exc:
                print(f"warning: could not write {out_dir / 'run.json'}: {exc}", file=sys.stderr)
        return summary


def failure_status(exc: BaseException) -> str:
    """How ``run.json`` names a run ended by ``exc``: the physics ("failed: …"), Ctrl-C, or a defect."""
    if isinstance(exc, SimulationError):
        return f"failed: {exc}"
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted"
    return f"failed: {type(exc).__name__}: {exc}"


class PeriodicCheckpoint:
    """Writes the run's checkpoint (``output.checkpoint_interval``; scheduled with ``TimeReached``, so the steps
    stay as they are)."""

    checkpoint_skip = True

    def __init__(self, run: RecordedRun):
        self.run = run

    def __call__(self, sim) -> None:
        self.run.write_checkpoint()


def run_scene(scene, out_dir: Path | None = None, *, live: bool = False, progress: bool = True,
              arch: str = "cpu", precision: str = "f64", threads: int = 0, overwrite: bool = False,
              resume: dict | None = None) -> dict:
    """Run ``scene`` into ``out_dir`` and return the summary written to ``run.json``; an ``out_dir`` holding an
    earlier run is refused unless ``overwrite``; ``resume``: a checkpoint of this run in ``out_dir`` to continue.

    A ``SimulationError`` (or any other error) ends the run with status "failed: …" (files closed, summary
    written, the last checkpoint kept) and is re-raised; a stop rule ends it with status "stopped: …". The first
    Ctrl-C or SIGTERM ends it after the current step with a checkpoint, status "interrupted: …" and
    ``RunInterrupted``; a second one at once ("interrupted", ``KeyboardInterrupt``).
    """
    max_steps = step_limit()
    run = RecordedRun(scene, out_dir, live=live, announce=progress, progress=progress, arch=arch,
                      precision=precision, threads=threads, overwrite=overwrite, resume=resume)
    simulation = run.simulation
    status = "completed"
    with Interrupts(simulation) as interrupts:
        try:
            simulation.run(max_steps=max_steps)
            received = interrupts.received  # read once: a signal during what follows does not change the ending
            if received is not None:
                run.write_checkpoint()
                status = (f"interrupted by {interrupts.name} at t = {simulation.time:.6g} s (step "
                          f"{simulation.iteration}); resume with: tidemmps run --resume {run.out_dir}")
            elif simulation.stop_reason is not None:
                status = f"stopped: {simulation.stop_reason}"
            elif not run.at_end:
                status = f"stopped: {MAX_STEPS_ENV}={max_steps} steps reached"
            if received is None and (run.scene.output.checkpoint_interval > 0 or simulation.stop_reason):
                run.write_checkpoint()  # the last state: a run stopped early, or run further with a later stop
        except OSError as exc:  # the output, not the physics: stop, keep what was written
            interrupts.closing = True
            run.fail(exc)
            raise OutputError(f"{run.out_dir}: cannot write the run's files ({exc}); what was written is kept") \
                from None
        except SimulationError as exc:  # the physics: the last good frame is in the files, the last checkpoint kept
            interrupts.closing = True
            run.fail(exc)
            if run.last_checkpoint is None:
                raise
            raise SimulationError(f"{exc}; the last checkpoint (t = {run.last_checkpoint:.6g} s) is kept: change the "
                                  f"setting and continue with tidemmps run --resume {run.out_dir} --set KEY=VALUE") \
                from None
        except BaseException as exc:  # the files still close and say so, then it propagates
            interrupts.closing = True
            run.fail(exc)
            raise
        interrupts.closing = True  # closing the files is not interrupted
        summary = run.close(status)
    if received is not None:
        raise RunInterrupted(status, EXIT_STATUS[received])
    return summary


def water_balance(simulation, scene) -> dict:
    """Where the MPS water went [m² per metre of width]: drained (overtopping; also per wave period of the longest
    wave maker, from the step series), lost through the domain's sides, re-injected beside the piston."""
    fluid = simulation.stage("fluid")
    sinks = fluid.sinks
    out = {"drained_m2": sinks.drained_volume, "lost_m2": sinks.lost_volume, "reinjected_m2": 0.0}
    if simulation.has_stage("waves_fluid"):
        interface = simulation.stage("waves_fluid")
        out["reinjected_m2"] = interface.reinjection.volume if interface.reinjection is not None else 0.0
        out["piston_excursion_m"] = [interface.min_displacement, interface.max_displacement]
    periods = [p for p in (maker_period(m) for m in scene.wave_maker) if p]
    if scene.drain and periods and simulation.time > 0:
        period = max(periods)
        count = int(simulation.time // period)
        times, volume = (np.array([0.0] + [row[k] for row in sinks.history]) for k in (0, 1))
        ends = volume[np.searchsorted(times, period * np.arange(count + 1), side="right") - 1]
        out["drained_per_wave_m2"] = [float(v) for v in np.diff(ends)]
        out["wave_period_s"] = period
    return out


def command(args) -> int:
    if args.resume is not None:
        from tidemmps.commands.resume import load_resume

        if args.scene is not None or args.out is not None or args.overwrite:
            raise SceneError("command line", "--resume", "takes the run folder only: its scene, output folder and "
                             "files are the run's own (no SCENE, --out or --overwrite)")
        scene, payload = load_resume(args.resume, args.overrides, args.threads, args.precision)
        summary = run_scene(scene, args.resume, live=args.live, progress=not args.quiet, arch=args.arch,
                            precision=args.precision, threads=args.threads, resume=payload)
    else:
        scene = load_scene(scene_path(args.scene), args.overrides)
        summary = run_scene(scene, args.out, live=args.live, progress=not args.quiet, arch=args.arch,
                            precision=args.precision, threads=args.threads, overwrite=args.overwrite)
    for rows in summary.get("block_pickup", {}).values():
        print(format_results(rows))
    water = summary.get("water")
    if water and (water["drained_m2"] or water["lost_m2"]):
        print(f"water: drained {water['drained_m2']:.4g} m^2/m (overtopping), lost {water['lost_m2']:.4g} m^2/m, "
              f"re-injected {water['reinjected_m2']:.4g} m^2/m")
    print(f"{summary['status']}: {summary['steps']} steps, {summary['sim_time_s']:.4g} s simulated in "
          f"{summary['wall_time_s']:.1f} s; recording in {summary['out_dir']}")
    return 0
