"""Run settings of the studies that the CLI shows and checks before anything is computed
(standard library only: importing it loads no integrator)."""

from valve_twin.contract import OUTPUT_RATE_HZ

SETTLE_TIME_S = 0.5      # long enough for the slowest baseline focus (Re lambda = -54 /s)
SETTLE_RTOL = 1e-9
SETTLE_RATE_HZ = 1000.0  # output rate of the fixed points' settling run [Hz]

INDICATOR_SAMPLE_RATE_HZ = OUTPUT_RATE_HZ   # output rate of the run the indicators analyse [Hz]

DEFAULT_DURATION = 0.2         # [s] the paper's runs: each case of a sweep
DEFAULT_RTOL = 1e-6
