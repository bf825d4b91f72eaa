"""The sim's control services driven by rclpy clients: pause, resume, step, reset; the dyno
and the monitor follow a pause and a reset; the diagnostics say the current state."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger

from valve_twin.contract import (CLOCK, LOCK_KEYS, OUTPUT_RATE_HZ, P, SIM_PAUSE, SIM_RESET,
                                 SIM_RESET_TO_STATE, SIM_RESUME, SIM_SERVICES, SIM_STEP,
                                 STATUS_MONITOR, STATUS_SIM, T, TELEMETRY, V, X)
from valve_twin.nodes._convert import telemetry_array
from valve_twin.nodes._sim_control import (ERROR, HeldLevel, HOLD_S, reset_state, step_target,
                                           WARN)
from valve_twin.nodes.graph_topics import DEFAULT_QOS, TELEMETRY_QOS
from valve_twin.nodes.sim_node import SimNode

DT = 1.0 / OUTPUT_RATE_HZ


class Graph:
    """Nodes in one executor, a telemetry and /clock listener, Trigger clients of the sim."""

    def __init__(self, context, sim: SimNode, *others) -> None:
        self.sim = sim
        self.listener = rclpy.create_node('control_listener', context=context)
        self.blocks: list[np.ndarray] = []
        self.clock: list[float] = []
        self.listener.create_subscription(
            Float64MultiArray, TELEMETRY, lambda m: self.blocks.append(telemetry_array(m)),
            TELEMETRY_QOS)
        self.listener.create_subscription(
            Clock, CLOCK, lambda m: self.clock.append(m.clock.sec + m.clock.nanosec * 1e-9),
            DEFAULT_QOS)
        self.clients = {name: self.listener.create_client(
            Trigger, sim.resolve_service_name(name)) for name in SIM_SERVICES}
        self.executor = SingleThreadedExecutor(context=context)
        self.nodes = [sim, self.listener, *others]
        for node in self.nodes:
            self.executor.add_node(node)
        for client in self.clients.values():
            assert client.wait_for_service(timeout_sec=10.0)
        self.spin_until(lambda: sim.pub_telemetry.get_subscription_count() > 0)

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=0.01)

    def spin_until(self, done, timeout: float = 20.0) -> None:
        end = time.monotonic() + timeout
        while not done():
            assert time.monotonic() < end, 'timed out'
            self.executor.spin_once(timeout_sec=0.01)

    def call(self, name: str) -> Trigger.Response:
        future = self.clients[name].call_async(Trigger.Request())
        self.executor.spin_until_future_complete(future, timeout_sec=30.0)
        assert future.done(), name
        return future.result()

    def drain(self) -> None:
        """Everything published so far has arrived."""
        self.spin_until(lambda: self.blocks and
                        self.blocks[-1][-1, T] >= self.sim.session.t_emitted - 1e-12)

    def data(self) -> np.ndarray:
        return np.concatenate(self.blocks)

    def close(self) -> None:
        for node in self.nodes[::-1]:
            node.destroy_node()


def sim_node(context, **params) -> SimNode:
    return SimNode(context=context, parameter_overrides=[
        Parameter(k, value=v) for k, v in params.items()])


def assert_continuous(t: np.ndarray) -> None:
    """Every sample once, one output period apart: nothing lost, nothing repeated."""
    np.testing.assert_allclose(np.diff(t), DT, rtol=1e-6)


# -- the pure pieces ---------------------------------------------------------------------
def test_a_held_level_falls_back_after_the_hold_time():
    held = HeldLevel(hold_s=5.0)
    assert held.current(0.0) is None
    held.note('command', WARN, 'flow command nan rejected', now=10.0)
    assert held.current(10.0) == (WARN, 'flow command nan rejected')
    assert held.current(14.9) == (WARN, 'flow command nan rejected')
    held.note('failure', ERROR, 'integrator failed', now=12.0)
    assert held.current(14.9) == (ERROR, 'integrator failed')        # the worse one
    assert held.current(16.9) == (ERROR, 'integrator failed')
    assert held.current(17.0) is None                                # 5 s after the last
    held.note('command', WARN, 'again', now=20.0)                    # a new cause: again
    assert held.current(24.0) == (WARN, 'again')
    assert HOLD_S == 5.0


def test_reset_states_and_step_targets_are_checked():
    assert reset_state(1e-3, 0.1, 2e5, 0.0, 1.7e-3).tolist() == [1e-3, 0.1, 2e5]
    for bad in ((2e-3, 0, 0), (-1e-4, 0, 0), (0, math.nan, 0), (0, 0, -1.0)):
        with pytest.raises(ValueError):
            reset_state(*bad, 0.0, 1.7e-3)
    assert step_target(0.5, 0.01, 20000.0) == 0.5 + 200 / 20000.0
    assert step_target(0.5, 1e-9, 20000.0) == 0.5 + 1 / 20000.0     # at least one sample
    for bad in (0.0, -1.0, math.inf):
        with pytest.raises(ValueError):
            step_target(0.5, bad, 20000.0)


# -- pause, step, resume -----------------------------------------------------------------
def test_pause_stops_telemetry_step_advances_and_resume_runs_on_continuously(context):
    g = Graph(context, sim_node(context, real_time_factor=1.0,
                                initial_flow=50 / 60000, step_duration=0.05))
    try:
        assert g.call(SIM_STEP).success is False                   # only while paused
        g.spin_until(lambda: g.sim.session.t_emitted > 0.3)
        reply = g.call(SIM_PAUSE)
        assert reply.success and 'paused' in reply.message
        t_pause = g.sim.session.t_emitted
        g.drain()
        n = sum(b.shape[0] for b in g.blocks)
        g.spin(0.6)                                               # frozen
        assert g.sim.session.t_emitted == t_pause
        assert sum(b.shape[0] for b in g.blocks) == n
        assert max(g.clock) == pytest.approx(t_pause, abs=1e-9)      # /clock stays
        assert g.clock[-1] == pytest.approx(t_pause, abs=1e-9)       # (a late one too)
        timing = g.sim.timing()
        assert timing['paused'] == 1.0 and all(math.isnan(timing[k]) for k in LOCK_KEYS[:2])
        assert g.call(SIM_PAUSE).message.startswith('already paused')

        reply = g.call(SIM_STEP)                                   # 50 ms, then paused
        assert reply.success, reply.message
        assert g.sim.session.t_emitted == pytest.approx(t_pause + 0.05, abs=1e-9)
        assert g.sim.paused
        g.drain()
        n = sum(b.shape[0] for b in g.blocks)
        g.spin(0.3)
        assert sum(b.shape[0] for b in g.blocks) == n               # still paused
        assert g.clock[-1] == pytest.approx(t_pause + 0.05, abs=1e-9)

        overruns = g.sim.pacer.overruns
        t_resume = g.sim.session.t_emitted
        wall_resume = time.monotonic()
        reply = g.call(SIM_RESUME)
        assert reply.success and 'resumed' in reply.message
        timing = g.sim.timing()                    # (a chunk may have run since)
        assert timing['lock_sim0'] == t_resume and timing['lock_wall0'] >= wall_resume
        g.spin(0.5)
        g.drain()
        ran = g.sim.session.t_emitted - t_resume
        assert 0.2 < ran < time.monotonic() - wall_resume + 0.05   # clock-locked, no burst
        assert g.sim.pacer.overruns == overruns
        data = g.data()
        assert_continuous(data[:, T])                              # across pause and step
        assert data[0, T] == 0.0 and data[-1, T] == g.sim.session.t_emitted
        assert g.call(SIM_RESUME).message.startswith('already running')
    finally:
        g.close()


def test_reset_to_rest_and_to_a_given_state_at_the_next_sample(context):
    g = Graph(context, sim_node(context, real_time_factor=0.0, initial_flow=50 / 60000,
                                reset_x=1e-3, reset_v=-0.05, reset_p=3e5))
    try:
        g.spin_until(lambda: g.sim.session.t_emitted > 0.1)
        g.call(SIM_PAUSE)
        g.drain()
        before = g.data()
        assert before[-1, X] > 1e-4 and before[-1, P] > 1e3          # the valve is open
        reply = g.call(SIM_RESET)
        assert reply.success, reply.message
        t_reset = before[-1, T] + DT
        assert g.sim.reset_sim_time == pytest.approx(t_reset, abs=1e-12)
        assert g.sim.paused                                        # a reset keeps a pause
        g.sim.set_parameters([Parameter('step_duration', value=0.002)])
        assert g.call(SIM_STEP).success
        g.drain()
        data = g.data()
        first = data[before.shape[0]]
        assert first[T] == pytest.approx(t_reset, abs=1e-12)
        assert (first[X], first[V], first[P]) == (0.0, 0.0, 0.0)   # at rest
        assert_continuous(data[:, T])                              # sim time runs on

        reply = g.call(SIM_RESET_TO_STATE)
        assert reply.success, reply.message
        n = data.shape[0]
        assert g.call(SIM_STEP).success
        g.drain()
        first = g.data()[n]
        assert (first[X], first[V], first[P]) == (1e-3, -0.05, 3e5)
        assert g.sim.resets == 2

        g.sim.set_parameters([Parameter('reset_x', value=5e-3)])   # beyond the upper stop
        reply = g.call(SIM_RESET_TO_STATE)
        assert not reply.success and 'reset_x' in reply.message and g.sim.resets == 2
    finally:
        g.close()


# -- the dyno and the monitor follow -------------------------------------------------------
def test_the_dyno_stops_with_a_paused_sim_and_runs_on_after_resume(context):
    from valve_twin.nodes.dyno_node import DynoNode
    dyno = DynoNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('profile', value='ramp')])
    g = Graph(context, sim_node(context, real_time_factor=1.0), dyno)
    try:
        g.spin_until(lambda: g.sim.session.t_emitted > 0.4)
        g.call(SIM_PAUSE)
        g.spin(0.2)                            # what was in flight has arrived
        published, blocks, end = dyno.published, dyno.blocks, g.sim.commands.end
        g.spin(1.0)
        assert (dyno.published, dyno.blocks) == (published, blocks)   # no ramp on wall time
        assert g.sim.commands.end == end
        assert dyno.now_s() == pytest.approx(g.sim.session.t_emitted, abs=1e-9)
        g.call(SIM_RESUME)
        g.spin_until(lambda: dyno.published > published + 100)
        assert dyno.now_s() < g.sim.session.t_emitted + 1e-9
        data = g.data()
        assert_continuous(data[:, T])
        ramp = data[:, 4]                       # the flow the valve got follows the profile
        from valve_twin.core.flow_input import flow_at
        late = data[-1]
        assert ramp[-1] == pytest.approx(float(flow_at(late[T], dyno.spec)), rel=1e-3)
    finally:
        g.close()


def test_a_step_longer_than_the_dyno_look_ahead_follows_the_profile(context):
    """The step runs as fast as possible and waits for the dyno's next block (it follows
    the step's /clock), so the valve gets the profile sample by sample, never starved."""
    from valve_twin.core.flow_input import flow_at
    from valve_twin.nodes.dyno_node import DynoNode
    dyno = DynoNode(context=context, parameter_overrides=[
        Parameter('use_sim_time', value=True), Parameter('lookahead', value=0.2)])
    g = Graph(context, sim_node(context, real_time_factor=1.0, step_duration=0.6), dyno)
    try:
        g.spin_until(lambda: g.sim.commands.active)
        g.call(SIM_PAUSE)                          # at t = 0 or a little after
        t0 = g.sim.session.t_emitted
        reply = g.call(SIM_STEP)
        assert reply.success, reply.message
        assert g.sim.session.t_emitted == pytest.approx(t0 + 0.6, abs=1e-9)
        assert g.sim.commands.starved_s < 1e-9 and g.sim.commands.blocks >= 3   # never starved
        g.drain()
        data = g.data()
        data = data[data[:, T] > t0]               # the step's samples
        assert data.shape[0] == round(0.6 * OUTPUT_RATE_HZ)
        t, q = data[:, T], data[:, 4]
        near = np.array([[flow_at(ti + s, dyno.spec) for s in (-1e-3, 0.0, 1e-3)] for ti in t])
        slack = 1e-9 + 1e-3 * np.ptp(near)
        assert np.all(q >= near.min(axis=1) - slack) and np.all(q <= near.max(axis=1) + slack)
        g.spin_until(lambda: abs(dyno.now_s() - (t0 + 0.6)) < 1e-9)   # the dyno's clock
    finally:
        g.close()


