"""Rerun views of the twin: the dashboard blueprint, the sinks, and batched logging (pure).

One dashboard for every source (the viz node live, `simulate --rerun`, recordings): lift,
pressure, velocity and flow as time series on the `sim_time` timeline, logged in blocks
with `send_columns` (never one `log` per sample), as a min/max overview for long runs with
the lift at full rate over a trailing window beside it; a 3-D phase portrait (x, v, p) over a
trailing window; the spectrum of x as a bar chart; the finite-time exponent and SALI;
the alarms as a text log. Units are in the series names; the axes are scaled for reading
(x in mm, p in MPa, Q in L/min).

Sinks (`--rerun` / the viz node's `sink` parameter; their forms are checked by
`rerun_sinks`): `none`, `save:PATH.rrd`, `spawn` (a local viewer), `connect[:URL]` (a
running viewer; default rerun+http://127.0.0.1:9876/proxy), `serve[:PORT]` (a gRPC server
bound to 127.0.0.1, default port 9876).
"""

from __future__ import annotations

import dataclasses
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from valve_twin.chaos.spectra import welch_psd
from valve_twin.core.model import LPM
from valve_twin.io.log_config import VizConfig
from valve_twin.io.rerun_sinks import DEFAULT_PORT, parse_sink

TIMELINE = 'sim_time'
DEFAULT_MEMORY_LIMIT = '1GiB'
SPECTRUM_MAX_HZ = 5000.0     # the paper's chatter bands lie below 3 kHz
MONITOR_STATUS = 'valve_monitor: chatter'   # the monitor's DiagnosticStatus name
FULL_RATE_MAX_SAMPLES = 1_200_000   # offline runs up to this many samples (60 s of sim
                                    # time at 20 kHz): every sample by default
OVERVIEW_SEND_S = 0.25       # [s sim] overview points are sent in columns of this span (few
                             # large chunks: the viewer's cost per chunk dominates small ones)
OVERVIEW_SEND_WALL_S = 0.5   # [s wall] ... or at least this often (a slow live run)


@dataclasses.dataclass(frozen=True)
class Signal:
    """One telemetry column as plotted."""

    entity: str
    column: int            #: in the [n x 5] block t, x, v, p, q
    scale: float           #: SI value times scale = plotted value
    label: str             #: series name, with its unit
    color: tuple[int, int, int]


SIGNALS = (Signal('signals/x', 1, 1e3, 'lift x [mm]', (230, 80, 60)),
           Signal('signals/v', 2, 1.0, 'velocity v [m/s]', (60, 140, 230)),
           Signal('signals/p', 3, 1e-6, 'pressure p [MPa]', (90, 180, 90)),
           Signal('signals/q', 4, 1.0 / LPM, 'flow Q [L/min]', (200, 160, 40)))


def dashboard_blueprint(lift_max: float = 1.7e-3):
    """The dashboard layout sent with every recording (lift axis 0..x2 in mm)."""
    import rerun.blueprint as rrb
    top = lift_max * 1e3 * 1.05
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                rrb.TimeSeriesView(origin='/signals/x', name='lift x [mm]',
                                   axis_y=rrb.ScalarAxis(range=(-0.02 * top, top))),
                rrb.BarChartView(origin='/recent', name='lift x [mm], the last window at '
                                 'full rate, vs ms before its end'),
                rrb.TimeSeriesView(origin='/signals/p', name='pressure p [MPa]'),
                column_shares=[3, 2, 3]),
            rrb.Horizontal(
                rrb.TimeSeriesView(origin='/signals/v', name='velocity v [m/s]'),
                rrb.TimeSeriesView(origin='/signals/q', name='flow Q [L/min]')),
            rrb.Horizontal(
                rrb.Spatial3DView(origin='/phase', name='phase portrait: x [mm], v [m/s], '
                                  'p [MPa]'),
                rrb.BarChartView(origin='/spectrum', name='spectrum of x [mm^2/Hz] vs Hz'),
                rrb.Vertical(
                    rrb.TimeSeriesView(origin='/chaos', name='finite-time lambda_1 [1/s], SALI'),
                    rrb.TextLogView(origin='/alarms', name='alarms'))),
            row_shares=[2, 2, 3]),
        collapse_panels=True)


