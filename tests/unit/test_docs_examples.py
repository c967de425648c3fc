"""The code examples of the docs run as written: the probe and the stage of docs/architecture.md ("one file and one
registration"), and the reading example of docs/output.md on a real recorded run."""

import re
import types

import numpy as np
import pytest

from tests.conftest import REPO, build_scene
from tidemmps.contract.frames import ParticleFrame, Snapshot
from tidemmps.contract.kinds import FLUID, WALL
from tidemmps.diagnostics.probes import ProbeContext


def python_blocks(doc: str) -> list[str]:
    return re.findall(r"```python\n(.*?)```", (REPO / "docs" / doc).read_text(), flags=re.S)


def module_from(code: str) -> types.ModuleType:
    module = types.ModuleType("docs_example")
    exec(compile(code, "docs_example", "exec"), module.__dict__)
    return module


def test_the_probe_example_counts_the_water_in_its_box():
    (probe_code,) = [block for block in python_blocks("architecture.md") if "ParticleCountProbe" in block]
    example = module_from(probe_code)
    table = example.ParticleCountTable.model_validate(
        {"kind": "particle_count", "name": "inside", "x_min": 0.0, "x_max": 1.0, "z_min": 0.0, "z_max": 1.0})
    probe = example.ParticleCountProbe.from_table(table, ProbeContext(particle_spacing=0.01, floor=0.0))
    position = np.array([[0.5, 0.5], [1.5, 0.5], [0.2, 0.9], [0.5, 0.5]])
    kind = np.array([FLUID, FLUID, FLUID, WALL])
    snap = Snapshot(0, 0.0, particles=ParticleFrame(position, np.zeros_like(position), np.zeros(4), kind))
    assert probe.measure(snap).tolist() == [2.0]
    assert probe.spec().kind == "particle_count" and probe.spec().units == "1"


def test_the_stage_example_reports_the_kinetic_energy_of_a_collapsing_column():
    from tidemmps.scene.build import build_stages
    from tidemmps.simulation import Clock, Simulation

    (stage_code,) = [block for block in python_blocks("architecture.md") if "FluidKineticEnergy" in block]
    example = module_from(stage_code)
    scene = build_scene(
        domain={"x_min": 0.0, "x_max": 0.4, "z_min": 0.0, "z_max": 0.3}, mps={"particle_spacing": 0.01},
        time={"stop": 0.05, "dt": 1e-3},
        fluid=[{"kind": "box", "x_min": 0.0, "x_max": 0.1, "z_min": 0.0, "z_max": 0.2}],
        wall=[{"kind": "polyline", "points": [[0.0, 0.3], [0.0, 0.0], [0.4, 0.0], [0.4, 0.3]]}])
    stages = build_stages(scene)
    stages.append(example.FluidKineticEnergy(stages[0], scene.physics.density))
    simulation = Simulation(stages, Clock(stop=scene.time.stop, dt_max=scene.time.dt))
    energy = [simulation.step()["kinetic_energy"] for _ in range(40)]
    assert energy[0] > 0.0 and energy[-1] > 10 * energy[0]  # the column collapses: the water speeds up
    assert [spec.name for spec in simulation.statistic_specs()][-1] == "kinetic_energy"


@pytest.fixture(scope="module")
def dam_break_run(tmp_path_factory):
    from tidemmps.commands.run import run_scene
    from tidemmps.scene import builtin_scene_path, load_scene

    out = tmp_path_factory.mktemp("docs") / "dam_break"
    scene = load_scene(builtin_scene_path("dam_break"), ["time.stop=0.004", "mps.particle_spacing=0.0073",
                                                          "output.rerun=false"])
    run_scene(scene, out, progress=False, threads=2)
    return out


def test_the_output_reading_example_runs_on_the_default_scene(dam_break_run, capsys):
    (reading,) = [block for block in python_blocks("output.md") if "RunFile" in block]
    exec(compile(reading, "docs/output.md", "exec"), {"run_dir": dam_break_run})
    printed = capsys.readouterr().out.split()
    assert printed[:2] == ["completed", "Pa"]

