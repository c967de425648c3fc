"""``tidemmps play``: a window on a running simulation that can pause, step and probe it.

- ``viewport.py``  world (x, z) metres ↔ the window's unit square, aspect kept
- ``picture.py``   what one frame shows, as plain arrays (particles, walls, blocks, glyphs at the recording's scales
                   from ``tidemmps.recorders.glyphs``, colour bar, text)
- ``controls.py``  the keys and clicks: pause, step, steps per frame, colour field, selection, restart, save, quit
- ``canvas.py``    the ti.GUI window (or an off-screen canvas) that draws a picture and reports events
- ``player.py``    the loop: events, steps of the recorded run, drawing

Only ``canvas.py`` talks to the GUI toolkit; the rest is plain NumPy and is tested without a window.
"""
