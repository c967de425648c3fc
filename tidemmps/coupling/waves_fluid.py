"""The piston interface between the Boussinesq wave model and the MPS water (docs/physics.md §9), the
``waves_fluid`` stage.

The wave grid ends at x_I; the MPS domain begins there with a piston of wall and dummy particles. Every
Boussinesq step (the exchange interval), at its start:

1. ``SurfaceBesidePiston.elevation()`` measures η_M, the MPS surface in a strip just landward of the piston face
   (from the water's depth there, its particle count weighted over the strip);
2. in ``two_way`` mode the wave model's end discharge is P_I = P_e + c (η_e − η_M), P_e and η_e its own discharge
   and elevation extrapolated to x_I (``BoussinesqSolver``): a wave reflected by the structure raises η_M and so
   leaves through the grid into its offshore sponge;
3. this stage moves the piston with U_p = P_I / (h_I + η_M) until the next exchange: in ``two_way`` mode the
   grid's own P_I, in ``one_way`` mode the same relation with the latest η_M — the incident wave plus the active
   absorption of the reflected one (Schäffer & Klopman 2000) — while the grid's end absorbs passively and sees
   nothing of the MPS.

The piston's travel is recorded (``piston_displacement``) and bounded (``interface.max_stroke``).

Water that leaves the MPS domain (a drain, an open side) would make the piston march landward: the wave model
keeps pushing water in to hold the level. ``Reinjection`` puts it back (``interface.reinject``): once a whole
column's worth has gone, the piston steps back seaward by l0 and a column of water particles takes the gap at its
face, on the lattice from the floor to the water level there, with the piston's velocity and the hydrostatic
pressure. The water in the MPS domain plus the drained and lost volumes, less the re-injected one, is the water
at the start.
"""

import taichi as ti

from tidemmps import runtime
from tidemmps.contract.kinds import FLUID
from tidemmps.contract.run_info import StatisticSpec
from tidemmps.contract.stage import Health, Stage
from tidemmps.coupling.settings import InterfaceSettings

STATISTICS = (StatisticSpec("piston_displacement", "m"), StatisticSpec("piston_velocity", "m/s"),
              StatisticSpec("interface_elevation", "m"), StatisticSpec("reinjected_volume", "m^2"))


@ti.data_oriented
class SurfaceBesidePiston:
    """η_M [m]: the MPS water's surface beside the piston face, relative to the still-water level.

    It is the depth of the water there, D = Σ_fluid l0² W(x − x_c), with W a hat of unit integral spanning the
    strip ``level_offset`` to ``level_offset + level_width`` l0 landward of the face, less the D of the still
    water at the start. The sum counts water, not the top particle: it is as smooth as the particles' motion (a
    column top jumps by a fraction of l0 from one particle to the next; measured at l0 = 2 cm, the top of two
    columns drove a growing interface oscillation) and it counts splash as the mass it is, which is what the wave
    model's continuity needs. Its centre lies (``level_offset`` + ``level_width``/2) l0 landward of the face.
    """

    def __init__(self, fluid, piston, settings: InterfaceSettings):
        self.fluid, self.piston, self.settings = fluid, piston, settings
        self.two_way = settings.mode == "two_way"
        self.celerity = settings.celerity  # c of the wave model's open end [m/s]
        self.start_depth = None  # D at the start [m]
        self.last = 0.0

    def elevation(self) -> float:
        s = self.settings
        l0 = s.fluid_spacing
        half = 0.5 * s.level_width * l0
        centre = s.x + float(self.piston.displacement[0]) + s.level_offset * l0 + half
        depth = float(_column_depth(self.fluid.state, centre, half, l0 * l0))
        if self.start_depth is None:
            self.start_depth = depth
        self.last = depth - self.start_depth
        return self.last


@ti.kernel
def _column_depth(state: ti.template(), centre: float, half: float, area: float) -> float:
    """D = Σ_fluid area W(x − centre), W the hat of half-width ``half`` and unit integral [m]."""
    depth = 0.0
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        if state.kind[i] == FLUID:
            r = ti.abs(state.x[i][0] - centre) / half
            if r < 1.0:
                depth += area * (1.0 - r) / half
    return depth


