"""The tracker node as a process, fed a synthetic rig by a small publisher: the latched
alarm for a valve whose compressibility rose mid-run, its /diagnostics counts, the
residual rows, a clean stop. The rig is a step into chatter held (no ramp: the flow
topic has no stamp, and a publisher that runs ahead of the node would shift a ramp)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from conftest import ChildStderr, REPO, ros_domain
from valve_twin import contract
from valve_twin.calibrate.drift_rig import make_drift_rig
from valve_twin.calibrate.synthetic_rig import HEAVY_POPPET, LPM
from valve_twin.core.flow_input import table_flow
from valve_twin.core.params import ValveParams

pytestmark = pytest.mark.xdist_group('live_graph')   # real-time graphs: one at a time
TRUE = ValveParams().replace(mass=HEAVY_POPPET)
Q, T_CHANGE = 100 * LPM, 0.35   # a step to 100 L/min: the heavy poppet chatters on
CHUNK_S = 0.01                   # [s] of rig samples published at a time
LEAD_S = 0.1                     # [s] the publisher runs at most this far ahead (more than
                                 # the node's lift decision, 50 ms, and a window)
HANG_GUARD_S = 180.0


def _stamp(t: float):
    from builtin_interfaces.msg import Time
    ns = int(round(t * 1e9)) + 1_767_225_600_000_000_000       # 2026-01-01, as rig bags
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


class _Rig:
    """Publishes a rig's samples in time order, CHUNK_S at a time, and listens to the
    tracker's outputs."""

    def __init__(self, context, signals) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import FluidPressure, JointState
        from std_msgs.msg import Bool, Float64, Float64MultiArray
        from valve_twin.nodes.graph_topics import (ALARM_QOS, COMMAND_QOS, DEFAULT_QOS,
                                                   RESIDUAL_QOS, RIG_RELIABLE_QOS)
        self.msgs = (Float64, FluidPressure, JointState)
        self.node = rclpy.create_node('rig_publisher', context=context)
        self.pubs = {'q': self.node.create_publisher(Float64, contract.FLOW_RATE, COMMAND_QOS),
                     'p': self.node.create_publisher(FluidPressure, contract.RIG_PRESSURE,
                                                     RIG_RELIABLE_QOS),
                     'x': self.node.create_publisher(JointState, contract.RIG_LIFT,
                                                     RIG_RELIABLE_QOS)}
        self.alarms: list[bool] = []
        self.rows: list[np.ndarray] = []
        self.status: dict[str, str] = {}
        self.node.create_subscription(Bool, contract.TRACKER_MISMATCH,
                                      lambda m: self.alarms.append(m.data), ALARM_QOS)
        self.node.create_subscription(
            Float64MultiArray, contract.TRACKER_RESIDUAL,
            lambda m: self.rows.append(np.asarray(m.data).reshape(
                -1, len(contract.TRACKER_COLUMNS))), RESIDUAL_QOS)
        self.node.create_subscription(DiagnosticArray, contract.DIAGNOSTICS, self._diag,
                                      DEFAULT_QOS)
        self.executor = SingleThreadedExecutor(context=context)
        self.executor.add_node(self.node)
        events = [(t, 0 if n == 'q' else 1, n, v) for n, (ts, vs) in signals.items()
                  for t, v in zip(ts.tolist(), vs.tolist(), strict=True)]
        self.events = sorted(events)

    def _diag(self, msg) -> None:
        for st in msg.status:
            if st.name == contract.STATUS_TRACKER:
                self.status = {kv.key: kv.value for kv in st.values}

    def spin_until(self, done, proc) -> None:
        deadline = time.monotonic() + HANG_GUARD_S
        while not done():
            assert proc.poll() is None, f'the tracker ended ({proc.returncode})'
            assert time.monotonic() < deadline, f'hang guard; the status: {self.status}'
            self.executor.spin_once(timeout_sec=0.02)

    def publish_all(self, proc) -> None:
        """Every sample, CHUNK_S at a time, each chunk once the tracker's windows have
        reached within LEAD_S of it (its residual rows: paced by the node, no loss)."""
        flow_cls, p_cls, x_cls = self.msgs
        chunk_end = CHUNK_S
        for t, _, name, value in self.events:
            if t >= chunk_end:
                self.spin_until(lambda end=chunk_end: end < LEAD_S or bool(
                    self.rows) and self.rows[-1][-1, 1] >= end - LEAD_S, proc)
                chunk_end += CHUNK_S
            if name == 'q':
                self.pubs['q'].publish(flow_cls(data=value))
            elif name == 'p':
                msg = p_cls(fluid_pressure=value)
                msg.header.stamp = _stamp(t)
                self.pubs['p'].publish(msg)
            else:
                msg = x_cls(name=['poppet'], position=[value])
                msg.header.stamp = _stamp(t)
                self.pubs['x'].publish(msg)


def test_the_tracker_node_raises_the_latched_alarm_for_a_changed_valve(tmp_path):
    import rclpy
    rig = make_drift_rig(TRUE, TRUE.replace(compressibility=TRUE.compressibility * 1.3),
                         T_CHANGE, table_flow([0.0, 0.01, 0.010001, 1.0], [0.0, 0.0, Q, Q]),
                         0.5, seed=0)
    domain = ros_domain(20)
    (tmp_path / 'heavy.yaml').write_text('/**:\n  ros__parameters:\n    mass: 0.0205\n')
    proc = subprocess.Popen(
        [sys.executable, '-m', 'valve_twin.cli', 'tracker', '--ros-args', '--params-file',
         str(tmp_path / 'heavy.yaml'), '-p', 'reliable_rig:=true'], cwd=REPO,
        env={**os.environ, 'ROS_DOMAIN_ID': str(domain)},
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    stderr = ChildStderr(proc)
    context = rclpy.context.Context()
    rclpy.init(context=context, domain_id=domain)
    try:
        stderr.wait_for('tracker ready', timeout=HANG_GUARD_S)
        rig_pub = _Rig(context, rig.signals)
        rig_pub.spin_until(lambda: all(p.get_subscription_count() >= 1
                                       for p in rig_pub.pubs.values())
                           and rig_pub.alarms == [False], proc)   # latched: False at start
        rig_pub.publish_all(proc)
        rig_pub.spin_until(lambda: True in rig_pub.alarms, proc)
        total = rig.signals['p'][0].size
        rig_pub.spin_until(lambda: rig_pub.status.get('alarm') == 'true' and float(
            rig_pub.status['samples_received']) == total, proc)    # reliable: every sample
        status = rig_pub.status
        assert T_CHANGE < float(status['alarm_time']) < T_CHANGE + 0.1
        assert status['lift_used'] == 'true'
        received = int(float(status['samples_received']))
        assert float(status['samples_lost']) == 0 == float(status['samples_dropped'])
        compared, skipped = (float(status[k]) for k in ('samples_compared', 'samples_skipped'))
        assert compared > 0 and compared + skipped <= received
        rows = np.concatenate(rig_pub.rows)
        assert rows.shape[1] == len(contract.TRACKER_COLUMNS)
        assert rows[-1, contract.TRACKER_COLUMNS.index('alarm')] == 1.0
        rig_pub.node.destroy_node()
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=60)
        finally:
            if proc.poll() is None:
                proc.kill()
            rclpy.shutdown(context=context)
    assert proc.returncode == 0, stderr.text()
    assert 'model mismatch raised at t = ' in stderr.text()
