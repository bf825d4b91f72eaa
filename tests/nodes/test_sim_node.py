"""The simulation node in-process: parameters from the dataclasses, guards, publishing."""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from std_msgs.msg import Float64, Float64MultiArray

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
    listener.create_subscription(Float64MultiArray, '/valve/telemetry',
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
    dt = np.diff(data[:, 0])
    assert data.shape[1] == 5 and len(blocks) >= 30
    np.testing.assert_allclose(dt, 1 / 20000, rtol=1e-6)          # no sample lost or repeated
    assert data[0, 4] == 0.0 and data[-1, 4] == pytest.approx(50 / 60000)
    assert data[-1, 3] > 1e3 and data[:100, 3].max() < 1.0         # pressure follows the step
    listener.destroy_node()


def rclpy_node(context):
    import rclpy
    return rclpy.create_node('telemetry_listener', context=context)
