"""The simulation node in-process: parameters from the dataclasses, guards, publishing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from std_msgs.msg import Float64, Float64MultiArray

from valve_twin.contract import N_TELEMETRY, OUTPUT_RATE_HZ, P, Q, T, TELEMETRY, X
from valve_twin.core.params import field_names, ValveParams
from valve_twin.core.run_config import SimConfig
from valve_twin.nodes._convert import telemetry_array
from valve_twin.nodes.sim_node import SimNode, TELEMETRY_QOS


@pytest.fixture
def node(context):
    sim = SimNode(context=context,
                  parameter_overrides=[Parameter('real_time_factor', value=0.0)])
    sim._timer.cancel()            # the tests drive the chunks themselves (run_chunk)
    yield sim
    sim.destroy_node()


def test_every_dataclass_field_is_a_declared_parameter(node):
    for name in field_names(ValveParams) + field_names(SimConfig):
        assert node.has_parameter(name), name
    mass = node.describe_parameter('mass')
    assert 'kg' in mass.description and 'App. A' in mass.description
    assert mass.floating_point_range[0].to_value == 10.0
    assert node.get_parameter('mass').value == ValveParams().mass


def test_invalid_parameter_is_refused_with_a_reason_and_the_old_value_stays(node):
    result = node.set_parameters([Parameter('mass', value=0.0)])[0]
    assert not result.successful and 'mass' in result.reason
    result = node.set_parameters([Parameter('discharge_law', value='laminar')])[0]
    assert not result.successful and 'discharge_law' in result.reason
    assert node.get_parameter('mass').value == ValveParams().mass
    assert node.model_params.current.mass == ValveParams().mass


def test_valid_parameter_change_reaches_the_integrator(node):
    result = node.set_parameters([Parameter('mass', value=0.0205)])[0]
    assert result.successful
    assert node.session.model.params.mass == 0.0205
    assert node.set_parameters([Parameter('damping', value=20)])[0].successful   # an int
    assert node.session.model.params.damping == 20.0


def test_bad_flow_commands_are_rejected_and_the_sim_keeps_publishing(node):
    node._on_flow(Float64(data=1e-3))
    node.run_chunk()
    published = node.samples_published
    for bad in (math.nan, math.inf, 5.0):
        node._on_flow(Float64(data=bad))
        node.run_chunk()
    assert node.rejected_commands == 3 and 'limit' in node.last_rejection
    assert node.flow == 1e-3
    assert node.samples_published > published
    assert node.timing()['rejected_commands'] == 3


def test_clamping_policy(node):
    assert node.set_parameters([Parameter('bad_command', value='clamp')])[0].successful
    node._on_flow(Float64(data=-5.0))
    assert node.flow == -SimConfig().flow_limit and node.rejected_commands == 1


def test_telemetry_blocks_are_continuous_and_follow_a_flow_step(context, node):
    listener = rclpy_node(context)
    blocks = []
    listener.create_subscription(Float64MultiArray, TELEMETRY,
                                 lambda m: blocks.append(telemetry_array(m)), TELEMETRY_QOS)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    executor.add_node(listener)
    for i in range(40):
        if i == 10:
            node._on_flow(Float64(data=50 / 60000))
        node.run_chunk()
        executor.spin_once(timeout_sec=0.05)
    for _ in range(20):
        executor.spin_once(timeout_sec=0.05)
    data = np.concatenate(blocks)
    dt = np.diff(data[:, T])
    assert data.shape[1] == N_TELEMETRY and len(blocks) >= 30
    np.testing.assert_allclose(dt, 1 / OUTPUT_RATE_HZ, rtol=1e-6)  # no sample lost or repeated
    assert data[0, Q] == 0.0 and data[-1, Q] == pytest.approx(50 / 60000)
    assert data[-1, P] > 1e3 and data[:100, P].max() < 1.0         # pressure follows the step
    listener.destroy_node()


def rclpy_node(context):
    import rclpy
    return rclpy.create_node('telemetry_listener', context=context)


def test_the_scalar_topics_come_at_scalar_rate_without_aliasing(context):
    """A 645 Hz chatter (m = 0.0305 kg at 100 L/min): every 20th sample would show it at
    355 Hz; /valve/displacement has one sample per ms of sim time, the low-passed lift,
    and /valve/envelope the min and max of the full-rate lift over each millisecond."""
    from valve_twin.nodes._convert import envelope_array
    from valve_twin.nodes.graph_topics import DISPLACEMENT, ENVELOPE
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    burst = QoSProfile(depth=100, reliability=ReliabilityPolicy.BEST_EFFORT)   # a chunk's 20
    sim = SimNode(context=context, parameter_overrides=[
        Parameter('real_time_factor', value=1.0), Parameter('mass', value=0.0305),
        Parameter('initial_flow', value=100 / 60000)])
    sim._timer.cancel()
    listener = rclpy_node(context)
    x_low, env, blocks = [], [], []
    listener.create_subscription(Float64, DISPLACEMENT, lambda m: x_low.append(m.data), burst)
    listener.create_subscription(Float64MultiArray, ENVELOPE,
                                 lambda m: env.append(envelope_array(m).copy()), TELEMETRY_QOS)
    listener.create_subscription(Float64MultiArray, TELEMETRY,
                                 lambda m: blocks.append(telemetry_array(m)), TELEMETRY_QOS)
    executor = SingleThreadedExecutor(context=context)
    for n in (sim, listener):
        executor.add_node(n)
    from valve_twin.integrate.session import advance
    for _ in range(500):                          # the listener matched every publisher
        executor.spin_once(timeout_sec=0.01)
        if sim.pub_x.get_subscription_count() and sim.pub_envelope.get_subscription_count() \
                and sim.pub_telemetry.get_subscription_count():
            break
    for k in range(1, 31):                        # 30 chunks of 20 ms, published as live
        sim._publish(advance(sim.session, 0.02 * k))
        for _ in range(100):
            executor.spin_once(timeout_sec=0.01)
            if len(env) == k and len(x_low) >= 20 * k + 1:
                break
    data, env = np.concatenate(blocks), np.concatenate(env)
    t, x = data[:, T], data[:, X]
    assert len(x_low) == env.shape[0] == 30 * 20 + 1           # 1 kHz of sim time, from t = 0
    np.testing.assert_allclose(np.diff(env[:, 0]), 1e-3, atol=1e-12)
    j = 100                                                    # the interval ending at 0.1 s
    sel = (t > env[j - 1, 0] + 1e-9) & (t <= env[j, 0] + 1e-9)
    assert env[j, 1] == x[sel].min() and env[j, 2] == x[sel].max()
    late = t > 0.3                                             # the chatter
    freq = np.fft.rfftfreq(int(late.sum()), 1 / OUTPUT_RATE_HZ)
    spec = np.abs(np.fft.rfft(x[late] - x[late].mean()))
    f_chatter = freq[np.argmax(spec)]
    assert 550 < f_chatter < 750                               # above the 500 Hz Nyquist
    low = np.array(x_low)[301:]                                # the same span at 1 kHz
    naive = x[late][::20]
    def peak_near(y, f):
        a = np.abs(np.fft.rfft((y - y.mean()) * np.hanning(y.size)))
        fr = np.fft.rfftfreq(y.size, 1e-3)
        return a[np.abs(fr - f) < 15].max() / np.hanning(y.size).sum() * 2
    alias = 1000 - f_chatter
    assert peak_near(naive, alias) > 1e-5                       # plain picking: a false peak
    assert peak_near(low, alias) < 1e-3 * peak_near(naive, alias)
    band = env[300:, 2] - env[300:, 1]                         # max - min per millisecond
    assert np.median(band) > 0.5 * np.ptp(x[late])             # the chatter shows
    for n in (sim, listener):
        n.destroy_node()
