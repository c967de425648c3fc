"""The examples of README.md and docs/*.md run as written.

Python: the probe and the stage of docs/architecture.md ("one file and one registration"), and the reading examples
of docs/output.md (``RunFile``, the h5py line, ``RrdReader``) on a real recorded dam break. Every fenced ```python
block of the documents must be one of these (``test_every_python_block_is_run_here``).

Shell, which examples run (``shell_examples``):

- Documents: README.md and docs/*.md, not docs/validation/ (measurement records: their commands are the
  measurements, minutes to hours each).
- Fenced blocks marked ```bash, ```sh, ```shell or ```console (in a console block only the lines after a ``$ ``
  prompt). A trailing backslash joins lines, ``#`` starts a comment, ``&&`` separates commands. Each command must be
  a ``tidemmps`` command, a ``pip install`` (skipped: the package under test is installed already) or a
  ``python -m pytest`` (skipped: the test suite itself); anything else fails the extraction, so that a new kind of
  example gets its rule here.
- A command is not run when a comment ``# not run by the docs test: <reason>`` ends its line or stands on the line
  above it; the reason stands in the doc beside the command.
- Inline code spans outside fenced blocks that are a ``tidemmps`` command with at least one argument and no
  placeholder: no ``...`` or ``…``, no ``|``, no ``[-`` or ``[`` + capital (the optional parts of a synopsis) and no
  word in capitals (SCENE, RUN, DIR, SWEEP.csv). A bare ``tidemmps check`` names a command and is no example.
  ``INLINE_NOT_RUN`` lists the spans that are not run, with the reason (a span has no room for the marker).
- Inline ``--set KEY=VALUE ...`` spans (not the placeholder ``table.key=value``) are checked with
  ``tidemmps check SCENE <span>``: SCENE is the ``scenes/<name>.toml`` of the table row the span stands in, else
  the default scene.

How they run: in document order (README.md, then docs/*.md by name) in one temporary working directory, so that
recordings land there and a command reading an earlier one's output (``tidemmps validate recordings/...``) finds it;
each as ``python -m tidemmps ...`` in its own process, with ``TIDEMMPS_MAX_STEPS=3`` (a run stops after three steps
with status "stopped: ..."). A command identical to one already run is not run again, and a ``tidemmps run`` of a
scene that an earlier example ran into its default folder (no ``--out``, no ``--resume``), with nothing but
``--set`` values after the scene, is checked instead (``tidemmps check SCENE --set ...``: its keys and values are
validated and its particles built; three more steps of a scene already stepped cost a Taichi start and compile, ~10
s each, and test nothing the first run did not). A repository file a command names
(``docs/charts/still_tank_sweep.csv``, ``scenes/dam_break.toml``) is copied to the same relative path first, so what
the command writes beside it stays in the temporary directory. Each must exit 0 without a traceback.
"""

import os
import re
import shlex
import shutil
import subprocess
import sys
import types
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import REPO, build_scene
from tidemmps.contract.frames import ParticleFrame, Snapshot
from tidemmps.contract.kinds import FLUID, WALL
from tidemmps.diagnostics.probes import ProbeContext
from tidemmps.scene.builtin import DEFAULT_SCENE

DOCUMENTS = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
SHELL_LANGUAGES = {"bash", "sh", "shell", "console"}
NOT_RUN = "# not run by the docs test:"
MAX_STEPS = "3"
FENCE = re.compile(r"^```([\w-]*)[^\n]*\n(.*?)^```[ \t]*$", re.M | re.S)
SPAN = re.compile(r"(?<!`)`([^`]+)`(?!`)")
PLACEHOLDER = re.compile(r"\.\.\.|…|\||\[-|\[[A-Z]|\b[A-Z]{2,}\b")
SCENE_IN_ROW = re.compile(r"scenes/([\w-]+)\.toml")
# inline spans that are complete commands but are not run: the span -> why
INLINE_NOT_RUN = {
    "tidemmps run --threads 2":
        "the README's first command (the default scene, three steps) with the thread count that the resume tests "
        "pass already",
    "tidemmps bench --suite flume --steps 300 --threads 2":
        "minutes: bench runs the flume 0.6 s past the blocks' release at l0 = 2 and 1 cm before it times its steps "
        "(TIDEMMPS_MAX_STEPS does not shorten it)",
    "tidemmps sweep dam_break --grid mps.particle_spacing=0.00365,0.001825 --grid time.dt=0.0003,0.00015,0.000075 "
    "--metric dam_break_front_error,dam_break_height_error,wall_time_s":
        "how the shipped charts were made: six more runs (12 s on 2 cores) where the fenced example of docs/sweeps.md "
        "runs tidemmps sweep already",
}
# the fenced python blocks: a block holding one of these names is run by the test named beside it
PYTHON_EXAMPLES = {
    "ParticleCountProbe": "test_the_probe_example_counts_the_water_in_its_box",
    "FluidKineticEnergy": "test_the_stage_example_reports_the_kinetic_energy_of_a_collapsing_column",
    "RunFile": "test_the_output_reading_example_runs_on_the_dam_break",
    "RrdReader": "test_the_rerun_reading_example_lists_the_entities",
}


