"""Probes: measurements taken from every output frame, one kind per module.

Adding a probe kind is this package's one registration: write ``<kind>.py`` with its table (a
:class:`~tidemmps.diagnostics.probes.base.ProbeTable`) and its :class:`~tidemmps.diagnostics.probes.base.Probe`,
and add the class to :data:`PROBE_TYPES` below. The scene schema, ``tidemmps check``, the recorders and the
scene reference pick it up from here (``docs/architecture.md``, "Adding a probe").
"""

from tidemmps.diagnostics.probes.base import Probe, ProbeContext, ProbeTable
from tidemmps.diagnostics.probes.block_motion import BlockMotionProbe
from tidemmps.diagnostics.probes.block_pickup import BlockPickupProbe
from tidemmps.diagnostics.probes.block_pose import BlockPoseProbe
from tidemmps.diagnostics.probes.column_height import ColumnHeightProbe
from tidemmps.diagnostics.probes.front import FrontProbe
from tidemmps.diagnostics.probes.pressure import PressureProbe
from tidemmps.diagnostics.probes.velocity import VelocityProbe
from tidemmps.diagnostics.probes.wall_pressure import WallPressureProbe
from tidemmps.diagnostics.probes.water_level import WaterLevelProbe

# The registered probe kinds, in the order the scene reference lists them.
PROBE_TYPES: tuple[type[Probe], ...] = (PressureProbe, WallPressureProbe, VelocityProbe, WaterLevelProbe, FrontProbe,
                                        ColumnHeightProbe, BlockPoseProbe, BlockMotionProbe, BlockPickupProbe)
PROBES_BY_KIND: dict[str, type[Probe]] = {probe.kind: probe for probe in PROBE_TYPES}


def build_probe(table: ProbeTable, context: ProbeContext) -> Probe:
    """The probe of one validated ``[[probe]]`` table."""
    return PROBES_BY_KIND[table.kind].from_table(table, context)


__all__ = ["PROBE_TYPES", "PROBES_BY_KIND", "Probe", "ProbeContext", "ProbeTable", "build_probe"]