@ti.data_oriented
class Reinjection:
    """Puts the water that left the MPS domain back beside the piston, a column of l0-spaced particles at a time."""

    def __init__(self, fluid, piston, settings: InterfaceSettings, depth: float):
        self.fluid, self.piston, self.settings, self.depth = fluid, piston, settings, depth
        self.particles = 0  # re-injected since the start

    @property
    def volume(self) -> float:
        """Water re-injected since the start, per metre of width [m²]."""
        return self.particles * self.settings.fluid_spacing ** 2

    def apply(self, eta: float, velocity: float) -> None:
        """Inject as many whole columns as the water removed so far allows; ``eta``: η_M [m], ``velocity``: the
        piston's [m/s]."""
        s, fluid = self.settings, self.fluid
        l0, sinks = s.fluid_spacing, fluid.sinks
        column = max(1, int(round((self.depth + eta) / l0)))
        floor = s.still_water_level - self.depth
        injected = False
        state = fluid.state
        while sinks.drained + sinks.lost - self.particles >= column and state.count - state.active_count >= column:
            face = s.x + float(self.piston.displacement[0])
            self.piston.shift(state, (-l0, 0.0))
            _inject_column(state, state.active_count, column, face - 0.5 * l0, floor, l0, velocity,
                           fluid.settings.density * fluid.settings.gravity, s.still_water_level + eta)
            state.set_active(state.active_count + column)
            self.particles += column
            injected = True
        if injected:
            fluid.particles_changed()


@ti.kernel
def _inject_column(state: ti.template(), begin: ti.i32, n: ti.i32, x: float, floor: float, l0: float, u: float,
                   rho_g: float, top: float):
    for k in range(n):
        i = begin + k
        z = floor + (k + 0.5) * l0
        p = rho_g * ti.max(top - z, 0.0)
        state.x[i] = ti.Vector([x, z])
        state.v[i] = ti.Vector([u, 0.0])
        state.p[i] = p
        state.p_solve[i] = p
        state.p_previous[i] = p
        state.kind[i] = FLUID


class WaveInterface(Stage):
    """Drives the piston from the wave model's end; stands between the ``waves`` and the ``fluid`` stages."""

    name = "waves_fluid"

    def __init__(self, surface: SurfaceBesidePiston, waves, settings: InterfaceSettings):
        self.surface, self.waves, self.settings = surface, waves, settings
        self.piston = surface.piston
        self.depth = float(waves.grid.depth_faces[-1])  # h_I [m]
        self.reinjection = Reinjection(surface.fluid, self.piston, settings, self.depth) if settings.reinject else None
        self.velocity = 0.0
        self.min_displacement = self.max_displacement = 0.0  # the piston's excursion so far [m]
        self._exchanged = -1  # the wave step of the last exchange

    def advance(self, dt: float, time: float) -> None:
        """At each new wave step, U_p = P_I / (h_I + η_M) until the next: two-way, the P_I the grid's end takes over
        the step; one-way, P_e + c (η_e − η_M) from what arrives at the grid's end."""
        if self.waves.steps == self._exchanged:
            return
        self._exchanged = self.waves.steps
        eta = self.surface.last if self.surface.two_way else self.surface.elevation()
        discharge = self.waves.arriving_discharge - self.waves.celerity * eta
        self.velocity = discharge / (self.depth + eta)
        self.piston.set_velocity((self.velocity, 0.0))
        if self.reinjection is not None:
            self.reinjection.apply(eta, self.velocity)
        self.min_displacement = min(self.min_displacement, self.displacement)
        self.max_displacement = max(self.max_displacement, self.displacement)

    @property
    def displacement(self) -> float:
        return float(self.piston.displacement[0])

    def check_health(self) -> Health:
        s = self.settings
        if abs(self.displacement) > s.max_stroke:
            return Health(abs(self.velocity), f"the interface piston has travelled {self.displacement:+.3g} m "
                          f"(beyond interface.max_stroke = {s.max_stroke:g} m) at x = {s.x + self.displacement:.4g} "
                          "m: the MPS domain is losing or gaining water through it (overtopping without "
                          "re-injection, a leak) or the waves are larger than the stroke allows; raise "
                          "interface.max_stroke with domain.x_min, or find the leak")
        return Health(abs(self.velocity))

    def statistic_specs(self):
        return STATISTICS

    def statistics(self) -> dict[str, float]:
        return {"piston_displacement": self.displacement, "piston_velocity": self.velocity,
                "interface_elevation": self.surface.last,
                "reinjected_volume": self.reinjection.volume if self.reinjection is not None else 0.0}

    def counts(self) -> dict[str, int]:
        return {"piston_particles": self.piston.particle_count}


def interface_stages(fluid, waves_factory, piston, settings: InterfaceSettings):
    """(waves, interface): the wave model built by ``waves_factory(surface)`` with the piston's MPS surface as its
    open end, and the stage that drives the piston from it."""
    surface = SurfaceBesidePiston(fluid, piston, settings)
    waves = waves_factory(surface)
    return waves, WaveInterface(surface, waves, settings)
