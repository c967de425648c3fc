"""Scene tables → the settings dataclasses of the solvers, field by field.

A settings class declares what its solver needs and no defaults; :func:`settings_from` fills every field from the
key of the same name in the given tables (their defaults and units live only in the schema), and takes the
fields that are derived from several keys (spacings in metres, domain bounds) as keyword arguments.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from tidemmps.boussinesq.settings import BoussinesqSettings
from tidemmps.coupling.settings import CouplingSettings, InterfaceSettings
from tidemmps.dem.contact_law import ContactLaw, block_law
from tidemmps.dem.settings import DEMSettings
from tidemmps.geometry.lattice import wall_layer_counts
from tidemmps.mps.settings import MPSSettings
from tidemmps.scene.geometry import block_spacing


def settings_from(cls, *tables, **derived):
    """An instance of the dataclass ``cls``: each field from ``derived`` if given there, else from the first table
    that has a key of that name, as the table resolves it (its ``effective_KEY`` where it has one: a key whose
    default follows another). A field found in neither is a programming error (``TypeError``)."""
    values = {}
    for field in dataclasses.fields(cls):
        if field.name in derived:
            values[field.name] = derived[field.name]
            continue
        for table in tables:
            if field.name in type(table).model_fields:
                values[field.name] = getattr(table, f"effective_{field.name}", getattr(table, field.name))
                break
        else:
            raise TypeError(f"{cls.__name__}.{field.name} is neither a scene key nor derived")
    return cls(**values)


def bounds(scene) -> tuple[float, float, float, float]:
    d = scene.domain
    return d.x_min, d.x_max, d.z_min, d.z_max


def mps_settings(scene) -> MPSSettings:
    m = scene.mps
    _, total = wall_layer_counts(m.radius_density, m.radius_laplacian)
    return settings_from(MPSSettings, m, scene.physics, scene.time, bounds=bounds(scene),
                         grid_margin=(total + 1) * m.particle_spacing)


def contact_law(scene) -> ContactLaw:
    """The ``particle`` law from the ``alpha_*`` keys, or the ``block`` law from the ``design_*`` keys and d0."""
    d = scene.dem
    if d.stiffness == "block":
        return block_law(d.design_speed, d.design_overlap, d.damping_ratio, d.shear_ratio, block_spacing(scene),
                         d.reference_dt, d.friction, d.normal_spring)
    return settings_from(ContactLaw, d)


def dem_settings(scene) -> DEMSettings:
    d = scene.dem
    return settings_from(DEMSettings, d, scene.physics, scene.time, particle_spacing=block_spacing(scene),
                         law=contact_law(scene), bounds=bounds(scene),
                         design=(d.design_speed, d.design_overlap, d.damping_ratio, d.shear_ratio))


def coupling_settings(scene, block_names: list[str]) -> CouplingSettings:
    """``coupling.band_width`` is in fluid spacings (the band averages the water's pressure noise over that many
    particle layers): r_elb = band_width × l0."""
    c, l0 = scene.coupling, scene.mps.particle_spacing
    return settings_from(CouplingSettings, c, scene.physics, band_width=c.band_width * l0, fluid_spacing=l0,
                         block_spacing=block_spacing(scene),
                         highlight_block=block_names.index(c.highlight_block) if c.highlight_block else -1)


def wave_settings(scene, sponge) -> BoussinesqSettings:
    """The wave model's Δt is at most ``time.dt``, or with an interface its ``exchange_interval``."""
    dt_max = scene.interface.exchange_interval if scene.interface is not None else scene.time.dt
    return settings_from(BoussinesqSettings, scene.boussinesq, scene.physics, dt_max=dt_max, sponge=sponge)


def interface_settings(scene) -> InterfaceSettings:
    return settings_from(InterfaceSettings, scene.interface, scene.boussinesq, x=scene.boussinesq.x_max,
                         fluid_spacing=scene.mps.particle_spacing, celerity=interface_celerity(scene))


def interface_celerity(scene) -> float:
    """c [m/s] of the open end: the wave model's linear phase speed at the interface depth for
    ``interface.absorption_period`` (0: the longest wave-maker period), or √(g h_I) without a period."""
    from tidemmps.boussinesq import dispersion
    from tidemmps.scene.geometry import interface_depth
    from tidemmps.scene.waves import maker_period

    g, depth = scene.physics.gravity, interface_depth(scene)
    periods = [p for p in (maker_period(m) for m in scene.wave_maker) if p]
    period = scene.interface.absorption_period or (max(periods) if periods else 0.0)
    if not period:
        return math.sqrt(g * depth)
    omega = 2.0 * math.pi / period
    return omega / dispersion.wavenumber(omega, depth, g, scene.boussinesq.dispersion)


@dataclass(frozen=True)
class RunSettings:
    """What a recorded run needs besides the simulation: the run's name, stop time [s], frame interval [s], and
    which files it writes."""

    name: str
    stop: float
    interval: float
    rerun: bool
    hdf5: bool


def run_settings(scene) -> RunSettings:
    return RunSettings(scene.name or "scene", scene.time.stop, scene.output.interval, scene.output.rerun,
                       scene.output.hdf5)
