"""``tidemmps bench --suite waves``: the Boussinesq model's speed, its tridiagonal solvers, and its cost beside MPS.

- cell-steps per second of ``regular_waves_flat`` resampled to 10³, 10⁴ and 10⁵ cells (same physics, finer Δx),
  with each tridiagonal solver;
- one momentum solve at 10⁴ unknowns: LAPACK ``dgttrs`` on the factors (the default), SciPy ``solve_banded``
  (refactoring every call), the serial Taichi Thomas kernel;
- the offshore grid of the flume template (docs/physics.md §10: 30 m at Δx = 5 cm, h₀ = 0.6 m) against the MPS
  step measured in the same run.

Timing starts after warm-up steps (the Taichi kernel compiles on its first call).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from tidemmps.boussinesq.tridiagonal import LapackTridiagonal, TaichiTridiagonal
from tidemmps.commands.tables import write_csv
from tidemmps.scene import builtin_scene_path, load_scene
from tidemmps.scene.wave_model import wave_model

WARMUP_STEPS = 20
FLUME_LENGTH, FLUME_CELL, FLUME_DEPTH = 30.0, 0.05, 0.6


def _scene(overrides):
    """The shipped ``regular_waves_flat`` scene with ``--set``-style overrides."""
    return load_scene(builtin_scene_path("regular_waves_flat"), overrides)


def _timed_steps(solver, steps: int) -> float:
    """Wall time [s] of ``steps`` steps after WARMUP_STEPS untimed ones."""
    for _ in range(WARMUP_STEPS):
        solver.step()
    start = time.perf_counter()
    for _ in range(steps):
        solver.step()
    return time.perf_counter() - start


def bench_wave_steps(cells: int, steps: int, tridiagonal: str) -> dict:
    scene = _scene([f"boussinesq.cell_size={52.0 / cells}", f"boussinesq.tridiagonal=\"{tridiagonal}\""])
    solver = wave_model(scene)
    wall = _timed_steps(solver, steps)
    return {"cells": solver.grid.cells, "tridiagonal": tridiagonal, "steps": steps, "wall_time_s": wall,
            "us_per_step": 1e6 * wall / steps, "cell_steps_per_s": solver.grid.cells * steps / wall}


def bench_tridiagonal(unknowns: int = 10_000, repeats: int = 200) -> list[dict]:
    """Time per solve of the momentum matrix of ``regular_waves_flat`` at ``unknowns`` + 1 cells."""
    from scipy.linalg import solve_banded

    solver = wave_model(_scene([f"boussinesq.cell_size={52.0 / (unknowns + 1)}"]))
    lower, diagonal, upper = solver.momentum_matrix()
    rhs = np.random.default_rng(0).standard_normal(len(diagonal))
    lapack, taichi = LapackTridiagonal(lower, diagonal, upper), TaichiTridiagonal(lower, diagonal, upper)
    bands = np.zeros((3, len(diagonal)))
    bands[0, 1:], bands[1], bands[2, :-1] = upper, diagonal, lower
    reference = lapack.solve(rhs)
    candidates = {"lapack dgttrs (factored once)": lapack.solve,
                  "scipy solve_banded (factors every call)": lambda b: solve_banded((1, 1), bands, b),
                  "taichi thomas kernel (serial)": taichi.solve}
    rows = []
    for name, solve in candidates.items():
        for _ in range(5):
            solve(rhs)
        start = time.perf_counter()
        for _ in range(repeats):
            x = solve(rhs)
        per_solve = (time.perf_counter() - start) / repeats
        rows.append({"solver": name, "unknowns": len(diagonal), "us_per_solve": 1e6 * per_solve,
                     "max_difference_vs_lapack": float(np.max(np.abs(x - reference)) / np.max(np.abs(reference)))})
    base = rows[0]["us_per_solve"]
    for row in rows:
        row["time_ratio_vs_lapack"] = row["us_per_solve"] / base
    return rows


def bench_flume_share(mps_ms_per_step: float, mps_dt: float, steps: int) -> dict:
    """The flume template's offshore grid: its step time, and its cost per MPS step when it advances with its own
    Δt (one wave step per Δt_B / Δt_MPS MPS steps) and, as an upper bound, with one wave step per MPS step."""
    scene = _scene([f"boussinesq.x_max={FLUME_LENGTH}", f"boussinesq.cell_size={FLUME_CELL}",
                    f"boussinesq.depth={FLUME_DEPTH}", "boussinesq.sponge_left=8.0", "boussinesq.sponge_right=0.0",
                    "wave_maker[0].x=12.0", "wave_maker[0].height=0.15",
                    *(f"probe[{i}].x={20.0 + 2.0 * i}" for i in range(4))])
    solver = wave_model(scene)
    ms_per_step = 1e3 * _timed_steps(solver, steps) / steps
    per_mps_step = ms_per_step * min(1.0, mps_dt / solver.dt)
    return {"cells": solver.grid.cells, "wave_dt_s": solver.dt, "wave_ms_per_step": ms_per_step,
            "mps_ms_per_step": mps_ms_per_step, "mps_dt_s": mps_dt,
            "share_own_dt": per_mps_step / mps_ms_per_step, "share_one_step_per_mps_step": ms_per_step / mps_ms_per_step}


def run_waves_suite(out_dir: Path, steps: int, baseline: dict) -> list[Path]:
    wave_steps = max(200, 10 * steps)
    rows = []
    for cells in (1_000, 10_000, 100_000):
        for tridiagonal in ("lapack", "taichi"):
            row = bench_wave_steps(cells, wave_steps if cells < 100_000 else wave_steps // 10, tridiagonal)
            rows.append(row)
            print(f"Boussinesq {row['cells']} cells ({tridiagonal}): {row['us_per_step']:.0f} us per step, "
                  f"{row['cell_steps_per_s']:.3g} cell-steps/s", flush=True)
    solves = bench_tridiagonal()
    for s in solves:
        print(f"tridiagonal {s['unknowns']} unknowns, {s['solver']}: {s['us_per_solve']:.0f} us "
              f"({s['time_ratio_vs_lapack']:.2f}x lapack, difference {s['max_difference_vs_lapack']:.1e})")
    share = bench_flume_share(baseline["ms_per_step"], baseline["dt_s"], wave_steps)
    share["mps_baseline_resolution"] = baseline["resolution"]
    print(f"flume offshore grid ({share['cells']} cells, dt {share['wave_dt_s']:.3g} s): "
          f"{share['wave_ms_per_step']:.3f} ms per wave step = {100 * share['share_own_dt']:.3f} % of the MPS step "
          f"at L/{baseline['resolution']} ({baseline['ms_per_step']:.1f} ms, dt {baseline['dt_s']:.2g} s) with its "
          f"own dt, {100 * share['share_one_step_per_mps_step']:.2f} % with one wave step per MPS step", flush=True)
    return [write_csv(out_dir / "bench_waves.csv", rows), write_csv(out_dir / "bench_tridiagonal.csv", solves),
            write_csv(out_dir / "bench_waves_flume.csv", [share]), waves_chart(out_dir / "bench_waves.png", rows)]


def waves_chart(path: Path, rows: list[dict]) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for solver in ("lapack", "taichi"):
        mine = [r for r in rows if r["tridiagonal"] == solver]
        ax.loglog([r["cells"] for r in mine], [r["cell_steps_per_s"] for r in mine], "o-", label=solver)
    ax.set(xlabel="cells", ylabel="cell-steps per second", title="Boussinesq model throughput")
    ax.legend(title="tridiagonal solver")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
