"""Every numerical tolerance of the tests, named once with the reason for its size.

A test body compares against one of these names, never against a bare number.
"""

# --- round-off ------------------------------------------------------------------------------------------
LATTICE_EXACT_REL = 1e-10  # operators on a perfect lattice are exact up to round-off (f64, sums of ~30 terms)
STORED_WEIGHT_REL = 1e-6  # the PPE matrix on a perfect lattice: exact up to its f32-stored weights (2^-24 each, ~30)
HOST_KERNEL_REL = 1e-12  # a Taichi kernel and a NumPy re-evaluation of the same sum differ only by summation order
POSITION_ON_LATTICE_ABS = 1e-9  # [spacings] lattice sites are origin + (i + 1/2) l0, rounded once in f64
NEIGHBOR_RADIUS_TIE_REL = 1e-12  # a pair this close to the list radius may fall either side of |d| < r in f64

# --- published reference values -------------------------------------------------------------------------
PHYSICS_TABLE_ABS = 1e-4  # docs/physics.md §1.1 prints n0, λ/l0² and 2d/(λ n0) l0² to four decimals
# the smooth weight's lattice sum (with its own w_s(0)) against its plane integral π h²/7 per l0²: a lattice of a
# finite spacing differs from the continuum by its discretisation (measured 0.5 % at h = 3.1 l0, 0.1 % at 4.0 l0)
SMOOTH_LATTICE_INTEGRAL_REL = 0.01

# --- pressure solvers -----------------------------------------------------------------------------------
CG_TOLERANCE = 1e-12  # issue 2: in-kernel CG driven to a residual this small ...
CG_VS_DIRECT_REL = 1e-8  # issue 2: ... equals a scipy direct solve (κ(A) ~ 3e2 on the coarse dam break)
JACOBI_TOLERANCE = 1e-6  # the default mps.solver_tolerance; Jacobi reaches it in ~2000 sweeps at L/20
# ‖x − x*‖₂ ≤ ‖b − A x‖₂ / λ_min(A) holds exactly for an SPD matrix; this slack covers the eigensolver's
# round-off in λ_min and nothing else.
SPD_ERROR_BOUND_SLACK_REL = 1e-6
SOLVER_RESIDUAL_REPORT_REL = 1e-6  # the solver's reported ‖r‖/‖b‖ against NumPy's, both in f64

# --- physics against analytic and measured references (issue 2) ---------------------------------------
HYDROSTATIC_PRESSURE_REL = 0.02  # issue 2: time-mean pressure at depth within 2 % of ρ g depth after settling
FREE_SURFACE_OFFSET_L0 = 1.0  # [l0] time-mean still-water level within one spacing of the fill height
FREE_SURFACE_DRIFT_L0 = 0.25  # [l0] "no drift": mean level of the second half vs the first half of the record
# issue 15's still-tank criteria: the time-mean pressure at depth within 1 % of ρ g depth, the level within 0.25 l0
STILL_TANK_PRESSURE_REL = 0.01
STILL_TANK_LEVEL_L0 = 0.25
STILL_TANK_NOISE_RATIO = 3.0  # and the bottom pressure's temporal RMS at least 3 times below standard KO96's
STILL_WATER_SPEED_FRACTION = 0.1  # still water: spurious mean velocity below 10 % of the long-wave speed √(g h)
DAM_BREAK_FRONT_REL = 0.10  # issue 2: front Z = x/L within 10 % of Martin & Moyce (1952) for T ≤ 3
DAM_BREAK_HEIGHT_REL = 0.08  # issue 2: column height h/2L within 8 % for τ ≤ 3
# One common time shift, in T = t√(2g/L) units, added to the model time for both comparisons (the experiment's
# release delays its start; issue 2 allows ΔT ≤ 0.3). Chosen once from the front record at L/40, not per test.
DAM_BREAK_TIME_SHIFT_T = 0.2

