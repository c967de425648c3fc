"""The data contract: the types that cross the boundaries between the layers of tidemmps.

Physics packages, the simulation loop, probes and recorders all import from here, and from nowhere above them:

- ``kinds``     the one definition of the particle kind codes (fluid, wall, dummy)
- ``particles`` :class:`ParticleSet`, the initial particles a scene's geometry produces (host, NumPy)
- ``frames``    what a run hands out while it goes on: :class:`Snapshot` (one output frame) and its parts,
                :class:`StepStats` (one step's statistics), :class:`Event`
- ``run_info``  :class:`RunInfo`, the static facts a recorder needs before the first step
- ``stage``     :class:`Stage`, the interface every solver and exchange offers the loop, and :class:`Health`
- ``recorder``  :class:`Recorder`, the interface every output sink implements
- ``tables``    :class:`SceneModel`, the strict base of every scene table (and of each probe's table)

Nothing here imports Taichi, a solver or a recorder.
"""
