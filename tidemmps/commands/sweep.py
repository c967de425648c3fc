"""``tidemmps sweep SCENE --grid KEY=V1,V2 ... --metric NAME ...``: a grid of settings, one recorded run per point.

Each point of the grid (the product of the ``--grid`` values, on top of the ``--set`` overrides; the rerun
recording is off unless a ``--set`` turns it on) is a ``tidemmps run`` in its own process, into
``OUT/runs/<point>/``, where ``<point>`` is a hash of the ``--set`` overrides and the point's values. The named metrics
(``tidemmps.commands.metrics``) are measured from each run folder. ``OUT/sweep.csv`` gets one row per point: the
point, its grid values, how the run ended, the metrics, the run folder, and the resolved settings of the run
(every key of the scene's single tables, ``mps.*``, ``time.*``, ..., and the precision and threads it ran with).
The CSV is rewritten after every point, so a sweep that is interrupted keeps what it finished; run again with the
same ``--out``, it reruns only the points that have no row or did not end (interrupted, crashed), and measures a
metric added since from the existing run folders.

Points run in parallel: ``--workers`` processes on this machine (default: cores / ``--threads``), or on a Dask
cluster (``--scheduler ADDRESS``; each worker runs ``python -m tidemmps run`` where tidemmps is installed, into
``OUT`` as the workers see it, so ``OUT`` must be on a file system they share).
"""

from __future__ import annotations

import concurrent.futures
import csv
import hashlib
import itertools
import json
import math
import os
import subprocess
import sys
import tomllib
from pathlib import Path

from tidemmps.commands.metrics import METRICS, measure
from tidemmps.errors import SceneError
from tidemmps.scene import load_scene, scene_path
from tidemmps.scene.loader import effective_values

CSV_NAME = "sweep.csv"
FINISHED = ("completed", "stopped", "failed")  # a point whose run ended one of these ways is not rerun


def parse_grid(specs: list[str]) -> dict[str, list[str]]:
    """{key: [value texts]} from ``KEY=V1,V2,...`` strings (a value with a comma inside brackets stays whole)."""
    grid: dict[str, list[str]] = {}
    for spec in specs:
        key, separator, values = spec.partition("=")
        key = key.strip()
        parts = _split_values(values)
        if not separator or not key or not parts or any(not v for v in parts):
            raise SceneError("--grid", key or spec, f"{spec!r} is not of the form table.key=value1,value2,...")
        if key in grid:
            raise SceneError("--grid", key, "given twice")
        grid[key] = parts
    if not grid:
        raise SceneError("--grid", "", "give at least one --grid table.key=value1,value2,...")
    return grid


def _split_values(text: str) -> list[str]:
    parts, depth, current = [], 0, ""
    for char in text:
        depth += char in "[{"
        depth -= char in "]}"
        if char == "," and depth == 0:
            parts.append(current.strip())
            current = ""
        else:
            current += char
    parts.append(current.strip())
    return parts


def grid_points(grid: dict[str, list[str]]) -> list[dict[str, str]]:
    """Every combination of the grid's values, in the order the keys and values were given."""
    return [dict(zip(grid, values)) for values in itertools.product(*grid.values())]


def point_id(point: dict[str, str], base: list[str] = ()) -> str:
    """A stable name for a point: the first 12 hex digits of the SHA-1 of the ``--set`` overrides and the point's
    sorted values (a sweep rerun with other ``--set`` values into the same folder reruns every point)."""
    text = "\n".join([*base, "--", *(f"{k}={point[k]}" for k in sorted(point))])
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def point_overrides(base: list[str], point: dict[str, str]) -> list[str]:
    return ["output.rerun=false", *base, *(f"{k}={v}" for k, v in point.items())]


def run_point(scene: str, overrides: list[str], run_dir: str, metrics: list[str], threads: int,
              precision: str) -> dict:
    """Run one point in its own process (``python -m tidemmps run``) and measure it: the row of ``sweep.csv``.

    Importable by Dask workers; everything it needs is in its arguments."""
    command = [sys.executable, "-m", "tidemmps", "run", scene, "--out", run_dir, "--overwrite", "--quiet",
               "--threads", str(threads), "--precision", precision]
    for override in overrides:
        command += ["--set", override]
    folder = Path(run_dir)
    summary = folder / "run.json"
    summary.unlink(missing_ok=True)  # an earlier attempt's summary must not stand for this one
    done = subprocess.run(command, capture_output=True, text=True)
    row = {"exit_status": done.returncode, "run_dir": str(folder)}
    if summary.is_file():
        info = json.loads(summary.read_text())
        row["status"] = info["status"].split(":")[0]
        row["message"] = info["status"].partition(": ")[2]
        row["precision"] = info.get("precision", precision)
    else:
        row["status"] = "crashed"
        lines = (done.stderr or done.stdout).strip().splitlines()
        row["message"] = lines[-1] if lines else f"exit status {done.returncode}"
    row["threads"] = threads
    row.update(measure(folder, metrics) if row["status"] != "crashed" else {m: math.nan for m in metrics})
    row.update(resolved_settings(folder))
    return row


