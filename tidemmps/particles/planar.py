"""Vectors in the vertical plane (x, z), in Taichi scope: rotation, the 2-D cross product, the perpendicular."""

import taichi as ti


@ti.func
def rotate(v, c, s):
    """R(θ) v with c = cos θ, s = sin θ (counter-clockwise)."""
    return ti.Vector([c * v[0] - s * v[1], s * v[0] + c * v[1]])


@ti.func
def cross(a, b):
    """2-D cross product a × b = a_x b_z − a_z b_x (the torque of force b at arm a, counter-clockwise positive)."""
    return a[0] * b[1] - a[1] * b[0]


@ti.func
def perp(a):
    """ẑ × a = (−a_z, a_x): the velocity of a point at arm ``a`` on a body turning at unit rate."""
    return ti.Vector([-a[1], a[0]])
