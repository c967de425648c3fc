"""Time-step advice for MPS runs, shared by the solver's instability messages and ``tidemmps check``."""

# Δt √(g H)/l0 above which runs went unstable although their Courant number was near 0 (measured: unstable from
# 0.56, the still tank at l0 = 2.5 mm and the dam break at L/80 with Δt = 1 ms; every stable run ≤ 0.28;
# docs/validation/mps.md). ``tidemmps check`` warns above it; it is advice, not a limit the clock enforces.
GRAVITY_WAVE_LIMIT = 0.3
TIME_STEP_ADVICE = (f"lower time.dt (keep the gravity-wave number dt sqrt(g H)/l0 below {GRAVITY_WAVE_LIMIT}, "
                    "see tidemmps check) or time.courant")
