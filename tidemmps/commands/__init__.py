"""The commands of the command line, one module each (``tidemmps <command>``): ``run``, ``check``, ``validate``,
``calibrate``, ``view``, ``bench``. Each module has a ``command(args) -> int`` that ``tidemmps.cli`` dispatches to,
and the library functions behind it (``run.run_scene``, ``validate.validate_run``, ``calibrate.calibrate``).
"""