# --- DEM blocks (issue 3) ---------------------------------------------------------------------------------
MASS_PROPERTIES_REL = 1e-12  # lattice sums of a rectangle equal ρWH and M(W²+H²)/12 exactly, up to round-off
INCLINE_ACCELERATION_REL = 0.03  # issue 3: sliding block within 3 % of g (sin θ − μ cos θ)
# A sticking block moves only by the elastic deflection of its contacts while it settles (≈ 0.01 d0 measured at
# 20°); slip of one spacing's hundredth over the remaining seconds would already show as an order more.
INCLINE_STICK_DRIFT_D0 = 0.01  # [d0] centroid travel between t = 1 s and t = 5 s when tan θ < μ
SUBSTEP_CHANGE_REL = 0.01  # issue 3: the incline acceleration with 20 sub-steps vs 10
RESTITUTION_REL = 0.10  # issue 3: measured restitution vs the contact law's continuous-time prediction
# Dropped on mound-top support discs the contacts are oblique (60°), so the stiff shear springs (α_ks = 20 α_kn)
# carry part of the impact and the paper's over-damping is weaker than on a flat floor (e ≈ 0.07 measured vs 0.003):
# "no rebound" here means less than a tenth of the impact speed.
SUPPORT_REBOUND_FRACTION = 0.10
STACK_CREEP_D0 = 0.01  # issue 3: [d0] creep of a resting stack over 10 s (after 1 s of settling)
# Free motion and pairwise contacts conserve momentum exactly in the symplectic update (forces are equal and
# opposite at one point); what remains is round-off of a few thousand sums in f64.
MOMENTUM_CONSERVATION_REL = 1e-9
# A flat drop of a symmetric block: spin only from round-off in the force sums (parallel atomic adds in changing
# order), amplified by the rocking mode of the contact springs. Relative to v_impact / (half the block width).
SYMMETRIC_SPIN_REL = 1e-8
IMPACT_OVERLAP_REL = 1e-3  # the impact ODE (solve_ivp, rtol 1e-9) against v*/ω, its closed form when undamped

# --- blocks in water, permeable mound (issue 4) ---------------------------------------------------------------
BUOYANCY_CONSISTENT_REL = 0.02  # issue 4: F_z of a fixed submerged block = ρ g V, consistent mode
BUOYANCY_PAPER_REL = 0.05  # issue 4: paper mode F_z / ρ g V = (H + r_elb) / H
# The MPS pressure settles in about 0.3 s after the start from p = 0; forces are averaged from then on, over
# 1.5 s: the tank's slowest sloshing modes (period ~0.7 s) move a block's 0.25 s-mean buoyancy by ±3-5 %.
SETTLING_TIME = 0.5  # [s]
FLOATING_DRAFT_REL = 0.05  # issue 4: equilibrium draft within 5 % of the block height
# Water level convention as in issue 2: the p = 0 line runs through the centres of the surface particles. The
# draft is the mean draft (the depth of the bottom face's midpoint): the block rolls by a few degrees in the
# still water's pressure noise, which lowers its lowest corner by (W/2) sin θ without any sinkage. The test runs
# at l0 = 5 mm: at 1 cm the water level beside the block is defined only to about l0/2 = 12 % of H (the highest
# particle centre gave a draft of +4.9 % of H, the mean of the column tops −6.8 %); at 5 mm the two read +1.8 %
# and −2.5 % (docs/validation/coupling.md).
SEEPAGE_HEAD_LOSS_REL = 0.10  # issue 4: head loss through the duct vs the drag law's integral
# The porous dam break's water volume per particle, read from the positions alone (the mean Voronoi cell of the
# deep-interior water over l0², exactly 1 on the initial lattice; test_coupling.interior_cell_area). The default
# damped source reads up to +0.72 % on four round-off paths, the KO96 source +3.8 % (docs/validation/mps.md,
# eleventh pass). Until issue 15 the reading was n0 over the mean singular n, with the same bound; that reading
# cannot see the volume of a source that holds another weight at n0 (the KO96 source read 0.9971-1.0001 on it).
POROUS_VOLUME_REL = 0.01
# A floating block released in settled water (l0 = d0 = 5 mm, 16 x 8 particles per block): its mechanical energy
# never exceeds the value at release (up to the pressure noise of the still water, a few percent of the release
# energy), and it decays.
ENERGY_GAIN_REL = 0.05
# The last 0.3 s (1.2 s after the release) hold less than this fraction of the release energy; a block that does
# not decay reads about 1. Measured 0.006-0.009 on four round-off paths (SSOR and dilu preconditioners, solver
# tolerances 1e-5 to 1e-7). At l0 = 1 cm the still water's pressure noise (±20 N/m on a 16 N/m weight) kept the
# floor at 0.07-0.54 of the release energy, path by path, which is why the test runs at 5 mm.
ENERGY_DECAY_FRACTION = 0.1