@dataclass(frozen=True)
class ShellExample:
    where: str  # "docs/flume.md:23"
    text: str  # the command as the doc gives it, whitespace normalised
    argv: tuple[str, ...] = ()  # the arguments after `tidemmps`; empty when skipped
    skipped: str = ""  # why it is not run


def python_blocks(doc: str | Path) -> list[str]:
    path = doc if isinstance(doc, Path) else REPO / "docs" / doc
    return [code for language, code in FENCE.findall(path.read_text(encoding="utf-8")) if language == "python"]


def module_from(code: str) -> types.ModuleType:
    module = types.ModuleType("docs_example")
    exec(compile(code, "docs_example", "exec"), module.__dict__)
    return module


def _line_of(text: str, offset: int) -> int:
    return text.count("\n", 0, offset) + 1


def _commands_of(line: str) -> list[list[str]]:
    """The words of each command of a shell line: ``#`` comments dropped, ``&&`` between commands."""
    lexer = shlex.shlex(line, posix=True, punctuation_chars=True)
    lexer.whitespace_split = True
    commands: list[list[str]] = [[]]
    for token in lexer:
        if token == "&&":
            commands.append([])
        else:
            commands[-1].append(token)
    return [words for words in commands if words]


def _fenced_commands(doc: str, text: str) -> list[ShellExample]:
    examples = []
    for fence in FENCE.finditer(text):
        language, body = fence.group(1), fence.group(2)
        if language not in SHELL_LANGUAGES:
            continue
        first_line = _line_of(text, fence.start(2))
        lines = body.split("\n")
        index, marked = 0, ""
        while index < len(lines):
            start, line = index, lines[index]
            while line.endswith("\\") and index + 1 < len(lines):
                index += 1
                line = line[:-1] + " " + lines[index]
            index += 1
            where = f"{doc}:{first_line + start}"
            if language == "console":
                if not line.startswith("$ "):
                    continue  # the output of the command above
                line = line[2:]
            if line.lstrip().startswith("#"):
                if NOT_RUN in line:
                    marked = line.split(NOT_RUN, 1)[1].strip()  # for the command below
                continue
            if NOT_RUN in line or marked:
                command, reason = line.split(NOT_RUN, 1) if NOT_RUN in line else (line, marked)
                examples.append(ShellExample(where, " ".join(command.split("#")[0].split()), skipped=reason.strip()))
                marked = ""
                continue
            for words in _commands_of(line):
                command = " ".join(words)
                if words[:2] == ["pip", "install"]:
                    examples.append(ShellExample(where, command, skipped="pip install: the package is installed"))
                elif words[:3] == ["python", "-m", "pytest"]:
                    examples.append(ShellExample(where, command, skipped="the test suite itself"))
                elif words[0] == "tidemmps":
                    examples.append(ShellExample(where, command, tuple(words[1:])))
                else:
                    raise AssertionError(f"{where}: no rule for the shell example {command!r} (tests/unit/"
                                         "test_docs_examples.py: run it, skip it with a reason, or mark it in the "
                                         f"doc with {NOT_RUN!r})")
    return examples


