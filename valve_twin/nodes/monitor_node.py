"""Monitor node: the online chatter alarm, from the streamed telemetry.

Subscribes /valve/telemetry (Float64MultiArray blocks [n x 5]: t, x, v, p, q; reliable,
keep-last 200; its q column is the flow the valve was given), the sim's model on
/valve/model (latched: it follows live parameter changes of the sim, and a replay's
recorded model) and the sim's clock lock on /diagnostics.
Publishes /valve/chatter (std_msgs/Bool, reliable + transient-local, depth 1: the alarm
state, on change and once at start), the stability margin of the operating point on
/valve/stability_margin (a Float64MultiArray row, contract.MARGIN_COLUMNS, every 0.1 s
of sim time once its table is built: `analysis.margin`, a few flows per 20 ms timer tick
at start and after a model change), the predictive warning on /valve/chatter_warning
(std_msgs/Bool, latched like the alarm: the twin run `forecast_horizon` ahead of the
telemetry over the dyno's announced flow, /dyno/flow_command, chatters; `monitor.forecast`)
and its figures on /diagnostics ('valve_monitor:
chatter': dominant frequency, band shares, impacts/s, amplitude, finite-time lambda_1,
SALI, alarm times in sim time; samples received, lost, analysed; exponent windows
estimated and skipped; lag behind the sim; hardware_id and key 'node': this node's fully
qualified name).

Every received sample goes through the detector in the telemetry callback. The
finite-time exponents run on a worker thread within `ftle_budget` of a core
(`monitor.exponent_worker`); a window offered while it is busy is skipped and counted.
The lag is measured where it happens: after each block, the wall time now minus the wall
time the block's newest sample was due at by the sim's clock lock (its /diagnostics
lock_wall0, lock_sim0, real_time_factor; time.monotonic, one clock for every process of
the machine). Without a lock (a replay, RTF 0, a paused sim) the lag is not known and
reported as nan; a resumed sim publishes its new lock at once, so a pause is no lag.
The sim's pause leaves no gap (its sim time is continuous), so nothing is counted lost
across it. A reset of the sim (its `reset_sim_time`) restarts the detector at the first
sample of the reset state: an alarm raised before it is cleared, the windows start anew.
Parameters: every field of MonitorConfig (the detector) and of ValveParams (the model the
finite-time exponents integrate; set them as on the sim node), settable live.
"""

from __future__ import annotations

import collections
import math
import sys
import time

import numpy as np
from rclpy.node import Node

from diagnostic_msgs.msg import DiagnosticArray
from rclpy.parameter import Parameter
from std_msgs.msg import Bool, Float64MultiArray, String

from valve_twin.contract import (CHATTER_WARNING, FLOW_COMMAND, LOCK_KEYS, NODE_MONITOR, Q,
                                 relative, STABILITY_MARGIN, status_name, STATUS_MONITOR,
                                 STATUS_SIM, T)
from valve_twin.core.model import ValveModel, si_to_lpm
from valve_twin.core.params import ValveParams
from valve_twin.core.run_config import SimConfig
from valve_twin.io.telemetry import TelemetryCounter
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.exponent_worker import ThreadedEstimator
from valve_twin.monitor.forecast import Forecaster, ForecastStats
from valve_twin.monitor.online import OnlineMonitor
from valve_twin.analysis.margin import Margin, MarginBuilder, MarginTable
from valve_twin.nodes._compile import compile_part
from valve_twin.nodes._diagnostics import status_array
from valve_twin.nodes._convert import command_array, margin_block, model_values, received_block
from valve_twin.nodes._ros_params import DataclassParameters
from valve_twin.nodes._spin import run_node
from valve_twin.nodes.graph_topics import (ALARM_QOS, CHATTER, COMMAND_BLOCK_QOS, DEFAULT_QOS,
                                           DIAGNOSTICS, MODEL, MODEL_QOS, TELEMETRY,
                                           TELEMETRY_QOS)

DIAGNOSTICS_PERIOD = 0.5     # [s] wall
LAG_KEEP = 3000              # blocks of lag kept for the percentiles (a minute at 50/s)
MARGIN_PERIOD_S = 0.1        # [s] sim: a stability margin this often
MARGIN_BUDGET_S = 0.008      # [s] CPU per 20 ms timer tick spent building the margin table


