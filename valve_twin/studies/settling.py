"""Settings of the settling run of the fixed points (standard library only, so that the
`fixed-points` verb can show and check them without importing the integrator)."""

SETTLE_TIME_S = 0.5      # long enough for the slowest baseline focus (Re lambda = -54 /s)
SETTLE_RTOL = 1e-9
SETTLE_RATE_HZ = 1000.0  # output rate of the settling run [Hz]