def test_the_monitor_counts_no_loss_no_lag_and_raises_no_alarm_across_a_pause(context):
    from valve_twin.nodes.monitor_node import MonitorNode
    monitor = MonitorNode(context=context)
    g = Graph(context, sim_node(context, real_time_factor=1.0, initial_flow=20 / 60000),
              monitor)
    try:
        g.spin_until(lambda: g.sim.session.t_emitted > 0.5 and monitor.lock is not None)
        g.call(SIM_PAUSE)
        g.spin_until(lambda: monitor.lock is None, timeout=5.0)     # no lock while paused
        g.spin(1.5)
        g.call(SIM_RESUME)
        t_resume = g.sim.session.t_emitted
        g.spin_until(lambda: monitor.counter.t_last > t_resume + 0.5)
        figures = monitor.figures()
        assert figures['samples_lost'] == 0 and figures['samples_received'] > 0
        assert figures.get('alarm', 'false') == 'false' and not monitor.alarm_times
        assert figures['lag_ms_max'] < 500.0          # the 1.5 s pause is no lag
        assert monitor.counter.gaps == 0

        g.call(SIM_RESET)                             # the detector restarts at the reset
        t_reset = g.sim.reset_sim_time
        g.spin_until(lambda: monitor.resets_followed == 1 and
                     monitor.counter.t_last > t_reset + 0.05)
        assert monitor.figures()['samples_lost'] == 0
        status = next(s for s in _status(monitor) if s.name == STATUS_MONITOR)
        values = {kv.key: kv.value for kv in status.values}
        assert status.hardware_id == values['node'] == monitor.get_fully_qualified_name()
    finally:
        g.close()