def _inline_commands(doc: str, text: str) -> list[ShellExample]:
    prose = FENCE.sub(lambda fence: "\n" * fence.group(0).count("\n"), text)  # keeps the line numbers
    examples = []
    for span in SPAN.finditer(prose):
        code = span.group(1)
        if "\n\n" in code:
            continue
        words = code.split()
        where = f"{doc}:{_line_of(prose, span.start())}"
        joined = " ".join(words)
        if words[0] == "tidemmps" and len(words) > 2 and not PLACEHOLDER.search(joined):
            if joined in INLINE_NOT_RUN:
                examples.append(ShellExample(where, joined, skipped=INLINE_NOT_RUN[joined]))
            else:
                examples.append(ShellExample(where, joined, tuple(shlex.split(joined)[1:])))
        elif words[0] == "--set" and len(words) > 1 and "=" in words[1] and "table.key" not in joined:
            row = prose[prose.rfind("\n", 0, span.start()) + 1:prose.find("\n", span.start())]
            scene = SCENE_IN_ROW.search(row) if row.lstrip().startswith("|") else None
            scene_name = scene.group(1) if scene else DEFAULT_SCENE
            examples.append(ShellExample(where, f"tidemmps check {scene_name} {joined}",
                                         ("check", scene_name, *shlex.split(joined))))
    return examples


def shell_examples() -> list[ShellExample]:
    """Every shell example of the documents in document order, by the rule of the module docstring."""
    examples = []
    for path in DOCUMENTS:
        doc, text = str(path.relative_to(REPO)), path.read_text(encoding="utf-8")
        found = _fenced_commands(doc, text) + _inline_commands(doc, text)
        examples += sorted(found, key=lambda example: int(example.where.rsplit(":", 1)[1]))  # stable: by line
    return examples


def test_the_shell_examples_are_found_by_the_rule():
    examples = shell_examples()
    texts = [example.text for example in examples]
    assert "tidemmps run" in texts  # the README's first line, after its pip install
    assert f"tidemmps check {DEFAULT_SCENE} --set mps.particle_spacing=0.01" in texts  # a README --set span
    assert "tidemmps check block_drop --set dem.alpha_cn=0.1 --set dem.alpha_kn=1" in texts  # from its table row
    assert "tidemmps check" not in texts and not any("RUN" in text for text in texts)  # names and synopses
    assert not any(PLACEHOLDER.search(" ".join(example.argv)) for example in examples)  # fenced ones neither
    for span in INLINE_NOT_RUN:  # the exceptions are still in the docs
        assert span in texts, f"INLINE_NOT_RUN: {span!r} is in no document any more"


def run_or_check(argv: tuple[str, ...], scenes_run: set[str]) -> tuple[str, ...]:
    """What the docs test executes for the example ``argv`` (the module docstring's rule): a ``run`` of a scene in
    ``scenes_run`` with only ``--set`` values after it becomes ``check`` of the same; a ``run`` that writes the
    scene's default folder (no ``--out``, no ``--resume``) adds its scene, so that a later example reading that
    folder finds it written."""
    if argv[:1] != ("run",):
        return argv
    rest = argv[1:]
    scene, options = (rest[0], rest[1:]) if rest and not rest[0].startswith("-") else (DEFAULT_SCENE, rest)
    only_sets = options and all(word == "--set" for word in options[::2]) and len(options) % 2 == 0
    if scene in scenes_run and only_sets:
        return ("check", scene, *options)
    if not {"--out", "--resume"} & set(options):
        scenes_run.add(scene)
    return argv


def test_a_second_run_of_a_scene_with_other_values_is_a_check():
    scenes = set()
    assert run_or_check(("run",), scenes) == ("run",) and scenes == {DEFAULT_SCENE}
    assert run_or_check(("run", DEFAULT_SCENE, "--set", "a.b=1"), scenes) == ("check", DEFAULT_SCENE, "--set", "a.b=1")
    assert run_or_check(("run", "dam_break", "--out", "x"), scenes) == ("run", "dam_break", "--out", "x")
    assert run_or_check(("run", "dam_break", "--out", "y"), scenes)[0] == "run"  # another example may read its out
    assert run_or_check(("run", "--resume", "x"), scenes)[0] == "run"
    assert scenes == {DEFAULT_SCENE}  # neither --out nor --resume writes the scene's default folder
    assert run_or_check(("run", "dam_break", "--set", "c.d=2"), scenes)[0] == "run"  # its first default folder
    assert run_or_check(("run", "dam_break", "--set", "c.d=3"), scenes) == ("check", "dam_break", "--set", "c.d=3")
    assert run_or_check(("run", "block_drop", "--set", "c.d=2"), scenes)[0] == "run"  # its first run


