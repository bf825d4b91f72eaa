"""Tracker node: a running valve watched against its calibrated twin; the model-mismatch
alarm.

Subscribes the measured flow on /dyno/flow_rate (std_msgs/Float64, m^3/s), the measured
upstream pressure on /rig/pressure (sensor_msgs/FluidPressure, Pa, header stamp) and,
where the rig measures it, the lift on /rig/lift (sensor_msgs/JointState, position[0] in
m, header stamp); the rig topics best effort with a deep queue (a reliable publisher
serves them too; a burst can overflow the middleware's buffers and lose samples, which
are counted), or reliable with the parameter reliable_rig (no loss; a best-effort
publisher then does not match). The samples are joined on the pressure's stamps
(`calibrate.track_stream`; the flow, which has no stamp, timed by the newest pressure
stamp at its arrival: it must arrive in step with the pressure) and fed to the tracker
(`calibrate.tracking.Tracker`: the twin run window by window beside the valve,
residuals, CUSUM alarm) every 20 ms.
Publishes:

- /tracker/residual (std_msgs/Float64MultiArray, reliable, keep-last 100): one row per
  window (contract.TRACKER_COLUMNS: t0, t1 [s from the first pressure stamp], residuals,
  their z, the CUSUM, the sensor offset [Pa], the alarm);
- /tracker/mismatch (std_msgs/Bool, reliable + transient-local, depth 1): the alarm
  state, once at start and on change;
- /diagnostics ('valve_tracker: mismatch', about 2/s and at once on a change): samples
  received per signal, compared, skipped, dropped (stamped no later than one taken),
  lost (the gaps in the pressure's stamps); windows; the alarm and its time; the
  noise, offset and drift of the pressure sensor; the last window's z.

Parameters, read at start: every field of ValveParams (the calibrated valve; a params
file as for the sim), window_s [s] and learn_s [s] of the tracker, reliable_rig.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor
from sensor_msgs.msg import FluidPressure, JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray

from valve_twin.calibrate.track_stream import StreamJoiner
from valve_twin.calibrate.tracking import RESIDUALS, Tracker, TrackerConfig, WindowResult
from valve_twin.contract import NODE_TRACKER, relative, STATUS_TRACKER
from valve_twin.core.params import ValveParams
from valve_twin.errors import ParameterError
from valve_twin.nodes._compile import compile_part
from valve_twin.nodes._diagnostics import status_array
from valve_twin.nodes._convert import tracker_block
from valve_twin.nodes._ros_params import DataclassParameters
from valve_twin.nodes._spin import run_node
from valve_twin.nodes.graph_topics import (ALARM_QOS, COMMAND_QOS, DEFAULT_QOS, DIAGNOSTICS,
                                           FLOW_RATE, RESIDUAL_QOS, RIG_LIFT, RIG_PRESSURE,
                                           RIG_QOS, RIG_RELIABLE_QOS, TRACKER_MISMATCH,
                                           TRACKER_RESIDUAL)

DIAGNOSTICS_PERIOD = 0.5     # [s] wall
FEED_PERIOD = 0.02           # [s] wall: joined samples go to the tracker this often


class TrackerNode(Node):
    """The calibrated twin beside the rig; mismatch alarm on /tracker/mismatch."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_TRACKER, **kwargs)
        params = DataclassParameters(self, ValveParams(), read_only=True).current
        window = self._read_only('window_s', TrackerConfig.window_s, 'window [s]')
        learn = self._read_only('learn_s', TrackerConfig.learn_s, 'learning period [s]')
        reliable = self.declare_parameter('reliable_rig', False, ParameterDescriptor(
            description='take the rig topics reliable (from a reliable publisher: no loss '
            'in bursts) instead of best effort; read at start', read_only=True)).value
        self.tracker = Tracker(params, TrackerConfig(window_s=window, learn_s=learn))
        compile_part('sim')         # the valve integrator, loaded (or compiled) before data
        self.joiner = StreamJoiner()
        self.windows = 0
        self.last: WindowResult | None = None
        self.pub_residual = self.create_publisher(Float64MultiArray, relative(TRACKER_RESIDUAL),
                                                  RESIDUAL_QOS)
        self.pub_alarm = self.create_publisher(Bool, relative(TRACKER_MISMATCH), ALARM_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DEFAULT_QOS)
        self.pub_alarm.publish(Bool(data=False))
        self.create_subscription(Float64, relative(FLOW_RATE),
                                 lambda m: self.joiner.add_flow(m.data), COMMAND_QOS)
        rig_qos = RIG_RELIABLE_QOS if reliable else RIG_QOS
        self.create_subscription(FluidPressure, relative(RIG_PRESSURE), self.on_pressure,
                                 rig_qos)
        self.create_subscription(JointState, relative(RIG_LIFT), self.on_lift, rig_qos)
        self.create_timer(FEED_PERIOD, self.feed)
        self.create_timer(DIAGNOSTICS_PERIOD, self.publish_diagnostics)
        self.get_logger().info(f'tracker ready: window {window * 1e3:g} ms, learning '
                               f'{learn:g} s')

    def _read_only(self, name: str, default: float, what: str) -> float:
        desc = ParameterDescriptor(description=f'tracker {what}; read at start',
                                   read_only=True, dynamic_typing=True)
        value = self.declare_parameter(name, default, desc).value
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ParameterError(f'{name} = {value!r} must be a number of seconds')
        return float(value)

    def on_pressure(self, msg: FluidPressure) -> None:
        stamp = msg.header.stamp
        self.joiner.add_pressure(stamp.sec * 1_000_000_000 + stamp.nanosec, msg.fluid_pressure)

    def on_lift(self, msg: JointState) -> None:
        if msg.position:
            stamp = msg.header.stamp
            self.joiner.add_lift(stamp.sec * 1_000_000_000 + stamp.nanosec, msg.position[0])

    def feed(self) -> None:
        """Timer: the joined samples to the tracker; each finished window published."""
        block = self.joiner.take()
        if block is None:
            return
        was = self.tracker.alarm
        done = self.tracker.push(*block)
        if not done:
            return
        self.windows += len(done)
        self.last = done[-1]
        self.pub_residual.publish(tracker_block(np.array([
            [w.t0, w.t1, *w.r, *w.z, w.cusum, w.bias, float(w.alarm)] for w in done])))
        if self.tracker.alarm != was:
            self.pub_alarm.publish(Bool(data=self.tracker.alarm))
            t = self.tracker.changes[-1][0]
            verb = 'raised' if self.tracker.alarm else 'cleared'
            self.get_logger().info(f'model mismatch {verb} at t = {t:.3f} s')
            self.publish_diagnostics()

    def figures(self) -> dict[str, float | str]:
        """The tracker's counts and figures as they go to /diagnostics."""
        tr, jn = self.tracker, self.joiner
        out: dict[str, float | str] = {
            'samples_received': jn.received['p'], 'flow_received': jn.received['q'],
            'lift_received': jn.received['x'], 'samples_compared': tr.compared,
            'samples_skipped': tr.skipped,
            'samples_dropped': jn.dropped_late, 'samples_lost': jn.lost,
            'lift_used': 'unknown' if jn.use_lift is None else str(jn.use_lift).lower(),
            'windows': self.windows, 'learning': str(tr.learning).lower(),
            'alarm': str(tr.alarm).lower(),
            'alarm_time': tr.alarm_time if tr.alarm_time is not None else math.nan,
            'noise_pa': tr.noise, 'offset_pa': tr.offset.state[0], 'drift_pa_s': tr.offset.drift,
            'origin_stamp_ns': str(jn.origin_ns) if jn.origin_ns is not None else ''}
        if self.last is not None:
            out.update({f'z_{n}': v for n, v in zip(RESIDUALS, self.last.z, strict=True)})
            out.update(cusum=self.last.cusum, window_end=self.last.t1,
                       status_last_window=self.last.status)
        return out

    def publish_diagnostics(self) -> None:
        figures = self.figures()
        alarm = self.tracker.alarm
        message = (f'model mismatch since t = {self.tracker.alarm_time:.3f} s' if alarm
                   else 'learning' if self.tracker.learning else 'no mismatch')
        self.pub_diag.publish(status_array(self, STATUS_TRACKER, alarm, message, figures))


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run valve_twin tracker` and `valve-twin tracker`."""
    argv = list(sys.argv if args is None else args)
    return run_node(TrackerNode, argv, doc=__doc__, name='tracker')


if __name__ == '__main__':
    sys.exit(main())
