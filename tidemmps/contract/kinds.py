"""Particle kind codes: the one definition, as stored in the particle fields, in ``RunInfo.particle_kind`` and in
``/particles/kind`` of ``run.h5``.

FLUID particles are water (including the water inside a permeable mound); WALL particles do not move and take part
in the pressure equation (with ``mps.wall_pressure = "mirrored"``, as Neumann neighbours whose pressure is read from
the water after the solve); DUMMY particles are the outer wall layers, counted only in the number density.
REMOVED particles have left the water (a drain, an open side of the domain): they are parked past the particles in
the simulation, and their position, velocity and pressure in the output are NaN from then on.
"""

FLUID, WALL, DUMMY, REMOVED = 0, 1, 2, 3
KIND_NAMES = {FLUID: "fluid", WALL: "wall", DUMMY: "dummy", REMOVED: "removed"}
PARTICLE_KIND_LEGEND = ",".join(f"{code}={name}" for code, name in KIND_NAMES.items())  # "0=fluid,1=wall,2=dummy"
