"""Run settings of the studies that the CLI shows and checks before anything is computed
(standard library only: importing it loads no integrator)."""

from valve_twin.contract import OUTPUT_RATE_HZ

SETTLE_TIME_S = 0.5      # long enough for the slowest baseline focus (Re lambda = -54 /s)
SETTLE_RTOL = 1e-9
SETTLE_RATE_HZ = 1000.0  # output rate of the fixed points' settling run [Hz]

INDICATOR_SAMPLE_RATE_HZ = OUTPUT_RATE_HZ   # output rate of the run the indicators analyse [Hz]

DEFAULT_DURATION = 0.2         # [s] the paper's runs: each case of a sweep
DEFAULT_RTOL = 1e-6


BIFURCATION_AXES = {
    # name: (default range in the field's SI unit, spacing, fixed overrides of every case)
    'pretension': ((2.0, 90.0), 'linear', {}),            # Tab. 2 spans 30-90 N
    'mass': ((0.0005, 0.0305), 'geometric', {'pretension': 30.0}),    # Tab. 1's masses
    'damping': ((1.0, 100.0), 'geometric', {'pretension': 30.0}),     # no Hopf from ~100
}
"""The second axes of study `bifurcation`: the baseline valve (F0 = 0.35 N) has no Hopf
point, so the mass and damping axes are taken at F0 = 30 N (docs/stability.md)."""
BIFURCATION_FLOWS_LPM = (1.0, 300.0)     # [L/min] geometric: lift-off 0.8-5, q_H 1.3-190
BIFURCATION_SIZE = (100, 100)            # cells along flow, along the parameter
BIFURCATION_QUICK_SIZE = (12, 10)
