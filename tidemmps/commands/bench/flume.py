"""``tidemmps bench --suite flume``: where the time of a step of the 2008 flume goes (``scenes/caisson_mound_blocks``).

For each water spacing l0 (2 cm: the default setting; 1 cm: the documented one, at its Δt = 1 ms), the shipped
scene is built, run past the blocks' release and the water's start (``WARMUP_TIME``), and then ``steps`` loop steps
are timed, with the recordings of a real run (HDF5 and rerun, into a temporary folder) attached. Each stage's
``advance`` is timed, the MPS stage split into its pressure solve (the PPE) and the rest; the output callbacks are
timed as the recording. The wall time per wave period follows from the steps the loop takes per period.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from tidemmps.commands.tables import write_csv
from tidemmps.recorders import open_recorders
from tidemmps.scene import load_scene
from tidemmps.scene.build import build_simulation
from tidemmps.scene.builtin import builtin_scene_path
from tidemmps.scene.geometry import particle_set
from tidemmps.scene.run_info import run_info
from tidemmps.scene.waves import maker_period
from tidemmps.simulation import add_output

SCENE = "caisson_mound_blocks"
WARMUP_TIME = 0.6  # [s] past the blocks' release (0.5 s); the kernels compiled
SETTINGS = {0.02: [], 0.01: ["mps.particle_spacing=0.01", "time.dt=1e-3"]}  # the scene's two documented settings
# stage name -> the share's column
SHARES = {"fluid": "mps", "waves": "boussinesq", "waves_fluid": "coupling", "fluid_blocks": "coupling",
          "blocks": "dem"}


class _Timed:
    """Wraps a callable and sums the wall time spent in it."""

    def __init__(self, fn):
        self.fn, self.seconds = fn, 0.0

    def __call__(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - start


def bench_flume(spacing: float, steps: int) -> dict:
    scene = load_scene(builtin_scene_path(SCENE), SETTINGS.get(spacing, [f"mps.particle_spacing={spacing}"]))
    particles = particle_set(scene)
    sim = build_simulation(scene, particles)
    with tempfile.TemporaryDirectory() as folder:
        recorders = open_recorders(Path(folder), run_info(scene, particles, sim), rerun=True, hdf5=True)
        first_output = len(sim.callbacks)
        add_output(sim, recorders, scene.output.interval)
        try:
            while sim.time < WARMUP_TIME:
                sim.step()
            stages = {stage.name: _Timed(stage.advance) for stage in sim.stages}
            for stage in sim.stages:
                stage.advance = stages[stage.name]
            fluid = sim.stage("fluid")
            ppe = _Timed(fluid.pressure_solver.solve)
            fluid.pressure_solver.solve = ppe
            output = [_Timed(callback) for _, callback in sim.callbacks[first_output:]]  # what add_output added
            sim.callbacks[first_output:] = [(schedule, timed) for (schedule, _), timed
                                            in zip(sim.callbacks[first_output:], output)]
            t0, start = sim.time, time.perf_counter()
            for _ in range(steps):
                sim.step()
            wall = time.perf_counter() - start
            simulated = sim.time - t0
        finally:
            sim.finish("completed")
            recorders.close("completed")
    period = max(maker_period(maker) for maker in scene.wave_maker)
    row = {"l0_m": spacing, "dt_max_s": scene.time.dt, "fluid_particles": fluid.counts()["fluid"],
           "particles": fluid.state.count, "steps": steps, "sim_time_s": simulated,
           "ms_per_step": 1e3 * wall / steps, "wall_s_per_wave_period": wall * period / simulated}
    shares = dict.fromkeys(["mps", "ppe", "dem", "coupling", "boussinesq", "recording"], 0.0)
    for name, timed in stages.items():
        shares[SHARES.get(name, "mps")] += timed.seconds
    shares["mps"] -= ppe.seconds
    shares["ppe"] = ppe.seconds
    shares["recording"] = sum(timed.seconds for timed in output)
    row.update({f"share_{key}": value / wall for key, value in shares.items()})
    row["share_other"] = 1.0 - sum(value / wall for value in shares.values())
    return row


def run_flume_suite(out_dir: Path, spacings, steps: int) -> list[Path]:
    rows = []
    for spacing in spacings:
        row = bench_flume(spacing, steps)
        rows.append(row)
        shares = ", ".join(f"{key[6:]} {100 * value:.1f} %" for key, value in row.items() if key.startswith("share_"))
        print(f"flume at l0 = {spacing:g} m ({row['particles']} MPS particles): {row['ms_per_step']:.1f} ms per step, "
              f"{row['wall_s_per_wave_period'] / 60:.1f} min per wave period; {shares}")
    return [write_csv(out_dir / "bench_flume.csv", rows), flume_chart(out_dir / "bench_flume.png", rows)]


def flume_chart(path: Path, rows: list[dict]) -> Path:
    """One stacked bar per spacing: the shares of a step, labelled with ms per step and minutes per wave period."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [key for key in rows[0] if key.startswith("share_")]
    fig, ax = plt.subplots(figsize=(6, 4.5))
    labels = [f"l0 = {r['l0_m'] * 100:g} cm\n{r['ms_per_step']:.0f} ms/step\n"
              f"{r['wall_s_per_wave_period'] / 60:.1f} min/period" for r in rows]
    bottom = [0.0] * len(rows)
    for key in keys:
        values = [100 * r[key] for r in rows]
        ax.bar(labels, values, bottom=bottom, label=key[6:])
        bottom = [b + v for b, v in zip(bottom, values)]
    ax.set(ylabel="share of a step [%]", title="caisson_mound_blocks: where a step goes")
    ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