def test_a_reset_of_the_sim_clears_the_monitors_alarm_and_restarts_its_detector(context):
    """Chatter raises the alarm; the sim's status says a reset state starts at t_r; the
    blocks from t_r on (the valve at rest) start a fresh detector and the alarm clears."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from valve_twin.core.flow_input import constant_flow
    from valve_twin.core.model import lpm_to_si, ValveModel
    from valve_twin.core.params import ValveParams
    from valve_twin.integrate.session import simulate_rodas
    from valve_twin.nodes._convert import telemetry_block
    from valve_twin.nodes.monitor_node import MonitorNode
    monitor = MonitorNode(context=context, parameter_overrides=[
        Parameter('pretension', value=30.0)])
    traj = simulate_rodas(ValveModel(ValveParams(pretension=30.0)),
                          constant_flow(lpm_to_si(50.0)), 0.3, rate_hz=OUTPUT_RATE_HZ)
    source = rclpy.create_node('sim_stand_in', context=context)
    pub = source.create_publisher(Float64MultiArray, TELEMETRY, TELEMETRY_QOS)
    pub_diag = source.create_publisher(DiagnosticArray, '/diagnostics', DEFAULT_QOS)
    executor = SingleThreadedExecutor(context=context)
    for node in (monitor, source):
        executor.add_node(node)

    def spin_until(done):
        end = time.monotonic() + 30.0
        while not done():
            assert time.monotonic() < end, (monitor.analysed, monitor.received,
                                            monitor.alarm_times, monitor.reset_at)
            executor.spin_once(timeout_sec=0.01)

    spin_until(lambda: pub.get_subscription_count() and pub_diag.get_subscription_count())
    for i in range(0, traj.t.size, 400):
        pub.publish(telemetry_block(traj.t[i:i + 400], traj.y[i:i + 400], traj.q[i:i + 400]))
    spin_until(lambda: monitor.analysed == traj.t.size and monitor.monitor.detector.active)
    t_reset = traj.t[-1] + DT
    status = DiagnosticStatus(name=STATUS_SIM, values=[
        KeyValue(key='reset_sim_time', value=repr(float(t_reset)))])
    pub_diag.publish(DiagnosticArray(status=[status]))
    spin_until(lambda: monitor.reset_at is not None)
    rest_t = t_reset + np.arange(400) * DT
    pub.publish(telemetry_block(rest_t, np.zeros((400, 3)), traj.q[:400]))
    spin_until(lambda: monitor.received == traj.t.size + 400)
    assert monitor.resets_followed == 1 and monitor.reset_at is None
    assert [on for _, on, _ in monitor.alarm_times] == [True, False]   # cleared at the reset
    assert not monitor.monitor.detector.active and monitor.monitor.t_last == rest_t[-1]
    assert monitor.figures()['samples_lost'] == 0
    source.destroy_node()
    monitor.destroy_node()


def _status(monitor):
    """The monitor's next /diagnostics message, as published."""
    got = []
    monitor.pub_diag.publish = lambda msg: got.append(msg)
    monitor.publish_diagnostics()
    del monitor.pub_diag.publish
    return got[0].status


# -- diagnostics ---------------------------------------------------------------------------
def test_a_rejected_command_warns_for_the_hold_time_then_the_status_is_ok(context):
    sim = sim_node(context, real_time_factor=0.0)
    sim._timer.cancel()
    try:
        sim.levels.hold_s = 0.3
        status = sim.diagnostic_status()
        assert status.name == STATUS_SIM and status.level == bytes([0])
        values = {kv.key: kv.value for kv in status.values}
        assert status.hardware_id == values['node'] == '/valve_sim'
        sim._on_flow(Float64(data=math.nan))
        for _ in range(2):                         # held across reports, not one only
            status = sim.diagnostic_status()
            assert status.level == bytes([WARN]) and 'not finite' in status.message
        time.sleep(0.35)
        status = sim.diagnostic_status()
        assert status.level == bytes([0]) and status.message == 'running'
        sim.pause()
        assert sim.diagnostic_status().message.startswith('paused at sim t = ')
    finally:
        sim.destroy_node()
