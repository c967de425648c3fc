"""A CLI that introduces itself (issue 16): ``--version``, ``scenes``, built-in scenes by name, no Taichi banner
without ``--verbose``, ``run`` saying what it built before it steps, the architecture that really ran in
``run.json``, ``view`` without a display, and the step limit the docs test uses."""

import json

from tests.unit.test_cli_and_recordings import tidemmps
from tidemmps.scene.builtin import builtin_scene_names
from tidemmps.version import __version__


def test_version():
    result = tidemmps("--version")
    assert result.returncode == 0 and result.stdout.strip() == f"tidemmps {__version__}"


def test_scenes_lists_every_builtin_scene_with_its_first_sentence():
    result = tidemmps("scenes")
    assert result.returncode == 0, result.stderr
    lines = result.stdout.splitlines()
    for name in builtin_scene_names():
        (line,) = [line for line in lines if line.split()[:1] == [name]]
        assert len(line.split()) > 3, line  # a description follows the name
    assert "(default)" in next(line for line in lines if line.startswith("caisson_mound_blocks"))


def test_check_prints_no_taichi_banner_unless_verbose():
    quiet = tidemmps("check", "dam_break")
    assert quiet.returncode == 0 and "[Taichi]" not in quiet.stdout + quiet.stderr
    assert quiet.stdout.startswith("scene dam_break: valid")


def test_run_introduces_itself_and_records_the_architecture_that_ran(tmp_path):
    # There is no CUDA here: Taichi falls back to the CPU, and the run says so instead of recording "cuda".
    result = tidemmps("run", "dam_break_block", "--arch", "cuda", "--out", tmp_path / "r", "--set",
                      "output.rerun=false", env={"TIDEMMPS_MAX_STEPS": "2"})
    assert result.returncode == 0, result.stderr
    out = result.stdout
    assert "[Taichi]" not in out + result.stderr
    assert out.startswith("scene dam_break_block: cpu, f64")
    for fact in ("particles: 600 fluid", "blocks: 1", "coupling: consistent mode", "pressure solver cg"):
        assert fact in out, fact
    assert "warning: --arch cuda is not available here: running on cpu" in out
    summary = json.loads((tmp_path / "r" / "run.json").read_text())
    assert summary["arch"] == "cpu" and summary["warnings"][0].startswith("--arch cuda is not available")
    assert summary["status"] == "stopped: TIDEMMPS_MAX_STEPS=2 steps reached" and summary["steps"] == 2


def test_verbose_shows_the_banner(tmp_path):
    result = tidemmps("run", "hydrostatic_tank", "--verbose", "--quiet", "--out", tmp_path, "--set",
                      "output.rerun=false", env={"TIDEMMPS_MAX_STEPS": "1"})
    assert result.returncode == 0, result.stderr
    assert "[Taichi] version" in result.stdout and "Starting on arch=x64" in result.stdout


def test_a_bad_step_limit_is_one_line_and_exit_2(tmp_path):
    result = tidemmps("run", "hydrostatic_tank", "--out", tmp_path, env={"TIDEMMPS_MAX_STEPS": "ten"})
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "tidemmps: environment: TIDEMMPS_MAX_STEPS: must be a whole number of steps >= 1, got 'ten'"]
    assert not any(tmp_path.iterdir())  # nothing written


def test_view_without_a_display_says_so_in_one_line(tmp_path):
    (tmp_path / "run.rrd").write_bytes(b"")
    result = tidemmps("view", tmp_path, env={"DISPLAY": "", "WAYLAND_DISPLAY": ""})
    assert result.returncode == 2
    (line,) = result.stderr.strip().splitlines()
    assert "no display" in line and "--screenshot-to" in line and "--live" in line
