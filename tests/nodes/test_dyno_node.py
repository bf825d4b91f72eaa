"""The dyno node in-process: profile parameters, sim time, and driving the sim node."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray

from valve_twin.core.flow_input import flow_at
from valve_twin.core.params import field_names
from valve_twin.core.run_config import DynoConfig
from valve_twin.nodes._convert import stamp, telemetry_array
from valve_twin.nodes.dyno_node import DynoNode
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
    pub = clock_node.create_publisher(Clock, '/clock', 10)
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


def test_the_dyno_sine_drives_the_sim(context, dyno):
    sim = SimNode(context=context, parameter_overrides=[Parameter('real_time_factor', value=0.0)])
    sim._timer.cancel()            # the test drives the chunks itself (run_chunk)
    listener = rclpy.create_node('listener', context=context)
    blocks = []
    listener.create_subscription(Float64MultiArray, '/valve/telemetry',
                                 lambda m: blocks.append(telemetry_array(m)), TELEMETRY_QOS)
    executor = SingleThreadedExecutor(context=context)
    for node in (sim, dyno, listener):
        executor.add_node(node)
    for _ in range(200):                       # 200 chunks of 0.02 s sim time = 4 s
        sim.run_chunk()
        executor.spin_once(timeout_sec=0.005)
        executor.spin_once(timeout_sec=0.005)
    data = np.concatenate(blocks)
    t, q = data[:, 0], data[:, 4]
    later = t > 0.5
    # the commanded flow follows the 8 Hz sine of the dyno between 0 and 100 L/min,
    # delayed by at most a few chunks of command latency
    assert q[later].max() == pytest.approx(100 / 60000, rel=0.05)
    assert q[later].min() == pytest.approx(0.0, abs=5 / 60000)
    assert dyno.published > 0 and sim.rejected_commands == 0
    for node in (sim, listener):
        node.destroy_node()
