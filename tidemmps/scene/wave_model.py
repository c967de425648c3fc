"""Scene → the offshore wave model: the grid from ``[boussinesq]``, the sponges, the wave makers, the initial
state; and what ``tidemmps check`` prints about it.

Host only (NumPy and SciPy); the Taichi tridiagonal kernel compiles on its first solve if chosen.
"""

from __future__ import annotations

import math

import numpy as np

from tidemmps.boussinesq import dispersion
from tidemmps.boussinesq.damping import sponge_profile
from tidemmps.boussinesq.grid import WaveGrid, grid_from_profile
from tidemmps.boussinesq.makers import (
    SolitarySource,
    irregular_source,
    regular_source,
    solitary_initial,
    solitary_start_delay,
)
from tidemmps.boussinesq.solver import BoussinesqSolver, stable_time_step
from tidemmps.errors import SceneError
from tidemmps.scene.settings import wave_settings
from tidemmps.scene.waves import maker_period

SOLITARY_SOURCE_WIDTH_DEPTHS = 0.3  # the default width of a solitary source, in depths at the source


def wave_grid(scene) -> WaveGrid:
    b = scene.boussinesq
    return grid_from_profile(b.x_min, b.x_max, b.cell_size, np.asarray(b.profile(), float))


def sponge_omega(scene, grid: WaveGrid) -> float:
    """ω of the sponge formula: 2π / (``sponge_period``, else the longest maker period, else the time a long
    wave takes to cross the wider sponge)."""
    b = scene.boussinesq
    periods = [p for p in (maker_period(m) for m in scene.wave_maker) if p]
    period = b.sponge_period or (max(periods) if periods else 0.0)
    if not period:
        width = max(b.sponge_left, b.sponge_right, grid.cell_size)
        period = width / math.sqrt(scene.physics.gravity * float(grid.depth.max()))
    return 2.0 * math.pi / period


def sponge(scene, grid: WaveGrid) -> np.ndarray:
    """ε [1/s] at the faces of ``grid`` from the scene's sponge widths."""
    b = scene.boussinesq
    return sponge_profile(grid.x_faces, grid.x_min, grid.x_max, b.sponge_left, b.sponge_right, b.sponge_strength,
                          sponge_omega(scene, grid))


def wave_sources(scene, grid: WaveGrid):
    """The mass sources of the scene's wave makers (solitary initial conditions are not sources)."""
    g, beta = scene.physics.gravity, scene.boussinesq.dispersion
    sources = []
    for index, m in enumerate(scene.wave_maker):
        try:
            if m.kind == "regular":
                sources.append(regular_source(grid, m.x, m.height, m.period, m.width, m.ramp, g, beta))
            elif m.kind == "irregular":
                sources.append(irregular_source(grid, m.x, m.significant_height, m.peak_period, m.gamma, m.seed,
                                                m.components, m.frequency_min, m.frequency_max, m.width, m.ramp,
                                                g, beta))
            elif m.generation == "source":
                h = grid.depth_at(m.x)
                width = m.width or SOLITARY_SOURCE_WIDTH_DEPTHS * h
                crest_time = m.crest_time or solitary_start_delay(m.height, h, g)
                sources.append(SolitarySource(grid, m.x, m.height, width, crest_time, g))
        except ValueError as exc:
            raise SceneError(scene.source_path, f"wave_maker[{index}]", str(exc)) from None
    return sources


def wave_model(scene, interface=None) -> BoussinesqSolver:
    """The Boussinesq solver of ``scene``, with its wave makers and any solitary initial waves in place;
    ``interface``: the MPS surface beside the piston, the open right end's elevation (docs/physics.md §9)."""
    grid = wave_grid(scene)
    settings = wave_settings(scene, sponge(scene, grid))
    solver = BoussinesqSolver(grid, settings, wave_sources(scene, grid), interface=interface)
    for m in scene.wave_maker:
        if m.kind == "solitary" and m.generation == "initial":
            eta, discharge = solitary_initial(grid, m.x, m.height, settings.gravity, 0.5 * solver.dt)
            solver.eta += eta
            solver.discharge += discharge
    return solver


def describe_wave_model(scene) -> dict:
    """Cells, Δx, Δt, Courant number, depth range; per periodic maker kh, L, cells per wavelength and sponge
    widths in wavelengths."""
    b, g = scene.boussinesq, scene.physics.gravity
    grid = wave_grid(scene)
    wave_sources(scene, grid)  # as the build does: a source the grid cannot carry is refused by check too
    h_max = float(grid.depth.max())
    dt = stable_time_step(grid, b.courant, wave_settings(scene, None).dt_max, g)
    makers = []
    for m in scene.wave_maker:
        period = maker_period(m)
        entry = {"kind": m.kind, "x_m": m.x}
        if period:
            h = grid.depth_at(m.x)
            k = dispersion.wavenumber(2.0 * math.pi / period, h, g, b.dispersion)
            wavelength = 2.0 * math.pi / k
            entry.update(period_s=period, kh=k * h, wavelength_m=wavelength,
                         cells_per_wavelength=wavelength / grid.cell_size,
                         sponge_left_wavelengths=b.sponge_left / wavelength,
                         sponge_right_wavelengths=b.sponge_right / wavelength, steps_per_period=period / dt)
        else:
            entry.update(height_over_depth=m.height / grid.depth_at(m.x))
        makers.append(entry)
    return {"cells": grid.cells, "cell_size_m": grid.cell_size, "dt_s": dt,
            "courant": math.sqrt(g * h_max) * dt / grid.cell_size, "depth_min_m": float(grid.depth.min()),
            "depth_max_m": h_max, "makers": makers, "breaking": b.breaking}
