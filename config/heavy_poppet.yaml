# Heavy poppet of the paper's Tab. 1 (m = 0.0205 kg): chatters after a flow step of
# 50-500 L/min. Overrides only; every other parameter keeps its default.
/**:
  ros__parameters:
    mass: 0.0205