@pytest.mark.slow
def test_every_shell_example_runs_as_written(tmp_path):
    env = dict(os.environ, TIDEMMPS_MAX_STEPS=MAX_STEPS)
    done, scenes_run, failures = set(), set(), []
    for example in shell_examples():
        if example.skipped or example.argv in done:
            continue
        done.add(example.argv)
        argv = run_or_check(example.argv, scenes_run)
        for word in argv:
            named = REPO / word
            if not Path(word).is_absolute() and named.is_file() and not (tmp_path / word).exists():
                (tmp_path / word).parent.mkdir(parents=True, exist_ok=True)
                shutil.copy2(named, tmp_path / word)
        result = subprocess.run([sys.executable, "-m", "tidemmps", *argv], cwd=tmp_path, env=env,
                                capture_output=True, text=True, timeout=600)
        output = result.stdout + result.stderr
        if result.returncode != 0 or "Traceback" in output:
            failures.append(f"{example.where}: {example.text}\n  exit {result.returncode}\n  "
                            + "\n  ".join(output.strip().splitlines()[-8:]))
    assert done, "no shell example found"
    assert not failures, "doc examples that fail:\n" + "\n".join(failures)


def test_every_python_block_is_run_here():
    assert all(test in globals() for test in PYTHON_EXAMPLES.values())
    for path in DOCUMENTS:
        for block in python_blocks(path):
            names = [name for name in PYTHON_EXAMPLES if name in block]
            assert names, f"{path.relative_to(REPO)}: a python block that no test runs:\n{block[:300]}"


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
    """A short run of the dam break (the scene docs/output.md reads), with both recordings."""
    from tidemmps.commands.run import run_scene
    from tidemmps.scene import builtin_scene_path, load_scene

    out = tmp_path_factory.mktemp("docs") / "dam_break"
    scene = load_scene(builtin_scene_path("dam_break"), ["time.stop=0.004", "mps.particle_spacing=0.0073"])
    run_scene(scene, out, progress=False, threads=2)
    return out


def test_the_output_reading_example_runs_on_the_dam_break(dam_break_run, capsys):
    (reading,) = [block for block in python_blocks("output.md") if "RunFile" in block]
    exec(compile(reading, "docs/output.md", "exec"), {"run_dir": dam_break_run})
    printed = capsys.readouterr().out.split()
    assert printed[:2] == ["completed", "Pa"]


def test_the_h5py_line_reads_the_probe(dam_break_run):
    import h5py

    (line,) = [span for span in SPAN.findall((REPO / "docs" / "output.md").read_text(encoding="utf-8"))
               if span.startswith("h5py.File(")]
    pressure = eval(line, {"h5py": h5py, "run_dir": dam_break_run})
    with h5py.File(dam_break_run / "run.h5") as run:
        assert pressure.shape == (len(run["time"]),)


def test_the_rerun_reading_example_lists_the_entities(dam_break_run, monkeypatch):
    (reading,) = [block for block in python_blocks("output.md") if "RrdReader" in block]
    monkeypatch.chdir(dam_break_run)  # it opens "run.rrd"
    namespace: dict = {}
    exec(compile(reading, "docs/output.md", "exec"), namespace)
    entities = namespace["reader"].store().schema().entity_paths()
    assert "/world/fluid" in entities and "/probes/p_left_wall" in entities


def test_the_scene_reference_lists_every_key_of_every_table():
    from tidemmps.scene.schema import LIST_VARIANTS, PLAIN_LISTS

    reference = (REPO / "docs" / "scene_reference.md").read_text(encoding="utf-8")
    tables = [(f'[[{key}]] kind="{kind}"', model) for key, variants in LIST_VARIANTS.items()
              for kind, model in variants.items()]
    tables += [(f"[[{key}]]", model) for key, model in PLAIN_LISTS.items()]
    missing = [f"{table} {key}" for table, model in tables for key in model.model_fields
               if f"| {table} | `{key}` |" not in reference]
    assert not missing, f"keys missing from docs/scene_reference.md: {missing}"
