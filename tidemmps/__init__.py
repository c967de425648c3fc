"""tidemmps: MPS water, DEM armour blocks and Boussinesq waves in Taichi, recorded to rerun and HDF5.

Public API: ``load_scene``, ``build_simulation``, ``Simulation``, ``run_scene``; the recorders in
``tidemmps.recorders``. The layers of the package are described in ``docs/architecture.md``.
"""

import os

from tidemmps.version import __version__

# scipy runs beside Taichi's threads on few cores: BLAS threading makes it 5-16x slower (docs/validation/mps.md).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__all__ = ["__version__", "load_scene", "build_simulation", "Simulation", "run_scene"]

_LAZY = {"load_scene": "tidemmps.scene", "build_simulation": "tidemmps.scene.build",
         "Simulation": "tidemmps.simulation", "run_scene": "tidemmps.commands.run"}


def __getattr__(name):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(name)
