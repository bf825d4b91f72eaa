"""Viz node: the graph in a Rerun dashboard (valve_twin/io/rerun_views.py).

Subscribes /valve/telemetry (every full-rate block: Q, the lift at full rate over a
trailing window, the phase portrait, the spectrum and the spectrogram of x),
/valve/envelope (the sim's per-millisecond min/max of x, v, p: their series, sent live
without touching the 20 kHz samples) and /diagnostics (the monitor's finite-time lambda_1
and SALI as series; each alarm change at its exact sim time in a text log, WARN when
raised). A `save:` sink takes the series from the telemetry instead (every sample with
overview_hz = 0), so a saved run holds what a viewer asks of it. Sink by the `sink`
parameter: spawn (default), save:PATH.rrd, connect[:URL], serve[:PORT] (bound to
127.0.0.1), none. Parameters: every field of VizConfig (read at start), `live_series_hz`
(default 100: the live series are the envelope merged to intervals of 1/live_series_hz
s, min and max each; 0 = every 1 ms row), `live_tick_s` (default 2.0: live, everything
goes out in one burst per this many wall seconds; 0.0 = each stream on its own schedule,
series in columns of 0.5 s of sim time), `live_draw_s` (default 4.0: live, the drawn views
at most this often, wall s) and `lag_probe` (bool, default false: a static image of the latest sim
time sent, for bench/viz.py to read the viewer's lag from a screenshot).
"""

from __future__ import annotations

import sys
import time

from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from std_msgs.msg import Float64MultiArray

from valve_twin.core.params import ValveParams
from valve_twin.io.log_config import VizConfig
from valve_twin.io.rerun_sinks import parse_sink
from valve_twin.io.rerun_views import (DashboardLogger, LIVE_DRAW_WALL_S, LIVE_SEND_S,
                                       LIVE_SERIES_HZ, LIVE_TICK_WALL_S, MONITOR_STATUS,
                                       MonitorFigures, open_stream, OVERVIEW_SEND_S)
from valve_twin.nodes._convert import envelope_array, received_block
from valve_twin.nodes._ros_params import DataclassParameters
from valve_twin.nodes._spin import NodeStopRequest, run_node
from valve_twin.contract import NODE_VIZ, relative, status_name, STATUS_VIZ
from valve_twin.nodes.graph_topics import (DEFAULT_QOS, DIAGNOSTICS, ENVELOPE, TELEMETRY,
                                           TELEMETRY_QOS)

STATUS_PERIOD = 1.0          # [s] wall


class VizNode(Node):
    """Logs what the graph publishes to a Rerun recording (see the module docstring)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_VIZ, **kwargs)
        self.config_params = DataclassParameters(self, VizConfig(), read_only=True)
        cfg = self.config_params.current
        probe = bool(self.declare_parameter('lag_probe', False).value)
        series_hz = float(self.declare_parameter('live_series_hz', LIVE_SERIES_HZ).value)
        if not 0.0 <= series_hz <= 1000.0:
            raise NodeStopRequest(f'live_series_hz = {series_hz} Hz: 0 (every envelope row, '
                                  '1 kHz) to 1000')
        tick_s = float(self.declare_parameter('live_tick_s', LIVE_TICK_WALL_S).value)
        draw_s = float(self.declare_parameter('live_draw_s', LIVE_DRAW_WALL_S).value)
        for name, value in (('live_tick_s', tick_s), ('live_draw_s', draw_s)):
            if not 0.0 <= value <= 60.0:
                raise NodeStopRequest(f'{name} = {value} s: 0 to 60')
        live = parse_sink(cfg.sink)[0] != 'save'
        try:
            stream = open_stream(cfg.sink, lift_max=ValveParams.lift_max,
                                 memory_limit=cfg.memory_limit, live=live, probe=probe)
        except (OSError, RuntimeError, ValueError) as exc:
            raise NodeStopRequest(f'cannot open the Rerun sink {cfg.sink!r}: {exc}') from exc
        self.logger = None if stream is None else DashboardLogger(
            stream, cfg, series_source='envelope' if live else 'telemetry', probe=probe,
            draw_wall_s=draw_s if live else 0.0, envelope_hz=series_hz,
            send_s=LIVE_SEND_S if live else OVERVIEW_SEND_S,
            tick_wall_s=tick_s if live else 0.0)
        self.t_last = 0.0
        self.monitor = MonitorFigures(self.logger) if self.logger is not None else None
        self.create_subscription(Float64MultiArray, relative(TELEMETRY), self.on_telemetry,
                                 TELEMETRY_QOS)
        if self.logger is not None and self.logger.series_source == 'envelope':
            self.create_subscription(Float64MultiArray, relative(ENVELOPE), self.on_envelope,
                                     TELEMETRY_QOS)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self.on_diagnostics, DEFAULT_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DEFAULT_QOS)
        self._cpu_mark: tuple[float, float] | None = None    # (wall, CPU) at the 1st block
        self.create_timer(STATUS_PERIOD, self.publish_status)
        self.get_logger().info(f'logging the graph to Rerun: {cfg.sink}')

    def on_telemetry(self, msg: Float64MultiArray) -> None:
        block = received_block(msg, self.get_logger())
        if block is not None and block.shape[0] and self.logger is not None:
            if self._cpu_mark is None:
                self._cpu_mark = (time.monotonic(), time.process_time())
            self.logger.telemetry(block)
            self.t_last = float(block[-1, 0])

    def on_envelope(self, msg: Float64MultiArray) -> None:
        try:
            rows = envelope_array(msg)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring a malformed envelope block: {exc}')
            return
        self.logger.envelope(rows)

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        if self.monitor is None:
            return
        for status in msg.status:
            if status.name == status_name(MONITOR_STATUS, self.get_namespace()):
                self.monitor.push({kv.key: kv.value for kv in status.values}, self.t_last)

    def publish_status(self) -> None:
        """'valve_viz: status': samples logged, CPU share of one core since the 1st block."""
        now, cpu = time.monotonic(), time.process_time()
        mark = self._cpu_mark or (now, cpu)
        samples = self.logger.samples if self.logger is not None else 0
        envelope = self.logger.envelope_rows if self.logger is not None else 0
        status = DiagnosticStatus(level=DiagnosticStatus.OK,
                                  name=status_name(STATUS_VIZ, self.get_namespace()),
                                  hardware_id=self.get_fully_qualified_name(),
                                  message='logging to Rerun')
        cpu_percent = 100.0 * (cpu - mark[1]) / max(now - mark[0], 1e-9)
        status.values = [KeyValue(key='samples', value=str(samples)),
                         KeyValue(key='envelope_rows', value=str(envelope)),
                         KeyValue(key='cpu_percent', value=f'{cpu_percent:.1f}'),
                         KeyValue(key='sink', value=self.config_params.current.sink)]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = self.get_clock().now().to_msg()
        self.pub_diag.publish(msg)

    def destroy_node(self) -> None:
        """Flush the recording (a saved .rrd is complete), then leave the graph."""
        if self.logger is not None:
            try:
                self.logger.close()
            except (RuntimeError, OSError) as exc:     # a viewer that went away
                print(f'valve_twin viz: could not flush to Rerun: {exc}', file=sys.stderr)
        super().destroy_node()


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run valve_twin viz` and `valve-twin viz`."""
    return run_node(VizNode, list(sys.argv if args is None else args), doc=__doc__,
                    name='viz', events=True)


if __name__ == '__main__':
    sys.exit(main())
