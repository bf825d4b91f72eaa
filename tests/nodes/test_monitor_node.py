"""The monitor node in-process: parameters, the alarm topic and its diagnostics."""

from __future__ import annotations

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Bool, Float64MultiArray

from valve_twin.contract import (CHATTER, DIAGNOSTICS, OUTPUT_RATE_HZ, STATUS_MONITOR,
                                 TELEMETRY)
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import ValveModel, lpm_to_si
from valve_twin.core.params import ValveParams, field_names
from valve_twin.integrate.session import simulate_rodas
from valve_twin.monitor.config import MonitorConfig
from valve_twin.nodes._convert import telemetry_block
from valve_twin.nodes.graph_topics import DEFAULT_QOS
from valve_twin.nodes.monitor_node import ALARM_QOS, MonitorNode, TELEMETRY_QOS


@pytest.fixture
def monitor(context):
    node = MonitorNode(context=context,
                       parameter_overrides=[Parameter('pretension', value=30.0)])
    yield node
    node.destroy_node()


def test_every_detector_and_model_field_is_a_parameter(monitor):
    for name in field_names(MonitorConfig) + field_names(ValveParams):
        assert monitor.has_parameter(name), name
    result = monitor.set_parameters([Parameter('amplitude_off', value=0.5)])[0]
    assert not result.successful and 'amplitude_off' in result.reason
    assert monitor.config_params.current.amplitude_off == MonitorConfig().amplitude_off


def test_streamed_chatter_raises_the_latched_alarm(context, monitor):
    model = ValveModel(ValveParams(pretension=30.0))
    traj = simulate_rodas(model, constant_flow(lpm_to_si(50.0)), 0.3, rate_hz=OUTPUT_RATE_HZ)
    source = rclpy.create_node('telemetry_source', context=context)
    pub = source.create_publisher(Float64MultiArray, TELEMETRY, TELEMETRY_QOS)
    executor = SingleThreadedExecutor(context=context)
    for node in (monitor, source):
        executor.add_node(node)
    for _ in range(20):                       # let discovery match the endpoints
        executor.spin_once(timeout_sec=0.02)
    for i in range(0, traj.t.size, 400):     # the whole stream at once (15 blocks < depth)
        pub.publish(telemetry_block(traj.t[i:i + 400], traj.y[i:i + 400],
                                    traj.q[i:i + 400]))
    for _ in range(3000):                     # until analysed and labelled (the worker)
        executor.spin_once(timeout_sec=0.01)
        if monitor.analysed == traj.t.size and monitor.monitor.detector.label == 'periodic':
            break
    assert monitor.analysed == monitor.received == traj.t.size
    assert monitor.figures()['samples_lost'] == 0
    assert [on for _, on, _ in monitor.alarm_times] == [True]
    # a late subscriber gets the latched state (transient local)
    late = rclpy.create_node('late_listener', context=context)
    got, diags = [], []
    late.create_subscription(Bool, CHATTER, lambda m: got.append(m.data), ALARM_QOS)
    late.create_subscription(DiagnosticArray, DIAGNOSTICS, diags.append, DEFAULT_QOS)
    executor.add_node(late)
    for _ in range(200):
        executor.spin_once(timeout_sec=0.02)
        if got and diags:
            break
    assert got == [True]
    status = next(s for d in diags for s in d.status if s.name == STATUS_MONITOR)
    values = {kv.key: kv.value for kv in status.values}
    assert values['alarm'] == 'true' and values['label'] == 'periodic'
    assert 2100.0 <= float(values['dominant_hz']) <= 2900.0
    for key in ('band_pretension', 'impacts_per_s', 'amplitude_of_stroke',
                'finite_time_lambda_1', 'sali'):
        assert np.isfinite(float(values[key])), key
    for node in (source, late):
        node.destroy_node()


def test_stable_cell_with_nan_samples_and_a_gap_raises_nothing(context, monitor):
    model = ValveModel(ValveParams(pretension=30.0))
    traj = simulate_rodas(model, constant_flow(lpm_to_si(100.0)), 0.3, rate_hz=OUTPUT_RATE_HZ)
    y = traj.y.copy()
    y[500:520, 0] = np.nan                           # NaN lift samples
    keep = np.ones(traj.t.size, dtype=bool)
    keep[3000:4000] = False                          # a 50 ms gap in the stream
    for i in range(0, traj.t.size, 400):
        sel = slice(i, i + 400)
        k = keep[sel]
        if k.any():
            monitor.on_telemetry(telemetry_block(traj.t[sel][k], y[sel][k], traj.q[sel][k]))
    assert monitor.alarm_times == []
    figures = monitor.figures()
    assert figures['alarm'] == 'false' and figures['samples_analysed'] == int(keep.sum())
    assert figures['samples_received'] == int(keep.sum()) and figures['samples_lost'] == 1000
    assert figures['samples_skipped'] == 0


def test_malformed_telemetry_is_ignored(context, monitor):
    bad = Float64MultiArray(data=[1.0, 2.0, 3.0])
    monitor.on_telemetry(bad)
    assert monitor.monitor is None


def test_the_monitor_follows_the_sims_model_live(context, monitor):
    """The sim's /valve/model (latched) sets the monitor's model at start and on every
    live change: a mass set on the sim reaches the model the exponents integrate."""
    from valve_twin.nodes.sim_node import SimNode
    sim = SimNode(context=context, parameter_overrides=[Parameter('real_time_factor', value=0.0),
                                                        Parameter('pretension', value=60.0)])
    sim._timer.cancel()
    executor = SingleThreadedExecutor(context=context)
    for node in (sim, monitor):
        executor.add_node(node)

    def spin_until(predicate):
        for _ in range(1000):
            if predicate():
                return
            executor.spin_once(timeout_sec=0.01)
        raise AssertionError('the monitor did not take the model')
    spin_until(lambda: monitor.model.params.pretension == 60.0)      # the latched start
    assert monitor.get_parameter('pretension').value == 60.0
    assert sim.set_parameters([Parameter('mass', value=0.0205)])[0].successful
    spin_until(lambda: monitor.model.params.mass == 0.0205)
    assert monitor.get_parameter('mass').value == 0.0205
    assert monitor.model.params == sim.session.model.params
    sim.destroy_node()
