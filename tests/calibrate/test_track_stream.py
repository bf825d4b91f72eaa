"""Joining a rig's topics into the tracker's blocks (`calibrate.track_stream`)."""

from __future__ import annotations

import numpy as np

from valve_twin.calibrate.track_stream import StreamJoiner

T0 = 1_767_225_600_000_000_000           # ns: stamps since 1970, as a rig's
DT = 50_000                              # ns: 20 kHz


def test_flow_and_lift_are_put_on_the_pressure_stamps():
    join = StreamJoiner(decide_s=0.001)
    join.add_flow(1e-3)                  # before any pressure: at the first stamp
    for k in range(40):
        if k == 20:
            join.add_flow(2e-3)          # timed by the newest pressure stamp, k = 19
        join.add_pressure(T0 + k * DT, 1e5 + k)
        join.add_lift(T0 + k * DT, 1e-4 * k)
    t, q, p, x = join.take()             # up to the newest flow: the rest waits for it
    assert join.use_lift is True and join.origin_ns == T0
    np.testing.assert_allclose(t, np.arange(20) * 5e-5, atol=1e-12)
    np.testing.assert_allclose(p, 1e5 + np.arange(20))
    np.testing.assert_allclose(x, 1e-4 * np.arange(20), rtol=1e-12)
    np.testing.assert_allclose(q, np.linspace(1e-3, 2e-3, 20))
    assert join.take() is None
    for k in range(40, 2000):            # 0.1 s without flow: the last one is held
        join.add_pressure(T0 + k * DT, 0.0)
        join.add_lift(T0 + k * DT, 0.0)
    t, q, p, x = join.take()
    assert t[0] == 20 * 5e-5 and t.size == 1980 and np.all(q == 2e-3)


def test_late_samples_are_dropped_and_gaps_counted():
    join = StreamJoiner(decide_s=0.001, hold_s=0.001)
    join.add_flow(0.0)
    for k in list(range(30)) + list(range(35, 50)):      # 5 samples lost
        join.add_pressure(T0 + k * DT, 0.0)
    t, q, p, x = join.take()
    assert x is None and join.use_lift is False and t.size == 45
    assert join.lost == 5                # the gap from 29 to 35 misses 30..34
    join.add_pressure(T0 + 10 * DT, 0.0)                # not after the last taken
    join.add_pressure(T0 + 50 * DT, 0.0)
    t, *_ = join.take()
    assert join.dropped_late == 1 and t.tolist() == [50 * 5e-5]
