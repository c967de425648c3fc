"""Limits of a scene, checked before anything is allocated: what one run may build, and what numbers a scene holds.

A tiny spacing or a huge domain is a typo far more often than a plan, and without a limit ``check`` would allocate
for minutes or exhaust the memory before saying anything. The size limits admit the largest runs one GPU holds:
about 140 bytes of host memory per lattice site while the particles are built (4 µs each on one core), and a wave
grid of ten million cells. The magnitude limits keep every product or quotient of a few scene numbers far from
overflow and underflow. The checks read these names at call time (``limits.MAX_...``), so that a test may lower
them.
"""

from __future__ import annotations

MAX_LATTICE_SITES = 5e7  # sites of l0 in the domain box (MPS water): ~7 GB and ~3 min to build on the host
MAX_BLOCK_PARTICLES = 1e7  # block particles of every [[block]] and [[block_row]] together, at d0
MAX_BLOCKS = 1e5  # blocks of every [[block]] and [[block_row]] together
MAX_SUPPORT_DISCS = 1e7  # support discs of every [[support]] and mound with supports together
MAX_WAVE_CELLS = 1e7  # cells of the Boussinesq grid
# |x| of every real number of a scene but 0 (not [output]) lies in [MIN_MAGNITUDE, MAX_MAGNITUDE] [SI]: more than a
# million km, 30 years or 1e9 kg/m^3 is a typo, and so is 1e-31 of anything; within these bounds a product or quotient
# of ten scene numbers stays within double precision (1e154 squared overflows, 1e-300 squared is 0).
MIN_MAGNITUDE = 1e-30
MAX_MAGNITUDE = 1e9
MAX_STEPS = 1e12  # time.stop / time.dt: beyond it t + dt loses most of dt's digits (the clock stalls at 4.5e15)