def resolved_settings(run_dir: Path) -> dict[str, object]:
    """``table.key`` → value for every key of the resolved scene's single tables (not its arrays of tables); a key
    left unset there (its default depends on another key, e.g. ``mps.density_oscillation_time``) is given the value
    the run used, its table's ``effective_KEY``."""
    path = Path(run_dir) / "scene.resolved.toml"
    if not path.is_file():
        return {}
    data = tomllib.loads(path.read_text())
    flat = {}
    for table, content in data.items():
        if isinstance(content, dict):
            for key, value in content.items():
                if not isinstance(value, (dict, list)):
                    flat[f"{table}.{key}"] = value
    try:
        scene = load_scene(path)
    except SceneError:  # a folder of another version's scene: its keys as written
        return flat
    for table in data:
        for key, value in effective_values(getattr(scene, table, None)).items():
            flat.setdefault(f"{table}.{key}", value)
    return flat


def read_rows(path: Path) -> dict[str, dict]:
    """{point: row} of an earlier ``sweep.csv``; empty if there is none."""
    if not path.is_file():
        return {}
    with path.open(newline="") as handle:
        return {row["point"]: row for row in csv.DictReader(handle)}


def write_rows(path: Path, rows: list[dict], first: list[str]) -> None:
    """All rows to ``path`` atomically (write, fsync, rename): ``first`` columns, then the rest sorted."""
    columns = list(first) + sorted({k for row in rows for k in row} - set(first))
    temporary = path.with_suffix(".csv.tmp")
    with temporary.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, columns, restval="")
        writer.writeheader()
        writer.writerows(rows)
        handle.flush()
        os.fsync(handle.fileno())
    os.replace(temporary, path)


def sweep(scene: str, grid: dict[str, list[str]], metrics: list[str], out_dir: Path, *, base: list[str] = (),
          workers: int = 0, threads: int = 1, precision: str = "f64", scheduler: str | None = None,
          report=print) -> list[dict]:
    """Run the grid (the points that an earlier sweep into ``out_dir`` did not finish) and return every row."""
    unknown = [m for m in metrics if m not in METRICS]
    if unknown:
        raise SceneError("--metric", unknown[0], f"unknown metric; choose from {', '.join(METRICS)}")
    if not metrics:
        raise SceneError("--metric", "", f"give at least one --metric, from {', '.join(METRICS)}")
    source = scene_path(scene)
    named = {point_id(point, base): point for point in grid_points(grid)}  # in the grid's order
    overrides = {name: point_overrides(list(base), point) for name, point in named.items()}
    for name in named:  # a bad key or value is refused before anything runs
        load_scene(source, overrides[name])
    out_dir = Path(out_dir)
    try:
        (out_dir / "runs").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SceneError(str(out_dir), "", f"cannot create the output folder ({exc.strerror or exc})") from None
    csv_path = out_dir / CSV_NAME
    earlier = read_rows(csv_path)
    first = ["point", *grid, "status", "exit_status", "message", *metrics, "run_dir"]
    rows: dict[str, dict] = {}
    pending = []
    for name in named:
        row = earlier.get(name)
        if row is not None and row.get("status") in FINISHED:
            missing = [m for m in metrics if row.get(m, "") == ""]
            if missing:
                row.update(measure(Path(row["run_dir"]), missing))
            rows[name] = row
        else:
            pending.append(name)
    report(f"sweep: {len(named)} points, {len(named) - len(pending)} done before, {len(pending)} to run")
    jobs = {name: (str(source), overrides[name], str(out_dir / "runs" / name), list(metrics), threads, precision)
            for name in pending}

    def finished(name: str, row: dict) -> None:
        rows[name] = {"point": name, **named[name], **row}
        write_rows(csv_path, [rows[n] for n in named if n in rows], first)
        shown = ", ".join(f"{m} {row[m]:.4g}" for m in metrics if isinstance(row.get(m), float))
        report(f"  {name} {named[name]}: {row['status']}; {shown}")

    if scheduler:
        _run_on_dask(scheduler, jobs, finished)
    else:
        count = workers or max(1, (os.cpu_count() or 1) // max(1, threads))
        with concurrent.futures.ThreadPoolExecutor(max_workers=count) as pool:  # each point is its own process
            futures = {pool.submit(run_point, *job): name for name, job in jobs.items()}
            for future in concurrent.futures.as_completed(futures):
                finished(futures[future], future.result())
    ordered = [rows[name] for name in named]
    write_rows(csv_path, ordered, first)
    return ordered


def _run_on_dask(address: str, jobs: dict, finished) -> None:
    try:
        from dask.distributed import Client, as_completed
    except ImportError:
        raise SceneError("--scheduler", address, "needs Dask: pip install 'tidemmps[sweep]'") from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError) as exc:
        raise SceneError("--scheduler", address, f"cannot reach the Dask scheduler ({exc})") from None
    with client:
        futures = {client.submit(run_point, *job, pure=False): name for name, job in jobs.items()}
        for future in as_completed(futures):
            finished(futures[future], future.result())


def command(args) -> int:
    grid = parse_grid(args.grid)
    metrics = [m for spec in args.metric for m in spec.split(",") if m]
    out_dir = args.out or Path("recordings") / f"sweep-{Path(args.scene).stem}"
    rows = sweep(args.scene, grid, metrics, out_dir, base=args.overrides, workers=args.workers,
                 threads=args.threads, precision=args.precision, scheduler=args.scheduler)
    bad = [r for r in rows if r["status"] != "completed"]
    print(f"sweep: {len(rows)} points in {out_dir / CSV_NAME}" + (f"; {len(bad)} did not complete" if bad else ""))
    return 0
