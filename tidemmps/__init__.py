"""tidemmps: MPS water, DEM armour blocks and Boussinesq waves in Taichi, recorded to rerun and HDF5.

Public API: ``load_scene``, ``build_simulation``, ``Simulation``, ``run_scene`` and the recorders.
"""

import os

# scipy runs beside Taichi's threads on few cores: BLAS threading makes it 5-16x slower (docs/tooling.md).
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

__version__ = "0.1.0"

__all__ = ["__version__", "load_scene", "build_simulation", "Simulation", "run_scene"]


def __getattr__(name):
    if name == "load_scene":
        from tidemmps.scene import load_scene
        return load_scene
    if name == "build_simulation":
        from tidemmps.scene.build import build_simulation
        return build_simulation
    if name == "Simulation":
        from tidemmps.simulation import Simulation
        return Simulation
    if name == "run_scene":
        from tidemmps.run import run_scene
        return run_scene
    raise AttributeError(name)
