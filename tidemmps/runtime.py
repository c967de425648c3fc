"""The only place that calls ``ti.init``: backend, floating-point precision, threads, offline cache.

Fields and kernels belong to one runtime; ``init`` again invalidates every earlier field and kernel
(Taichi resets itself), so a process calls it once per configuration.
"""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("TI_SKIP_VERSION_CHECK", "ON")  # else every ti.init phones home
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")  # the banner only with --verbose (cli.py)

import taichi as ti  # noqa: E402

ARCHES = {"cpu": "cpu", "cuda": "cuda", "vulkan": "vulkan", "metal": "metal", "gpu": "gpu"}
PRECISIONS = ("f64", "f32")


@dataclass(frozen=True)
class RuntimeConfig:
    arch: str = "cpu"
    precision: str = "f64"
    threads: int = 0  # 0: all cores
    debug: bool = False


@dataclass(frozen=True)
class ActiveRuntime:
    """What ``init`` asked for (``requested``) and the backend Taichi actually started on (``arch``: ``cpu`` or the
    GPU backend's name; Taichi falls back to the CPU when the asked-for backend is missing)."""

    requested: RuntimeConfig
    arch: str

    @property
    def precision(self) -> str:
        return self.requested.precision

    @property
    def fell_back(self) -> bool:
        """A GPU backend was asked for (``gpu`` included) and the CPU runs."""
        return self.requested.arch != "cpu" and self.arch == "cpu"


_active: ActiveRuntime | None = None

# Light loops (vector updates, reductions over a few 10k elements) run serially on the CPU backend: a parallel
# loop there costs ~100 µs of thread dispatch on this machine class, more than the work itself. Kernels read
# this flag when they compile, so it is set before any kernel compiles and on every re-init.
LIGHT_LOOPS_SERIAL = True


# Builders of the module-level Taichi types that hold ``float`` (a struct of constants, a func's accumulator): a type
# is cooked when it is built, with the default float of that moment (f32 before ti.init), so each is built again after
# every init and follows the run's precision whatever the import order (a checkpoint's unpickling imports modules
# before init).
_TYPE_BUILDERS: list = []


def float_types(build):
    """Register ``build()``, which (re)binds a module's Taichi types that hold ``float``; it runs now and after every
    ``init``. Used as a decorator on a module-level function."""
    _TYPE_BUILDERS.append(build)
    build()
    return build


def default_cache_dir() -> Path:
    """Offline kernel cache: ``$TIDEMMPS_CACHE`` or ``~/.cache/tidemmps/ticache``."""
    env = os.environ.get("TIDEMMPS_CACHE")
    return Path(env) if env else Path.home() / ".cache" / "tidemmps" / "ticache"


def verbose() -> bool:
    """``--verbose`` on the command line (``TIDEMMPS_VERBOSE``): Taichi's own start-up messages are printed."""
    return bool(os.environ.get("TIDEMMPS_VERBOSE"))


def init(arch: str = "cpu", precision: str = "f64", threads: int = 0, debug: bool = False) -> ActiveRuntime:
    """Initialise Taichi once for this configuration; a repeated call with the same configuration is free. Returns
    what was asked for and the backend that really runs."""
    global _active, LIGHT_LOOPS_SERIAL
    config = RuntimeConfig(arch, precision, threads, debug)
    if _active is not None and _active.requested == config:
        return _active
    if arch not in ARCHES:
        raise ValueError(f"unknown arch {arch!r}; choose one of {', '.join(ARCHES)}")
    if precision not in PRECISIONS:
        raise ValueError(f"unknown precision {precision!r}; choose f64 or f32")
    kwargs = dict(
        arch=getattr(ti, ARCHES[arch]),
        default_fp=ti.f64 if precision == "f64" else ti.f32,
        default_ip=ti.i32,
        random_seed=0,
        offline_cache=True,
        offline_cache_file_path=str(default_cache_dir()),
        log_level=ti.WARN,
        debug=debug,
    )
    if threads > 0:
        kwargs["cpu_max_num_threads"] = threads
    quiet = contextlib.nullcontext() if verbose() else contextlib.redirect_stdout(io.StringIO())
    with quiet:  # "[Taichi] Starting on arch=..." is a plain print
        ti.init(**kwargs)
    for build in _TYPE_BUILDERS:
        build()
    started = ti.lang.impl.current_cfg().arch
    running = "cpu" if started == ti._lib.core.host_arch() else ti._lib.core.arch_name(started)
    LIGHT_LOOPS_SERIAL = running == "cpu"
    _active = ActiveRuntime(config, running)
    return _active


def restart() -> None:
    """Initialise Taichi again with the active configuration (nothing when none is active), which frees every
    field and kernel of the runtime. For a process that builds one simulation after another: a kernel's key in
    the offline cache includes the ids of the fields it touches, and the ids count up over a runtime's life, so
    without a restart every new simulation compiles all its kernels again (~1–3 s on this machine's scenes) even
    where an earlier one of the same size compiled them; after one it finds them."""
    global _active
    if _active is not None:
        config, _active = _active.requested, None
        init(config.arch, config.precision, config.threads, config.debug)


def active() -> ActiveRuntime | None:
    return _active


def real_dtype():
    """NumPy dtype that matches Taichi's ``float`` under the active runtime."""
    import numpy as np

    return np.float32 if _active is not None and _active.precision == "f32" else np.float64
