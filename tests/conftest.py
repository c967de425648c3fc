"""Test session setup: environment before Taichi is imported, one Taichi runtime, scene helpers.

The environment variables must be set before anything imports ``taichi`` (``tidemmps.runtime`` does), which is why
they are at the top of this module and not in a fixture.
"""

from __future__ import annotations

import os
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")  # else every ti.init phones home
os.environ.setdefault("CI", "1")  # rerun: no usage-data banner, analytics off
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # scipy threads on top of Taichi's two oversubscribe 2 cores
os.environ.setdefault("TIDEMMPS_CACHE", str(REPO / ".ti_cache"))  # offline kernel cache, git-ignored

import pytest  # noqa: E402

from tidemmps import runtime  # noqa: E402
from tidemmps.scene import load_scene, scene_from_dict  # noqa: E402

TEST_THREADS = 2  # CI's core count; fixed so that parallel reductions sum in a reproducible order


@pytest.fixture(scope="session", autouse=True)
def taichi_runtime():
    """The one Taichi runtime of the session: CPU, float64. Every field and kernel of the tests belongs to it."""
    return runtime.init("cpu", "f64", threads=TEST_THREADS)


def scene_file(name: str) -> Path:
    """``<repo>/scenes/<name>.toml``."""
    return REPO / "scenes" / f"{name}.toml"


def build_scene(overrides=(), **tables):
    """A validated scene from keyword tables, e.g. ``build_scene(domain={...}, fluid=[{"kind": "box", ...}])``.

    ``overrides`` are ``--set``-style strings applied on top (``["mps.gradient=cmps"]``).
    """
    return scene_from_dict(tables, "<test>", list(overrides))


def load_named_scene(name: str, overrides=()):
    """``scenes/<name>.toml`` through the real loader, with ``--set``-style overrides."""
    return load_scene(scene_file(name), list(overrides))


@pytest.fixture(scope="session")
def repo_root() -> Path:
    return REPO


@pytest.fixture(scope="session")
def scene_path():
    """``scene_path(name)`` → ``<repo>/scenes/<name>.toml``."""
    return scene_file


@pytest.fixture(scope="session")
def make_scene():
    """``make_scene(**tables)`` → a validated scene built with ``scene_from_dict``."""
    return build_scene


DATA = REPO / "tests" / "data"


@pytest.fixture(scope="session")
def reference_data() -> Path:
    """``tests/data``: the measured and analytic reference data sets the tests compare with (each file starts with
    ``#`` lines naming its source and setup)."""
    return DATA


def run_in_memory(scene, stop=None, max_steps=None):
    """Build ``scene``, run it (to its stop time, ``stop`` or ``max_steps``) into a MemoryRecorder opened with the
    real RunInfo, as ``tidemmps run`` would; returns ``(simulation, recorder)``.

    Taichi is restarted first (``runtime.restart``): a run of a scene at a size already run compiles nothing. The
    simulation returned by an earlier call is dead from then on (its fields raise); its recorder stays readable."""
    from tidemmps.recorders import MemoryRecorder
    from tidemmps.scene.build import build_simulation
    from tidemmps.scene.geometry import particle_set
    from tidemmps.scene.run_info import run_info
    from tidemmps.simulation import add_output

    runtime.restart()
    particles = particle_set(scene)
    simulation = build_simulation(scene, particles)
    recorder = MemoryRecorder()
    recorder.open(run_info(scene, particles, simulation))
    add_output(simulation, recorder, scene.output.interval)
    try:
        simulation.run(stop, max_steps)
    finally:
        simulation.finish("completed")
    return simulation, recorder
