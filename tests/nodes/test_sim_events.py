"""The sim spun as its process spins it (rclpy's EventsExecutor, `run_node(events=True)`),
on a thread of its own, driven through ROS only: the chunk timer at RTF 1, the control
services (the step's service awaits the chunk timer), a chunk period changed live by a
parameter call, the scalar topics (published as serialized bytes) taken by a plain
subscriber."""

from __future__ import annotations

import threading
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import QoSProfile, ReliabilityPolicy

from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from valve_twin.contract import OUTPUT_RATE_HZ, SIM_PAUSE, SIM_RESUME, SIM_STEP, T, TELEMETRY
from valve_twin.nodes._convert import telemetry_array
from valve_twin.nodes.graph_topics import JOINT_STATES, TELEMETRY_QOS
from valve_twin.nodes.sim_node import SimNode


def test_the_sim_runs_pauses_steps_and_follows_its_parameters_in_an_events_executor(context):
    sim = SimNode(context=context, parameter_overrides=[
        Parameter('real_time_factor', value=1.0), Parameter('initial_flow', value=50 / 60000),
        Parameter('step_duration', value=0.05)])
    sim_executor = EventsExecutor(context=context)
    sim_executor.add_node(sim)
    stop = threading.Event()

    def spin_sim() -> None:
        while not stop.is_set():
            sim_executor.spin_once(timeout_sec=0.05)

    listener = rclpy.create_node('events_listener', context=context)
    blocks: list[np.ndarray] = []
    joints: list[JointState] = []
    listener.create_subscription(Float64MultiArray, TELEMETRY,
                                 lambda m: blocks.append(telemetry_array(m)), TELEMETRY_QOS)
    listener.create_subscription(JointState, JOINT_STATES, joints.append,
                                 QoSProfile(depth=200, reliability=ReliabilityPolicy.BEST_EFFORT))
    clients = {name: listener.create_client(Trigger, sim.resolve_service_name(name))
               for name in (SIM_PAUSE, SIM_STEP, SIM_RESUME)}
    params = AsyncParameterClient(listener, sim.get_fully_qualified_name())
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(listener)

    def spin_until(done, timeout: float = 30.0) -> None:
        end = time.monotonic() + timeout
        while not done():
            assert time.monotonic() < end, 'timed out'
            executor.spin_once(timeout_sec=0.01)

    def call(name: str) -> Trigger.Response:
        future = clients[name].call_async(Trigger.Request())
        spin_until(future.done)
        return future.result()

    def received_to() -> float:
        return blocks[-1][-1, T] if blocks else -1.0

    thread = threading.Thread(target=spin_sim, daemon=True)
    thread.start()
    try:
        spin_until(lambda: received_to() > 0.3)                       # running at RTF 1
        assert call(SIM_PAUSE).success
        t_pause = sim.session.t_emitted
        spin_until(lambda: received_to() >= t_pause - 1e-12)
        reply = call(SIM_STEP)                                        # awaits the timer
        assert reply.success, reply.message
        assert sim.paused and abs(sim.session.t_emitted - (t_pause + 0.05)) < 1e-9
        assert call(SIM_RESUME).success
        t_resume = sim.session.t_emitted
        spin_until(lambda: received_to() > t_resume + 0.2)
        rows_before = np.median([b.shape[0] for b in blocks[-5:]])

        future = params.set_parameters([Parameter('chunk_period', value=0.01)])
        spin_until(future.done)
        assert all(r.successful for r in future.result().results)
        t_change = sim.session.t_emitted
        spin_until(lambda: received_to() > t_change + 0.3)
        rows_after = np.median([b.shape[0] for b in blocks[-10:]])
        assert rows_before > 300 and rows_after < 0.75 * rows_before     # 20 ms -> 10 ms
    finally:
        stop.set()
        thread.join(timeout=10)
        for node in (listener, sim):
            node.destroy_node()
        sim_executor.shutdown()
    t = np.concatenate(blocks)[:, T]
    np.testing.assert_allclose(np.diff(t), 1.0 / OUTPUT_RATE_HZ, rtol=1e-6)   # no loss
    assert t[0] == 0.0
    assert joints                                               # best effort: most arrive
    stamps = np.array([j.header.stamp.sec + j.header.stamp.nanosec * 1e-9 for j in joints])
    assert np.all(np.diff(stamps) > 0)
    before = stamps[stamps <= t_change]        # (a new chunk period starts a new decimation)
    assert before.size
    np.testing.assert_allclose(before * 1e3, np.round(before * 1e3), atol=1e-6)   # 1 kHz grid
    assert all(list(j.name) == ['poppet'] and len(j.position) == len(j.effort) == 1
               for j in joints)
