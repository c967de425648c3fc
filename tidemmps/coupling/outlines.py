"""Block outlines on the host: outward faces, convexity, the area below a water level (the buoyancy reference)."""

from __future__ import annotations

import numpy as np


def outward_faces(outline: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A [k, 2], B [k, 2], outward unit normal [k, 2]) of a closed outline, either orientation."""
    a = np.asarray(outline, float)
    b = np.roll(a, -1, axis=0)
    twice_area = np.sum(a[:, 0] * b[:, 1] - b[:, 0] * a[:, 1])
    edge = b - a
    normal = np.column_stack([edge[:, 1], -edge[:, 0]]) * (1.0 if twice_area > 0 else -1.0)
    return a, b, normal / np.linalg.norm(normal, axis=1)[:, None]


def is_convex(outline: np.ndarray) -> bool:
    a = np.asarray(outline, float)
    e1, e2 = np.roll(a, -1, axis=0) - a, np.roll(a, -2, axis=0) - np.roll(a, -1, axis=0)
    turn = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    return bool(np.all(turn >= -1e-12) or np.all(turn <= 1e-12))


def submerged_area(outline: np.ndarray, level: float) -> float:
    """Area [m²] of the closed polygon ``outline`` [k, 2] (world) below z = ``level`` (one half-plane clip)."""
    clipped = []
    for a, b in zip(outline, np.roll(outline, -1, axis=0)):
        a_in, b_in = a[1] <= level, b[1] <= level
        if a_in:
            clipped.append(a)
        if a_in != b_in:
            t = (level - a[1]) / (b[1] - a[1])
            clipped.append(a + t * (b - a))
    if len(clipped) < 3:
        return 0.0
    c = np.array(clipped)
    d = np.roll(c, -1, axis=0)
    return 0.5 * abs(float(np.sum(c[:, 0] * d[:, 1] - d[:, 0] * c[:, 1])))


def buoyancy_reference(shapes, position: np.ndarray, angle: np.ndarray, fluid_position: np.ndarray,
                       spacing: float, rho_g: float) -> np.ndarray:
    """ρ g A_sub [N/m] per block: A_sub is the block's outline below the local water level, the top of the
    highest water particle (+ l0/2) within the block's horizontal extent widened by 2 l0."""
    out = np.zeros(len(shapes))
    for k, shape in enumerate(shapes):
        outline = shape.world_outline(position[k], angle[k])
        low, high = outline[:, 0].min() - 2 * spacing, outline[:, 0].max() + 2 * spacing
        strip = fluid_position[(fluid_position[:, 0] >= low) & (fluid_position[:, 0] <= high)]
        if len(strip):
            out[k] = rho_g * submerged_area(outline, float(strip[:, 1].max()) + 0.5 * spacing)
    return out
