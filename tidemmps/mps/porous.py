"""Permeable rubble mound (docs/physics.md §4): quadratic drag on the water particles inside the mound polygons.

Per unit mass of water, F = −K |ū| ū with K = ½ C_Dm (1 − γ_m)/γ_m / l0 and ū the local mean velocity (Shepard
average with W(r) = (1 − r/r_a)², r_a = 2.1 l0, over the particle itself and its fluid neighbours). It is applied
after the predictor to the flow w = u* − Δt g (the predictor's Δt g is no flow: the same step's pressure takes it
out again) as w ← f(a) w with a = Δt K |w̄| (``drag_factor``), and the predicted position follows the changed
velocity:

    f(a) = 1 − a for a ≤ ½,   f(a) = 1/(4a) beyond   (continuous, decreasing, always in (0, 1]).

Why not the semi-implicit u*/(1 + a) of the specification: the pressure correction that follows restores what the drag
removed, so in steady flow the drag per step is u a/(1 + a)/Δt = K|u|u/(1 + a), too weak by the factor
1/(1 + a) (measured: 11 % too little head loss through a duct at a = 0.12). With 1 − a the steady drag is exact;
the explicit factor alone would overshoot (f < 0) for a > 1, so beyond a = ½ it continues as 1/(4a), which like
the semi-implicit form can never reverse the velocity, whatever Δt. Which particles are "inside" is decided every step from their current
position (even–odd rule), so water flowing out of the mound stops feeling the drag.
"""


import numpy as np
import taichi as ti

from tidemmps import runtime
from tidemmps.contract.kinds import FLUID
from tidemmps.mps.mound_law import MEAN_VELOCITY_RADIUS
from tidemmps.mps.operators import fold_neighbors
from tidemmps.runtime import real_dtype


@ti.func
def drag_factor(a: float) -> float:
    """Velocity factor of one drag step with a = Δt K |ū|: exact in steady flow for a ≤ ½, in (0, 1] for any a."""
    f = 1.0 - a
    if a > 0.5:
        f = 0.25 / a
    return f


@ti.func
def inside_polygon(x, vertex: ti.template(), begin: ti.i32, end: ti.i32) -> ti.i32:
    """Even–odd ray casting against the closed polygon ``vertex[begin:end]``."""
    inside = 0
    for k in range(begin, end):
        a = vertex[k]
        b = vertex[begin + (k - begin + 1) % (end - begin)]
        if (a[1] > x[1]) != (b[1] > x[1]):
            x_cross = a[0] + (x[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
            if x[0] < x_cross:
                inside = 1 - inside
    return inside


@ti.data_oriented
class MoundDrag:
    """The mounds of a scene as polygons on the device; ``apply`` is an MPS body force (after the predictor)."""

    def __init__(self, polygons: list[np.ndarray], coefficients: list[float], spacing: float, particle_count: int):
        counts = [len(p) for p in polygons]
        self.mound_count = len(polygons)
        self.vertex = ti.Vector.field(2, float, sum(counts))
        self.begin = ti.field(ti.i32, self.mound_count + 1)
        self.coefficient = ti.field(float, self.mound_count)   # K [1/m]
        self.dv = ti.Vector.field(2, float, particle_count)
        self.inside = ti.field(ti.i32, particle_count)        # mound index + 1, 0 outside (for output)
        dtype = real_dtype()
        self.vertex.from_numpy(np.concatenate(polygons).astype(dtype))
        self.begin.from_numpy(np.concatenate([[0], np.cumsum(counts)]).astype(np.int32))
        self.coefficient.from_numpy(np.asarray(coefficients, dtype))
        self.radius = MEAN_VELOCITY_RADIUS * spacing

    def apply(self, state, neighbors, dt: float, gravity_step: float) -> None:
        _apply_mound_drag(state, neighbors, self, self.radius, dt, gravity_step)

    def inside_mask(self) -> np.ndarray:
        """[count] bool, by particle slot (not id): inside a mound at the last application."""
        return self.inside.to_numpy() > 0


@ti.func
def _visit_mean_velocity(state: ti.template(), m: ti.template(), radius, i, j, acc):
    """acc = (Σ W u_x, Σ W u_z, Σ W) over the fluid neighbours within ``radius``, W = (1 − r/r_a)²."""
    r = (state.x[j] - state.x[i]).norm()
    if state.kind[j] == FLUID and r < radius:
        w = (1.0 - r / radius) ** 2
        acc += ti.Vector([w * state.v[j][0], w * state.v[j][1], w])
    return acc


@ti.func
def local_mean_velocity(state: ti.template(), nb: ti.template(), m: ti.template(), radius, i):
    """ū_i: the Shepard average of the fluid velocities around i, i itself included with W = 1."""
    acc = fold_neighbors(nb, i, _visit_mean_velocity, state, m, radius,
                         ti.Vector([state.v[i][0], state.v[i][1], 1.0]))
    return ti.Vector([acc[0], acc[1]]) / acc[2]


@ti.kernel
def _apply_mound_drag(state: ti.template(), nb: ti.template(), m: ti.template(), radius: float, dt: float,
                      g_dt: float):
    for i in range(state.active[None]):
        m.dv[i] = ti.Vector([0.0, 0.0])
        m.inside[i] = 0
        if state.kind[i] == FLUID:
            k_drag = 0.0
            for mound in range(m.mound_count):
                if m.inside[i] == 0 and inside_polygon(state.x[i], m.vertex, m.begin[mound], m.begin[mound + 1]):
                    m.inside[i] = mound + 1
                    k_drag = m.coefficient[mound]
            if k_drag > 0.0:
                without_g = ti.Vector([0.0, g_dt])  # u* less the predictor's Δt g, which the pressure takes out again
                mean = local_mean_velocity(state, nb, m, radius, i) + without_g
                m.dv[i] = (state.v[i] + without_g) * (drag_factor(dt * k_drag * mean.norm()) - 1.0)
    ti.loop_config(serialize=runtime.LIGHT_LOOPS_SERIAL)
    for i in range(state.active[None]):
        state.v[i] += m.dv[i]
        state.x[i] += dt * m.dv[i]
