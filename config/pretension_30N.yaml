# Pretension of the paper's Tab. 2 (F_0 = 30 N): a Hopf instability of the partly open
# valve at 10 and 50 L/min (about 2.2 kHz).
/**:
  ros__parameters:
    pretension: 30.0
