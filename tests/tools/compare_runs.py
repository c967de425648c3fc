"""Bitwise regression check of the shipped scenes: run them all, then compare two sets of ``run.h5`` files.

    python tests/tools/compare_runs.py run OUT [--repo DIR]     # every shipped scene, shortened, into OUT/<scene>/
    python tests/tools/compare_runs.py compare OLD NEW          # dataset by dataset, bit for bit

``run`` uses the command line of the checkout ``--repo`` (default: this one), so the same script records a
baseline from an older commit (``git worktree add /tmp/base <commit>``) and the current tree. Runs are CPU, f64,
2 threads, without the rerun file. ``compare`` reports, per scene, every dataset that differs (with its largest
absolute difference) or exists on one side only; attributes are not compared (they hold the commit and paths).
Exit status 0 when everything is identical, 1 otherwise.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parents[2]

# Simulated time per scene [s]: long enough to reach the events each scene exists for (impact, release, contact,
# breaking), short enough that the whole set runs in a few minutes on 2 cores. A scene not listed runs to its stop.
STOP_TIME = {
    "block_in_still_water": 0.6,
    "block_stack": 2.0,
    "caisson_mound_blocks": 0.6,
    "coupled_wall": 1.0,
    "dam_break_block": 0.5,
    "hydrostatic_tank": 0.3,
    "porous_channel": 0.4,
    "porous_dam_break": 0.5,
}


def run_all(out: Path, repo: Path) -> int:
    env = {**os.environ, "PYTHONPATH": str(repo), "CI": "1", "OPENBLAS_NUM_THREADS": "1"}
    for scene in sorted((repo / "scenes").glob("*.toml")):
        overrides = ["--set", "output.rerun=false"]
        if scene.stem in STOP_TIME:
            overrides += ["--set", f"time.stop={STOP_TIME[scene.stem]}"]
        start = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "tidemmps", "run", str(scene), "--out", str(out / scene.stem),
                               "--threads", "2", "--quiet", *overrides], cwd=repo, env=env,
                              capture_output=True, text=True)
        print(f"{scene.stem:<24} exit {done.returncode}  {time.perf_counter() - start:6.1f} s  "
              f"{(done.stdout or done.stderr).strip().splitlines()[-1] if (done.stdout or done.stderr) else ''}")
    return 0


def datasets(path: Path) -> dict[str, np.ndarray]:
    import h5py

    found: dict[str, np.ndarray] = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, item: found.__setitem__(name, item[()]) if isinstance(item, h5py.Dataset) else None)
    return found


def _zeros(values: np.ndarray) -> str:
    return " (all zero)" if values.dtype.kind in "fiu" and not np.any(values) else ""


def compare(old: Path, new: Path) -> int:
    identical = True
    scenes = sorted({p.parent.name for p in old.glob("*/run.h5")} | {p.parent.name for p in new.glob("*/run.h5")})
    for scene in scenes:
        a_path, b_path = old / scene / "run.h5", new / scene / "run.h5"
        if not (a_path.is_file() and b_path.is_file()):
            print(f"{scene}: run.h5 only in {'OLD' if a_path.is_file() else 'NEW'}")
            identical = False
            continue
        a, b = datasets(a_path), datasets(b_path)
        problems = [f"  only in OLD: {k}{_zeros(a[k])}" for k in sorted(set(a) - set(b))]
        problems += [f"  only in NEW: {k}{_zeros(b[k])}" for k in sorted(set(b) - set(a))]
        for key in sorted(set(a) & set(b)):
            x, y = a[key], b[key]
            if x.shape != y.shape or x.dtype != y.dtype:
                problems.append(f"  {key}: shape/dtype {x.shape} {x.dtype} -> {y.shape} {y.dtype}")
            elif x.dtype.kind in "fc" and not np.array_equal(x.view(np.uint8), y.view(np.uint8)):
                problems.append(f"  {key}: differs, max |difference| {np.nanmax(np.abs(x - y)):.3g}")
            elif x.dtype.kind not in "fc" and not np.array_equal(x, y):
                problems.append(f"  {key}: differs")
        print(f"{scene}: {'identical' if not problems else 'DIFFERENT'} ({len(set(a) & set(b))} datasets)")
        print("\n".join(problems)) if problems else None
        identical &= not problems
    return 0 if identical else 1


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run")
    r.add_argument("out", type=Path)
    r.add_argument("--repo", type=Path, default=HERE)
    c = sub.add_parser("compare")
    c.add_argument("old", type=Path)
    c.add_argument("new", type=Path)
    args = p.parse_args()
    if args.command == "run":
        return run_all(args.out.resolve(), args.repo.resolve())
    return compare(args.old, args.new)


if __name__ == "__main__":
    raise SystemExit(main())
