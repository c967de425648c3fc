"""``tidemmps play [SCENE]``: the scene in a window that can pause, step and probe it, recording as ``run`` does
(``--no-record``: nothing written); ``--offscreen DIR --frames N``: the same view to PNG files, without a display."""

from __future__ import annotations

from pathlib import Path

from tidemmps.commands.run import RecordedRun
from tidemmps.errors import SceneError
from tidemmps.recorders.live_viewer import display_available
from tidemmps.scene import load_scene, scene_path

OFFSCREEN_FRAMES = 10
NO_DISPLAY = ("no display to open a window on (DISPLAY and WAYLAND_DISPLAY are unset): pass --offscreen DIR to render "
              "the frames to PNG files, or use tidemmps run and look at run.rrd")


def window_size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise SceneError("command line", "--size", f"must be WIDTHxHEIGHT in pixels, got {text!r}") from None
    if not (200 <= width <= 8192 and 150 <= height <= 8192):
        raise SceneError("command line", "--size", f"{width}x{height} is outside 200x150 to 8192x8192")
    return width, height


def command(args) -> int:
    from tidemmps.window.canvas import GuiCanvas
    from tidemmps.window.player import Player

    size = window_size(args.size)
    if args.frames < 0 or args.steps_per_frame < 0:
        raise SceneError("command line", "--frames" if args.frames < 0 else "--steps-per-frame", "must be >= 0")
    if args.offscreen is None and not display_available():
        raise SceneError("command line", "play", NO_DISPLAY)
    scene = load_scene(scene_path(args.scene), args.overrides)
    first = [True]

    def start_run() -> RecordedRun:
        overwrite = args.overwrite or not first[0]  # a restart replaces its own earlier run in --out
        out = args.out if args.out is not None or first[0] else getattr(start_run, "out", None)
        first[0] = False
        run = RecordedRun(scene, out, announce=True, progress=False, arch=args.arch, precision=args.precision,
                          threads=args.threads, overwrite=overwrite, record=not args.no_record)
        start_run.out = run.out_dir
        return run

    frames = args.frames or (OFFSCREEN_FRAMES if args.offscreen is not None else 0)
    if args.offscreen is not None:
        try:
            args.offscreen.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise SceneError(str(args.offscreen), "--offscreen", f"cannot write here ({exc.strerror or exc})") \
                from None
    player_canvas = GuiCanvas(size, offscreen=args.offscreen is not None, title=f"tidemmps play {scene.name}")
    player = Player(start_run, player_canvas, steps_per_frame=args.steps_per_frame, max_frames=frames,
                    frame_dir=args.offscreen, save_dir=args.offscreen or args.out or Path("."))
    try:
        summary = player.play()
    finally:
        player_canvas.close()
    cost = player.costs()
    print(f"{summary['status']}: {summary['steps']} steps, {summary['sim_time_s']:.4g} s simulated; "
          f"{player.frames} frames drawn; after the first frame {1000 * cost['step_s']:.1f} ms per step, drawing "
          f"{1000 * cost['draw_s_per_frame']:.1f} ms per frame = {100 * cost['draw_share']:.1f} % of the stepping"
          + (f"; recording in {summary['out_dir']}" if not args.no_record else ""))
    return 0