# --- offshore waves, the Boussinesq model (issue 5) -------------------------------------------------------------
ANALYTIC_TABLE_ABS = 1e-5  # the dispersion CSV prints c/√(gh) to six significant digits
PHASE_SPEED_VS_MODEL_REL = 0.005  # issue 5: measured phase speed within 0.5 % of the model relation, kh = 0.5 … 3
SOURCE_HEIGHT_REL = 0.02  # issue 5: the internal source makes the target height within 2 %
SPONGE_REFLECTION = 0.03  # issue 5: reflected / incident height at a sponge below 3 %
# The gauge method itself must see a bare wall: |A_R/A_I| of a reflecting wall is 1 up to the sponge on the
# generation side and the fit; below 0.9 the separation would be broken.
WALL_REFLECTION_MIN = 0.9
MASS_ROUNDOFF_REL = 1e-11  # closed basin: volume change / volume after ~10³ conservative updates in f64
SOLITARY_HEIGHT_REL = 0.03  # issue 5: solitary wave H/h = 0.1 keeps its height within 3 % over 20 depths
SOLITARY_CELERITY_REL = 0.01  # issue 5: ... and its celerity within 1 % of √(g (h + H))
# The scheme is second order in Δx at fixed Courant number (centred differences, leapfrog staggering): the
# observed order of the phase error between L/10, L/20 and L/40 must lie within ±0.5 of 2.
PHASE_ERROR_ORDER = (1.5, 2.5)
# Submerged bar (Beji & Battjes 1993, case A), gauges 4–7 (up-slope and crest). One common time shift, fitted at
# gauge 4, aligns the model's source phase with the experiment's clock. What the model reaches at dx = 2 cm:
# shape error (nRMS after each gauge's own best shift) 0.11 / 0.16 / 0.23 / 0.29 and phase lag 0 / 0.03 / 0.04 /
# 0.07 T; the bounds below hold that with margin and fail on a lost harmonic or a wrong celerity (an
# unshifted Peregrine-type model, B = 0, misses gauge 7 by more). Gauges 8–11 are reported, not bounded: there
# the free harmonics reach kh ≈ 3.5, past the model's range.
BAR_SHAPE_NRMS = 0.35
BAR_PHASE_ERROR_PERIODS = 0.1
# A steep solitary wave (H/h = 0.3) shoaling onto a 0.15 m shelf must trigger the breaking viscosity, which then
# removes energy: at least this fraction of the wave energy on the grid more than the same run without breaking.
BREAKING_ENERGY_LOSS_MIN = 0.05

# --- blocks touching solids (issue 13) ------------------------------------------------------------------------
# Block-law landings at d0 = 4, 2, 1 mm: the largest overlap, as a fraction of the contact reach, may differ between
# resolutions by what the lattice corner does (the corner particle sits d0/2 inside the outline); measured 1.08-1.16.
LANDING_OVERLAP_SPREAD = 1.3
AT_REST_SPEED = 1e-3  # [m/s] a landed block's centroid speed, and its corner speed omega x 1 cm, after 0.4 s
RESTING_SETTLING_TIME = 0.8  # [s] the water settles (0.5 s) and the blocks sink onto their contacts; means after it
RESTING_FORCE_REL = 0.03  # issue 13: time-mean fluid force within 3 % of rho g V, contact force within 3 % of W - B
LANDED_FLAT_DEG = 5.0  # issue 13: a block that lands flat ends within 5 degrees of flat
RISING_DRAFT_REL = 0.05  # issue 13: a light block's draft within 5 % of rho_b / rho x height
FALL_TIME_REL = 0.15  # issue 13: release to touch-down within 15 % of the drag-law estimate
TOUCH_DOWN_GAP = 0.001  # [m] "touched down": the centroid within this of its resting height
# The drag-law estimate of a rectangle falling broadside, depth along the motion half its width, high Reynolds number
# (Re ~ 4e4): C_D = 2.5-2.9 in the published wind-tunnel data of sharp-edged rectangular cylinders (Hoerner 1965,
# Fluid-Dynamic Drag, ch. 3; Nakaguchi, Hashimoto & Muto 1968), the middle taken; added mass C_A rho pi a^2 with
# C_A = 1.36 for a rectangle of side ratio 2 moving normal to its long side (DNV-RP-C205, table A-1).
DRAG_RECTANGLE_2_1 = 2.7
ADDED_MASS_RECTANGLE_2_1 = 1.36

# Issue 17, the soak: blocks resting on the mound under still water (scenes/soak_mound_blocks.toml, 60 s
# documented in docs/checkpoints.md; the test runs a part of it).
SOAK_CREEP_D0 = 0.01  # [d0] largest block displacement after settling
# Mean level of the three gauges against the fill level [l0]: the still-tank bound of issue 15. The rise is the
# MPS's surface lift (docs/validation/mps.md); 3 s read +1.31 to +2.67 mm (0.07-0.13 l0) on ten round-off paths
# (SSOR and dilu preconditioners). The water's mass itself is exact (no particle leaves).
SOAK_LEVEL_L0 = 0.25
SOAK_TEST_TIME = 3.0  # [s] simulated in the test (settled from 1 s)
