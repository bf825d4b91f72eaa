"""The dyno node in-process: profile parameters, sim time, and driving the sim node."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from valve_twin.contract import CLOCK, FLOW_COMMAND, FLOW_RATE, Q, T, TELEMETRY
from valve_twin.core.flow_input import flow_at
from valve_twin.core.params import field_names
from valve_twin.core.run_config import DynoConfig
from valve_twin.nodes._convert import command_array, stamp, telemetry_array
from valve_twin.nodes.dyno_node import DynoNode
from valve_twin.nodes.graph_topics import COMMAND_BLOCK_QOS, COMMAND_QOS, DEFAULT_QOS
from valve_twin.nodes.sim_node import SimNode, TELEMETRY_QOS


@pytest.fixture
def dyno(context):
    node = DynoNode(context=context, parameter_overrides=[Parameter('use_sim_time', value=True)])
    yield node
    node.destroy_node()


def test_every_field_is_a_parameter_and_bad_profiles_are_refused(dyno):
    for name in field_names(DynoConfig):
        assert dyno.has_parameter(name), name
    result = dyno.set_parameters([Parameter('profile', value='csv')])[0]
    assert not result.successful and 'csv_path' in result.reason
    result = dyno.set_parameters([Parameter('frequency', value=-8.0)])[0]
    assert not result.successful and 'frequency' in result.reason
    assert dyno.set_parameters([Parameter('profile', value='constant'),
                                Parameter('q', value=1e-3)])[0].successful
    assert dyno.flow_now() == 1e-3


def test_the_profile_runs_on_sim_time(context, dyno):
    clock_node = rclpy.create_node('clock_source', context=context)
    pub = clock_node.create_publisher(Clock, CLOCK, DEFAULT_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(dyno)
    executor.add_node(clock_node)
    t_sim = 0.0123
    for _ in range(50):
        pub.publish(Clock(clock=stamp(t_sim)))
        executor.spin_once(timeout_sec=0.02)
        if abs(dyno.get_clock().now().nanoseconds * 1e-9 - t_sim) < 1e-9:
            break
    assert dyno.flow_now() == pytest.approx(flow_at(t_sim, dyno.spec))
    clock_node.destroy_node()


def _drive(context, dyno, seconds: float) -> tuple[np.ndarray, SimNode]:
    """Run sim and dyno in one executor, the sim chunk by chunk as fast as possible (each
    chunk 0.1 s of sim time; the dyno's look-ahead covers it); the telemetry rows."""
    sim = SimNode(context=context, parameter_overrides=[Parameter('real_time_factor', value=0.0)])
    sim._timer.cancel()            # the test drives the chunks itself (run_chunk)
    listener = rclpy.create_node('listener', context=context)
    blocks = []
    listener.create_subscription(Float64MultiArray, TELEMETRY,
                                 lambda m: blocks.append(telemetry_array(m)), TELEMETRY_QOS)
    executor = SingleThreadedExecutor(context=context)
    for node in (sim, dyno, listener):
        executor.add_node(node)
    for _ in range(500):                     # the dyno's latched first block reaches the sim
        executor.spin_once(timeout_sec=0.01)
        if sim.commands.active:
            break
    assert sim.commands.active
    while sim.session.t_emitted < seconds:
        sim.run_chunk()
        blocks_before = sim.commands.blocks
        for _ in range(200):                 # until the dyno answered this chunk's /clock
            executor.spin_once(timeout_sec=0.01)
            if sim.commands.blocks > blocks_before and \
                    sum(b.shape[0] for b in blocks) >= sim.samples_published:
                break
    for node in (sim, listener):
        executor.remove_node(node)
        node.destroy_node()
    return np.concatenate(blocks), sim


@pytest.mark.parametrize('profile', [
    [('profile', 'sine')],                                      # the default 8 Hz sine
    [('profile', 'ramp'), ('q0', 0.0), ('q1', 1e-3), ('t_start', 0.1), ('t_end', 0.4)],
    [('profile', 'sequence'), ('levels', '0.0, 0.0008, 0.0003'), ('dwell', 0.13)],
])
def test_the_profile_reaches_the_valve_sample_by_sample(context, profile):
    """The telemetry's q column is the dyno's profile to within one dyno sample (1 ms): no
    20 ms staircase of one command per /clock tick."""
    dyno = DynoNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('lookahead', value=0.3),
        *[Parameter(k, value=v) for k, v in profile]])
    data, sim = _drive(context, dyno, 0.6)
    t, q = data[:, T], data[:, Q]
    near = np.array([[flow_at(ti + s, dyno.spec) for s in (-1e-3, -5e-4, 0.0, 5e-4, 1e-3)]
                     for ti in t])
    slack = 1e-9 + 1e-3 * np.ptp(near)
    assert np.all(q >= near.min(axis=1) - slack) and np.all(q <= near.max(axis=1) + slack)
    assert np.ptp(q) > 0.5 * np.ptp(near)     # the profile moves over the run
    assert sim.rejected_commands == 0 and sim.commands.starved_s == 0.0
    assert dyno.published > 0
    dyno.destroy_node()


def test_the_dyno_samples_at_its_rate_and_phase_on_sim_time(context, dyno):
    """/dyno/flow_rate: one sample per 1/rate of sim time, the 8 Hz sine from 0 to 100 L/min
    with its phase (q = 50 L/min rising at t = 0); the block covers the look-ahead."""
    from std_msgs.msg import Float64
    clock_node = rclpy.create_node('clock_source', context=context)
    pub = clock_node.create_publisher(Clock, CLOCK, DEFAULT_QOS)
    got, blocks = [], []
    clock_node.create_subscription(Float64, FLOW_RATE, lambda m: got.append(m.data),
                                   COMMAND_QOS)
    clock_node.create_subscription(Float64MultiArray, FLOW_COMMAND,
                                   lambda m: blocks.append(command_array(m).copy()),
                                   COMMAND_BLOCK_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(dyno)
    executor.add_node(clock_node)
    for k in range(1, 26):                  # 25 ticks of 20 ms: 0.5 s of sim time
        pub.publish(Clock(clock=stamp(0.02 * k)))
        for _ in range(100):
            executor.spin_once(timeout_sec=0.01)
            if abs(dyno.now_s() - 0.02 * k) < 1e-9 and dyno._next_k == 20 * k + 1:
                break
    assert dyno.published >= 480             # 1 kHz of sim time, whatever the clock's rate
    for _ in range(2000):                    # every sample arrives (reliable)
        if len(got) >= dyno.published:
            break
        executor.spin_once(timeout_sec=0.01)
    assert len(got) == dyno.published
    def sine(t):                             # the default profile, written out
        return 50 / 60000 * (1 + np.sin(2 * np.pi * 8.0 * t))
    q = np.array(got)                        # from the first tick's sample on: k = 20 ...
    np.testing.assert_allclose(q, sine((20 + np.arange(q.size)) / 1000), rtol=1e-12)
    last = blocks[-1]                        # the look-ahead block of the last tick
    ahead = dyno.config.current.lookahead
    assert round(last[0, 0] / 0.02) * 0.02 == pytest.approx(last[0, 0])   # sent at a tick
    assert 0.5 - 0.25 * ahead - 0.02 <= last[0, 0] <= 0.5                  # ... and recently
    assert last[-1, 0] == pytest.approx(last[0, 0] + ahead)
    assert np.allclose(np.diff(last[:, 0]), 1e-3)
    np.testing.assert_allclose(last[:, 1], sine(last[:, 0]), rtol=1e-12)
    clock_node.destroy_node()