class MonitorNode(Node):
    """Chatter detector over /valve/telemetry; alarm on /valve/chatter."""

    def __init__(self, **kwargs) -> None:
        super().__init__(NODE_MONITOR, **kwargs)
        self.model_params = DataclassParameters(self, ValveParams(), self._on_model)
        self.config_params = DataclassParameters(self, MonitorConfig(), self._on_config)
        self.model = ValveModel(self.model_params.current)
        compile_part('monitor')    # load (or compile, saying so) before data arrives
        compile_part('sim')        # the forecast runs the sim's integrator
        self.monitor: OnlineMonitor | None = None
        self.forecaster: Forecaster | None = None
        self.forecast_stats = ForecastStats()            # over every forecaster of the node
        self.commands: np.ndarray | None = None          # the dyno's latest block (t, q)
        self.warning_times: list[tuple[float, bool, float]] = []   # (t, on, onset) [s]
        self.warning_lead_wall_s = math.nan   # wall s from the last warning to its onset
        self.commanded_flow = math.nan
        self.alarm_times: list[tuple[float, bool, str]] = []
        self.counter: TelemetryCounter | None = None     # received and lost, per stream
        self.lost_before = 0                             # in streams before a restart
        self.received = 0
        self.analysed = 0
        self.lock: tuple[float, float, float] | None = None   # the sim's clock lock
        self.reset_at: float | None = None    # the sim's last reset: the detector restarts
        self._reset_seen = math.nan
        self.resets_followed = 0
        self.lags: collections.deque[float] = collections.deque(maxlen=LAG_KEEP)
        self.estimator = ThreadedEstimator(self.config_params.current.ftle_budget)
        self.margin_builder: MarginBuilder | None = MarginBuilder(self.model_params.current)
        self.margin_table: MarginTable | None = None
        self.margin: Margin | None = None
        self.next_margin_t = -math.inf
        self.pub_alarm = self.create_publisher(Bool, relative(CHATTER), ALARM_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, DIAGNOSTICS, DEFAULT_QOS)
        self.pub_margin = self.create_publisher(Float64MultiArray, relative(STABILITY_MARGIN),
                                                DEFAULT_QOS)
        self.pub_warning = self.create_publisher(Bool, relative(CHATTER_WARNING), ALARM_QOS)
        self.pub_alarm.publish(Bool(data=False))
        self.pub_warning.publish(Bool(data=False))
        self.create_subscription(Float64MultiArray, relative(TELEMETRY), self.on_telemetry,
                                 TELEMETRY_QOS)
        self.create_subscription(Float64MultiArray, relative(FLOW_COMMAND), self.on_commands,
                                 COMMAND_BLOCK_QOS)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self.on_diagnostics,
                                 DEFAULT_QOS)
        self.create_subscription(String, relative(MODEL), self.on_model, MODEL_QOS)
        self.create_timer(DIAGNOSTICS_PERIOD, self.publish_diagnostics)
        self.create_timer(0.02, self._collect)

    def _on_model(self, params: ValveParams) -> None:
        self.model = ValveModel(params)
        self._drop_monitor()                      # new model and stops: start over
        self.margin_builder = MarginBuilder(params)   # and its margins anew
        self.margin_table = self.margin = None

    def _on_config(self, cfg: MonitorConfig) -> None:
        self._drop_monitor()
        self.estimator.close(timeout=0.0)
        self.estimator = ThreadedEstimator(cfg.ftle_budget)

    def destroy_node(self) -> None:
        self.estimator.close()          # no compiled estimate left running at exit
        super().destroy_node()

    def _drop_monitor(self) -> None:
        """Forget the detector and the forecast; a raised alarm or warning is cleared
        first (the topics are latched)."""
        t = self.monitor.t_last if self.monitor is not None else math.nan
        changed = False
        if self.monitor is not None and self.monitor.detector.active:
            self.alarm_times.append((t, False, 'none'))
            self.pub_alarm.publish(Bool(data=False))
            self.get_logger().info(f'chatter alarm cleared at sim t = {t:.4f} s (restart)')
            changed = True
        if self.forecaster is not None and self.forecaster.active:
            self.warning_times.append((t, False, math.nan))
            self.pub_warning.publish(Bool(data=False))
            changed = True
        self.monitor = self.forecaster = None
        if changed:
            self.publish_diagnostics()

    def on_model(self, msg: String) -> None:
        """The sim's model (/valve/model): take every field that differs as this node's own
        parameter, so the exponents integrate the valve the sim integrates."""
        try:
            values = model_values(msg)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring /valve/model: {exc}')
            return
        current = self.model_params.current
        changed = [Parameter(k, value=float(v)) for k, v in values.items()
                   if hasattr(current, k) and getattr(current, k) != v]
        if not changed:
            return
        result = self.set_parameters_atomically(changed)
        if result.successful:
            self.get_logger().info('model from the sim: ' + ', '.join(
                f'{p.name} = {p.value:g}' for p in changed))
        else:
            self.get_logger().error(f"refused the sim's model: {result.reason}")

    def on_diagnostics(self, msg: DiagnosticArray) -> None:
        """The sim's clock lock: sample t is due at wall0 + (t - sim0) / rtf."""
        for status in msg.status:
            if status.name == status_name(STATUS_SIM, self.get_namespace()):
                values = {kv.key: kv.value for kv in status.values}
                self._note_reset(values.get('reset_sim_time'))
                try:
                    lock = tuple(float(values[k]) for k in LOCK_KEYS)
                except (KeyError, ValueError):
                    continue
                self.lock = lock if lock[2] > 0 and all(map(math.isfinite, lock)) else None

    def _note_reset(self, text: str | None) -> None:
        """A new reset_sim_time of the sim: restart the detector at that sample (now, if
        it has already arrived)."""
        try:
            t = float(text) if text is not None else math.nan
        except ValueError:
            return
        if not math.isfinite(t) or t == self._reset_seen:
            return
        self._reset_seen = t
        if self.monitor is not None and self.monitor.t_last >= t:
            self._follow_reset()
        else:
            self.reset_at = t

    def _follow_reset(self) -> None:
        self.reset_at = None
        self.resets_followed += 1
        self._drop_monitor()

    def on_telemetry(self, msg: Float64MultiArray) -> None:
        block = received_block(msg, self.get_logger())
        if block is None:
            return
        block = block[np.isfinite(block[:, T])]
        if block.shape[0] == 0:
            return
        if self.monitor is not None and block[0, T] < self.monitor.t_last:
            self._drop_monitor()          # time went back: a replay or a reset
        if self.reset_at is not None and block[-1, T] >= self.reset_at:
            self._follow_reset()          # the sim resets between blocks: this one is new
        if self.monitor is None:
            self._restart(block)
        self.received += block.shape[0]
        self.commanded_flow = float(block[-1, Q])
        self.counter.add(block)
        failures = len(self.monitor.exponent_failures)
        try:
            events = self.monitor.push(block)
            warnings = self.forecaster.push(block, hold=self.monitor.detector.active)
        except (ValueError, ArithmeticError, RuntimeError) as exc:   # never stop the node
            self.get_logger().error(f'monitor failed on a telemetry block, restarting it: '
                                    f'{exc}')
            self._drop_monitor()
            return
        self.analysed += block.shape[0]
        if self.lock is not None:
            wall0, sim0, rtf = self.lock
            if block[-1, T] >= sim0:
                self.lags.append(time.monotonic() - (wall0 + (block[-1, T] - sim0) / rtf))
        if self.margin_table is not None and block[-1, T] >= self.next_margin_t:
            self.margin = self.margin_table.at(float(np.mean(block[:, Q])))
            self.pub_margin.publish(margin_block(float(block[-1, T]), self.margin))
            self.next_margin_t = float(block[-1, T]) + MARGIN_PERIOD_S
        for w in warnings:
            self.warning_times.append((w.t, w.active, w.onset_t))
            self.pub_warning.publish(Bool(data=w.active))
            if w.active and self.lock is not None:    # the onset's wall time by the lock,
                wall0, sim0, rtf = self.lock           # less now: the lead a user gets
                self.warning_lead_wall_s = wall0 + (w.onset_t - sim0) / rtf - time.monotonic()
            self.get_logger().info(
                f'chatter warning raised at sim t = {w.t:.4f} s: onset expected at '
                f'{w.onset_t:.4f} s' if w.active else
                f'chatter warning cleared at sim t = {w.t:.4f} s')
        for event in events:
            self.alarm_times.append((event.t, event.active, event.label))
            self.pub_alarm.publish(Bool(data=event.active))
            verb = 'raised' if event.active else 'cleared'
            self.get_logger().info(f'chatter alarm {verb} at sim t = {event.t:.4f} s')
        if events or warnings:
            self.publish_diagnostics()            # the exact sim time of the change, now
        for text in self.monitor.exponent_failures[failures:]:
            self.get_logger().warning(f'finite-time exponent failed at {text}')

    def _restart(self, block: np.ndarray) -> None:
        dt = np.diff(block[:, T])
        dt = dt[dt > 0]
        rate_hz = float(1.0 / np.median(dt)) if dt.size else SimConfig().output_rate
        if self.counter is not None:
            self.lost_before += self.counter.lost
        self.counter = TelemetryCounter(rate_hz)
        self.monitor = OnlineMonitor(self.model, self.config_params.current, rate_hz,
                                     estimator=self.estimator)
        self.forecaster = Forecaster(self.model, self.config_params.current, rate_hz,
                                     self.forecast_stats)
        if self.commands is not None:
            self.forecaster.offer_commands(self.commands, float(block[0, T]))

    def on_commands(self, msg: Float64MultiArray) -> None:
        """The dyno's look-ahead block: the flow the forecast follows."""
        try:
            block = command_array(msg)
        except ValueError as exc:
            self.get_logger().warning(f'ignoring a malformed flow command block: {exc}')
            return
        self.commands = block
        if self.forecaster is not None:
            problem = self.forecaster.offer_commands(block, self.monitor.t_last)
            if problem:
                self.get_logger().warning(f'forecast ignores a command block: {problem}')

    def _collect(self) -> None:
        """Timer: apply finished estimates even when no telemetry comes; build the margin
        table a few flows a tick."""
        if self.monitor is not None:
            self.monitor.collect()
        if self.margin_builder is not None:
            table = self.margin_builder.step(MARGIN_BUDGET_S)
            if table is not None:
                self.margin_table, self.margin_builder = table, None
                self.next_margin_t = -math.inf

    def figures(self) -> dict[str, float | str]:
        """The monitor's figures as they go to /diagnostics."""
        out: dict[str, float | str] = {'commanded_flow_lpm': si_to_lpm(self.commanded_flow)}
        lost = self.lost_before + (self.counter.lost if self.counter else 0)
        lags = np.array(self.lags) * 1e3
        st = self.estimator.stats
        out.update(samples_received=self.received, samples_lost=lost,
                   samples_analysed=self.analysed,
                   samples_skipped=self.received - self.analysed,
                   resets_followed=self.resets_followed,
                   lag_ms=float(lags[-1]) if lags.size else math.nan,
                   lag_ms_p50=float(np.percentile(lags, 50)) if lags.size else math.nan,
                   lag_ms_p99=float(np.percentile(lags, 99)) if lags.size else math.nan,
                   lag_ms_max=float(lags.max()) if lags.size else math.nan,
                   exponent_estimates=st.done, exponent_windows_skipped=st.skipped,
                   exponent_failures=st.failed, exponent_cpu_s=st.cpu_s,
                   exponent_last_cpu_s=st.last_cpu_s)
        if self.margin is not None:
            m = self.margin
            out.update(margin_growth_rate=m.growth_rate, margin_frequency_hz=m.frequency_hz,
                       margin_damping_ratio=m.damping_ratio,
                       margin_distance_lpm=si_to_lpm(m.distance),
                       margin_multiple_equilibria=str(m.multiple).lower(),
                       margin_bistable=str(m.bistable).lower())
        if self.alarm_times:
            out['last_alarm_change_sim_time'] = self.alarm_times[-1][0]
            out['alarm'] = str(self.alarm_times[-1][1]).lower()
        if self.warning_times:
            t, on, onset = self.warning_times[-1]
            out.update(last_warning_change_sim_time=t, warning=str(on).lower(),
                       warning_onset_sim_time=onset,
                       warning_lead_wall_ms=self.warning_lead_wall_s * 1e3,
                       warnings_raised=sum(1 for _, w, _ in self.warning_times if w))
        if self.forecast_stats.runs:
            fs = self.forecast_stats
            out.update(forecasts=fs.runs, forecast_restarts=fs.restarts,
                       forecast_failures=fs.failed, forecast_cpu_s=fs.cpu_s,
                       forecast_last_cpu_ms=fs.last_cpu_s * 1e3)
        if self.monitor is None:
            return out
        det = self.monitor.detector
        out.update(alarm=str(det.active).lower(), label=det.label,
                   alarms_raised=sum(1 for _, on, _ in self.alarm_times if on),
                   finite_time_lambda_1=det.exponent, lambda_1_per_cycle=det.exponent_per_cycle,
                   sali=det.sali, impacts_total=det.impacts.total)
        if det.last is not None:
            f = det.last
            out.update(dominant_hz=f.dominant_hz, peak_fraction=f.peak_fraction,
                       amplitude_of_stroke=f.amplitude, sustain=f.sustain,
                       impacts_per_s=f.impacts_per_s, window_end_sim_time=f.t,
                       **{f'band_{k}': v for k, v in f.bands.items()})
        return out

    def publish_diagnostics(self) -> None:
        figures = self.figures()
        active = figures.get('alarm') == 'true'
        message = (f"chatter ({figures.get('label')}, {figures.get('dominant_hz', 0):.0f} Hz)"
                   if active else 'no chatter')
        self.pub_diag.publish(status_array(self, STATUS_MONITOR, active, message, figures))


def main(args: list[str] | None = None) -> int:
    """Entry point of `ros2 run valve_twin monitor` and `valve-twin monitor`."""
    argv = list(sys.argv if args is None else args)
    return run_node(MonitorNode, argv, doc=__doc__, name='monitor')


if __name__ == '__main__':
    sys.exit(main())