def viewer_command(port: int, memory_limit: str) -> list[str]:
    """The native viewer, listening on 127.0.0.1:port only, with a memory limit."""
    exe = shutil.which('rerun') or str(Path(sys.executable).with_name('rerun'))
    return [exe, '--bind', '127.0.0.1', '--port', str(port), '--memory-limit', memory_limit,
            '--hide-welcome-screen']


def open_stream(spec: str, application_id: str = 'valve_twin', *, lift_max: float = 1.7e-3,
                memory_limit: str = DEFAULT_MEMORY_LIMIT, recording_id: str | None = None):
    """A Rerun RecordingStream sending to the sink spec, with the dashboard; None for
    'none'. Servers bind to 127.0.0.1 only."""
    kind, arg = parse_sink(spec)
    if kind == 'none':
        return None
    import rerun as rr
    stream = rr.RecordingStream(application_id, recording_id=recording_id)
    blueprint = dashboard_blueprint(lift_max)
    if kind == 'save':
        stream.set_sinks(rr.FileSink(arg), default_blueprint=blueprint)
    elif kind == 'spawn':                # (rr.spawn would let the viewer bind 0.0.0.0)
        subprocess.Popen(viewer_command(DEFAULT_PORT, memory_limit), start_new_session=True,
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        stream.set_sinks(rr.GrpcSink(f'rerun+http://127.0.0.1:{DEFAULT_PORT}/proxy'),
                         default_blueprint=blueprint)
    elif kind == 'connect':
        stream.set_sinks(rr.GrpcSink(arg), default_blueprint=blueprint)
    else:
        stream.set_sinks(rr.GrpcServerSink(bind_ip='127.0.0.1', port=int(arg),
                                           server_memory_limit=memory_limit),
                         default_blueprint=blueprint)
    return stream


def offline_config(samples: float | None, overview_hz: float | None = None) -> VizConfig:
    """The view settings of an offline run (simulate, view) of about `samples` telemetry
    samples: overview_hz if given; else every sample up to FULL_RATE_MAX_SAMPLES, the
    overview beyond (or when the count is unknown)."""
    if overview_hz is None:
        short = samples is not None and samples <= FULL_RATE_MAX_SAMPLES
        overview_hz = 0.0 if short else VizConfig().overview_hz
    return VizConfig(sink='none', overview_hz=overview_hz)


@dataclasses.dataclass
class DashboardLogger:
    """Logs telemetry blocks and the monitor's figures to a stream (see the module).

    config (VizConfig, the one source of the defaults): the phase portrait over the
    trailing phase_window [s sim], redrawn every phase_period; the spectrum of x over
    spectrum_window every spectrum_period; the overview series at overview_hz (the min and
    the max of each 1/overview_hz bucket, at their sample times, so that every peak stays
    visible; 0 = every sample) and, while it decimates, the lift over the trailing
    recent_window at full rate, a panel that replaces itself (static) every
    spectrum_period, and the phase portrait replaced in the same way, so that the viewer
    holds one window of them, never the whole run (docs/views.md: the memory measured).
    """

    stream: object
    config: VizConfig = dataclasses.field(default_factory=VizConfig)
    samples: int = 0
    _recent: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 5)))
    _pending: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 5)))
    _next_phase: float = -np.inf
    _next_spectrum: float = -np.inf
    _last_send: float = dataclasses.field(default_factory=time.monotonic)

    def __post_init__(self) -> None:
        import rerun as rr
        for s in SIGNALS:
            self.stream.log(s.entity, rr.SeriesLines(names=s.label, colors=[s.color]),
                            static=True)
        self.stream.log('chaos/lambda_1', rr.SeriesLines(names='finite-time lambda_1 [1/s]',
                                                         colors=[[170, 60, 200]]), static=True)
        self.stream.log('chaos/sali', rr.SeriesLines(names='SALI', colors=[[100, 100, 100]]),
                        static=True)

    @property
    def decimates(self) -> bool:
        """Whether the series are the min/max overview (else every sample)."""
        return self.config.overview_hz > 0

    def telemetry(self, block: np.ndarray) -> None:
        """One [n x 5] block (t, x, v, p, q in SI) at full rate: the series (every sample or
        the overview), then the phase portrait, the spectrum and the recent window when
        due."""
        block = block[np.all(np.isfinite(block), axis=1)]
        if block.shape[0] == 0:
            return
        back = np.flatnonzero(np.diff(block[:, 0]) < 0)
        if back.size:                                # time goes back inside the block:
            self.telemetry(block[:back[0] + 1])      # the parts one after the other
            self.telemetry(block[back[0] + 1:])
            return
        if self._recent.shape[0] and block[0, 0] < self._recent[-1, 0]:
            self._flush_overview()                   # sim time went back (a loop, a reset):
            self._recent = self._recent[:0]          # start the windows over
            self._next_phase = self._next_spectrum = -np.inf
        if self.decimates:
            rows = np.concatenate([self._pending, block])
            if (rows[-1, 0] - rows[0, 0] >= OVERVIEW_SEND_S
                    or time.monotonic() - self._last_send >= OVERVIEW_SEND_WALL_S):
                bucket = np.floor(rows[:, 0] * self.config.overview_hz + 1e-9)
                done = bucket < bucket[-1]           # the last bucket may still grow
                self._pending = rows[~done]
                self._send_series(rows[done], bucket[done])
            else:
                self._pending = rows
        else:
            self._send_series(block, None)
        self.samples += block.shape[0]
        cfg = self.config
        keep = max(cfg.phase_window, cfg.spectrum_window, cfg.recent_window)
        recent = np.concatenate([self._recent, block])
        self._recent = recent[recent[:, 0] >= block[-1, 0] - keep]
        t = float(block[-1, 0])
        if t >= self._next_phase:
            self._phase(t)
            self._next_phase = t + self.config.phase_period
        if t >= self._next_spectrum:
            self._spectrum(t)
            self._recent_window(t)
            self._next_spectrum = t + self.config.spectrum_period

    def _send_series(self, rows: np.ndarray, bucket: np.ndarray | None) -> None:
        """The 4 series of rows: every row (bucket None) or each bucket's min and max."""
        import rerun as rr
        if rows.shape[0] == 0:
            return
        self._last_send = time.monotonic()
        if bucket is not None:
            starts = np.flatnonzero(np.r_[True, bucket[1:] != bucket[:-1]])
            ends = np.r_[starts[1:], bucket.size] - 1
        for s in SIGNALS:
            values = rows[:, s.column]
            if bucket is None:
                keep = slice(None)
            else:                          # rows sorted by bucket, then by value in each
                order = np.lexsort((values, bucket))
                keep = np.unique(np.concatenate([order[starts], order[ends]]))  # time order
            times = rr.TimeColumn(TIMELINE, duration=rows[keep, 0])
            self.stream.send_columns(s.entity, indexes=[times],
                                     columns=rr.Scalars.columns(scalars=values[keep] *
                                                                s.scale))

    def _flush_overview(self) -> None:
        if self._pending.shape[0]:
            rows = self._pending
            self._send_series(rows, np.floor(rows[:, 0] * self.config.overview_hz + 1e-9))
            self._pending = rows[:0]

    def _recent_window(self, t: float) -> None:
        """The lift over the trailing recent_window at full rate, replacing the last one."""
        import rerun as rr
        if not self.decimates:
            return
        w = self._recent[self._recent[:, 0] >= t - self.config.recent_window]
        if w.shape[0] < 2:
            return
        dt_ms = float(np.median(np.diff(w[:, 0]))) * 1e3
        self.stream.log('recent/x', rr.BarChart(
            (w[:, 1] * 1e3).astype(np.float32), abscissa=((w[:, 0] - t) * 1e3).astype(
                np.float32), widths=np.full(w.shape[0], dt_ms, dtype=np.float32),
            color=SIGNALS[0].color), static=True)

    def _phase(self, t: float) -> None:
        import rerun as rr
        w = self._recent[self._recent[:, 0] >= t - self.config.phase_window]
        points = np.column_stack([w[:, 1] * 1e3, w[:, 2], w[:, 3] * 1e-6])
        self.stream.set_time(TIMELINE, duration=t)
        self.stream.log('phase', rr.LineStrips3D([points], radii=0.003, colors=[[230, 80, 60]]),
                        static=self.decimates)     # a long run keeps only the latest

    def _spectrum(self, t: float) -> None:
        import rerun as rr
        w = self._recent[self._recent[:, 0] >= t - self.config.spectrum_window]
        if w.shape[0] < 64:
            return
        rate = 1.0 / float(np.median(np.diff(w[:, 0])))
        freqs, power = welch_psd(w[:, 1] * 1e3, rate)
        shown = freqs <= SPECTRUM_MAX_HZ
        self.stream.set_time(TIMELINE, duration=t)
        self.stream.log('spectrum', rr.BarChart(power[shown], abscissa=freqs[shown],
                                                widths=np.full(int(shown.sum()),
                                                               freqs[1] - freqs[0])))

    def figures(self, t: float, lambda_1: float | None, sali: float | None) -> None:
        """The monitor's finite-time exponent [1/s] and SALI at sim time t [s]."""
        import rerun as rr
        self.stream.set_time(TIMELINE, duration=t)
        if lambda_1 is not None and np.isfinite(lambda_1):
            self.stream.log('chaos/lambda_1', rr.Scalars(lambda_1))
        if sali is not None and np.isfinite(sali):
            self.stream.log('chaos/sali', rr.Scalars(sali))

    def alarm(self, t: float, active: bool, text: str) -> None:
        """An alarm change at sim time t [s] (WARN when raised, INFO when cleared)."""
        import rerun as rr
        self.stream.set_time(TIMELINE, duration=t)
        level = rr.TextLogLevel.WARN if active else rr.TextLogLevel.INFO
        self.stream.log('alarms', rr.TextLog(text, level=level))

    def trajectory(self, t: np.ndarray, y: np.ndarray, q: np.ndarray,
                   block_s: float = 0.02) -> None:
        """An offline run, logged as the live graph would log it (blocks of block_s)."""
        block = np.column_stack([t, y, q])
        edges = np.searchsorted(t, np.arange(t[0], t[-1] + block_s, block_s), side='right')
        edges[-1] = t.size                           # (rounding must not drop the last)
        for lo, hi in zip(np.r_[0, edges[:-1]], edges, strict=True):
            if hi > lo:
                self.telemetry(block[lo:hi])

    def close(self, timeout_s: float = 10.0) -> None:
        """Log the overview's last bucket, flush (at most timeout_s: a viewer that went away
        must not hang us) and disconnect; a saved .rrd is complete after this."""
        try:
            self._flush_overview()
            self.stream.flush(timeout_sec=timeout_s)
        finally:
            self.stream.disconnect()


