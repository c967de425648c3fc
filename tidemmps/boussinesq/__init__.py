"""Offshore waves: the modified Boussinesq model of Madsen & Sørensen (1992) in one horizontal dimension.

- ``dispersion``  the model's linear dispersion relation (and Airy's), wavenumber from frequency, group speed
- ``grid``        the staggered grid (η at cell centres, P at faces) and the still-water depth h(x)
- ``makers``      wave makers: the internal Gaussian mass source (regular, irregular JONSWAP, solitary) and the
                  solitary-wave initial condition
- ``damping``     sponge layers and the breaking eddy viscosity of Kennedy et al. (2000)
- ``tridiagonal`` the implicit momentum solve: LAPACK (factor once, solve per step) or a Taichi kernel
- ``solver``      ``BoussinesqSolver.step()``: continuity explicit and conservative, momentum with the dispersive
                  terms implicit, nonlinear terms by predictor–corrector

Equations and scheme: ``docs/physics.md`` §8, with the choices made here and their measurements in
``docs/validation/boussinesq.md``. A Boussinesq-only scene builds no particle field.
"""
