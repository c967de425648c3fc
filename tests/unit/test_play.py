"""``tidemmps play`` (issue 16): the off-screen window on the dam break and on a block scene (PNGs that change as
the water moves, the block outline where the recorded pose says, recordings equal to ``tidemmps run``'s for the
same steps), keys and clicks through the event handler, and the errors a user can meet."""

import matplotlib.image
import numpy as np
import pytest

from tests.conftest import TEST_THREADS, load_named_scene
from tests.tools.compare_runs import datasets
from tests.unit.test_cli_and_recordings import tidemmps
from tidemmps.commands.run import RecordedRun
from tidemmps.window.canvas import GuiCanvas
from tidemmps.window.picture import BLOCK_COLOR, SELECTED_COLOR, block_outline
from tidemmps.window.player import Player

SIZE = (640, 400)


def test_play_offscreen_draws_changing_frames_and_records_what_run_records(tmp_path):
    frames = tmp_path / "frames"
    played = tidemmps("play", "dam_break", "--offscreen", frames, "--frames", 3, "--steps-per-frame", 10,
                      "--out", tmp_path / "play", "--threads", 1, "--size", "640x400")
    assert played.returncode == 0, played.stderr
    assert "stopped: 3 frames drawn (--frames)" in played.stdout
    ran = tidemmps("run", "dam_break", "--out", tmp_path / "run", "--threads", 1, "--quiet",
                   env={"TIDEMMPS_MAX_STEPS": "30"})
    assert ran.returncode == 0, ran.stderr
    pngs = sorted(frames.glob("frame_*.png"))
    assert [p.name for p in pngs] == ["frame_0001.png", "frame_0002.png", "frame_0003.png"]
    first, last = (matplotlib.image.imread(p) for p in (pngs[0], pngs[-1]))
    assert first.shape[:2] == (400, 640)
    assert np.mean(np.any(first != last, axis=-1)) > 0.002  # the column has started to fall
    a, b = datasets(tmp_path / "play" / "run.h5"), datasets(tmp_path / "run" / "run.h5")
    assert sorted(a) == sorted(b) and len(a) > 10
    for key in a:
        assert np.array_equal(a[key], b[key]), key


class FakeCanvas:
    """The canvas without a window: hands out queued events, keeps the pictures."""

    offscreen = False

    def __init__(self, size=SIZE):
        self.size, self.queue, self.pictures = size, [], []

    def events(self):
        out, self.queue = self.queue, []
        return out

    def draw(self, picture):
        self.pictures.append(picture)

    def show(self, path=None):
        pass


def block_run(tmp_path=None, record=False):
    # A fixed step (the adaptive step does not bind at 0.5 ms): frame k after 20 k steps is the recorded frame at
    # t = 0.01 k.
    scene = load_named_scene("dam_break_block", ["time.dt=5e-4", "output.interval=0.01", "time.stop=0.2"])
    return lambda: RecordedRun(scene, tmp_path, announce=False, progress=False, threads=TEST_THREADS,
                               record=record)