def _number(values: dict[str, str], key: str) -> float | None:
    try:
        return float(values[key])
    except (KeyError, ValueError):
        return None


def alarm_text(active: bool, values: dict[str, str]) -> str:
    """'chatter alarm raised: periodic, 2150 Hz' from the monitor's figures (or cleared)."""
    if not active:
        return 'chatter alarm cleared'
    hz = _number(values, 'dominant_hz')
    detail = ', '.join(p for p in (values.get('label', ''), f'{hz:.0f} Hz' if hz else '') if p)
    return 'chatter alarm raised' + (f': {detail}' if detail else '')


@dataclasses.dataclass
class MonitorFigures:
    """The monitor's status key-values (as it puts them on /diagnostics) onto the dashboard:
    lambda_1 and SALI as series, each alarm change once, at its exact sim time."""

    logger: DashboardLogger
    _last_change: float | None = None
    _last_window: float | None = None

    def push(self, values: dict[str, str], t_fallback: float) -> bool:
        """One status; True if it carried a new alarm change. Figures of a window already
        logged (the monitor repeats them while its window stands still) are skipped."""
        window = _number(values, 'window_end_sim_time') or t_fallback
        if window != self._last_window:
            self._last_window = window
            self.logger.figures(window, _number(values, 'finite_time_lambda_1'),
                                _number(values, 'sali'))
        change = _number(values, 'last_alarm_change_sim_time')
        if change is None or change == self._last_change:
            return False
        self._last_change = change
        active = values.get('alarm') == 'true'
        self.logger.alarm(change, active, alarm_text(active, values))
        return True
