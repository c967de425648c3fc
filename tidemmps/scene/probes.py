"""``[[probe]]``: the tables of the registered probe kinds (``tidemmps.diagnostics.probes``), one per ``kind``."""

from __future__ import annotations

from typing import Annotated, Union

from pydantic import Field

from tidemmps.diagnostics.probes import PROBE_TYPES

ProbeEntry = Annotated[Union[tuple(probe.Table for probe in PROBE_TYPES)], Field(discriminator="kind")]