def test_the_offscreen_frame_shows_the_block_where_the_recorded_pose_says(tmp_path):
    canvas = GuiCanvas(SIZE, offscreen=True)
    player = Player(block_run(tmp_path / "run", record=True), canvas, steps_per_frame=20, max_frames=3,
                    frame_dir=tmp_path)
    summary = player.play()
    assert summary["steps"] == 60
    from tidemmps.recorders import RunFile

    with RunFile(tmp_path / "run" / "run.h5") as run:
        (name,) = run.block_names
        assert run.block_time()[3] == pytest.approx(0.03, abs=1e-12)
        position, angle = run.block(name, "position")[3], run.block(name, "angle")[3]
    image = matplotlib.image.imread(tmp_path / "frame_0003.png")[..., :3]
    outline = block_outline(player.run.info.blocks[0].outline, position, float(angle))
    corners = player.layout.viewport.to_screen(outline)
    target = np.array([(BLOCK_COLOR >> s) & 0xFF for s in (16, 8, 0)]) / 255.0
    hits = 0
    edges = list(zip(corners, np.roll(corners, -1, axis=0)))
    for a, b in edges:
        for f in (0.25, 0.5, 0.75):  # three points on every edge
            u, v = (1 - f) * a + f * b
            col, row = int(round(u * SIZE[0])), int(round((1 - v) * SIZE[1]))
            patch = image[max(row - 1, 0):row + 2, max(col - 1, 0):col + 2]
            hits += bool(np.any(np.all(np.abs(patch - target) < 0.06, axis=-1)))
    assert hits >= 0.9 * 3 * len(edges), hits  # (arrows may cover a sample or two)
    # Displaced by the block's half height, the outline is not there.
    shifted = player.layout.viewport.to_screen(outline + [0.0, 0.03])
    col, row = int(round(shifted[0][0] * SIZE[0])), int(round((1 - shifted[0][1]) * SIZE[1]))
    assert not np.all(np.abs(image[row, col] - target) < 0.06)


def test_keys_and_clicks_pause_step_and_select():
    canvas = FakeCanvas()
    player = Player(block_run(), canvas, steps_per_frame=4)
    sim = player.run.simulation
    player.tick()
    assert sim.iteration == 4
    canvas.queue = [("key", " ")]  # pause: time stands still
    player.tick()
    player.tick()
    assert sim.iteration == 4 and player.controls.paused
    t = sim.time
    canvas.queue = [("key", ".")]  # one step
    player.tick()
    assert sim.iteration == 5 and sim.time > t
    canvas.queue = [("key", "+"), ("key", "c"), ("key", " ")]
    player.tick()
    assert player.controls.steps_per_frame == 8 and player.controls.color_field == "speed"
    assert sim.iteration == 13
    # A click on the block's centroid selects it: it is drawn in the selection colour with its read-out.
    centre = player.layout.viewport.to_screen(player.state.blocks.position[0])
    canvas.queue = [("key", " "), ("click", tuple(centre))]
    player.tick()
    assert player.controls.selected_block == 0
    picture = canvas.pictures[-1]
    assert any(s.color == SELECTED_COLOR for s in picture.segments)
    assert any(t.text.startswith("block ") and "angle" in t.text for t in picture.texts)
    # A click on open water selects the nearest particle; on empty air, nothing.
    water = player.state.particles.position[np.flatnonzero(player.state.particles.kind == 0)[0]]
    canvas.queue = [("click", tuple(player.layout.viewport.to_screen(water)))]
    player.tick()
    assert player.controls.selected_particle is not None and player.controls.selected_block is None
    canvas.queue = [("click", (0.5, 0.86))]
    player.tick()
    assert player.controls.selected_particle is None and player.controls.selected_block is None
    # Restart: a new run from t = 0; closing the window ends the play cleanly.
    canvas.queue = [("key", "r")]
    player.tick()
    assert player.run.simulation is not sim and player.run.simulation.iteration == 0  # from t = 0, still paused
    assert player.summaries[-1]["status"].startswith("stopped: restarted") and player.controls.color_field == "speed"
    canvas.queue = [("close",)]
    summary = player.play()
    assert summary["status"].startswith("stopped: window closed")


def test_play_without_a_display_or_with_a_bad_size_is_one_line_and_exit_2(tmp_path):
    result = tidemmps("play", "dam_break", "--out", tmp_path / "x", env={"DISPLAY": "", "WAYLAND_DISPLAY": ""})
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1
    assert "--offscreen" in result.stderr and not (tmp_path / "x").exists()
    result = tidemmps("play", "dam_break", "--offscreen", tmp_path, "--size", "big")
    assert result.returncode == 2 and "--size" in result.stderr and len(result.stderr.strip().splitlines()) == 1
