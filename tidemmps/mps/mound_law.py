"""The drag law of the permeable mound on the host (no Taichi): its constant, for the solver and ``tidemmps check``."""

MEAN_VELOCITY_RADIUS = 2.1  # r_a / l0 of the local mean velocity (docs/physics.md §4.2)


def mound_drag_coefficient(drag_coefficient: float, porosity: float, spacing: float) -> float:
    """K = ½ C_Dm (1 − γ)/γ / l0 [1/m] (``spacing`` l0, the particle size that stands for the stones')."""
    return 0.5 * drag_coefficient * (1.0 - porosity) / porosity / spacing
