"""Rerun views of the twin: the dashboard blueprint, the sinks, and batched logging (pure).

One dashboard for every source (the viz node live, `simulate --rerun`, recordings):
- lift, pressure, velocity and flow as time series on the `sim_time` timeline, logged in
  columns with `send_columns` (never one `log` per sample): every sample, or a min/max per
  millisecond for long runs (from the telemetry, or live from the sim's `/valve/envelope`),
  with the lift at full rate over a trailing window beside them;
- the phase portrait v against x over a trailing window, the spectrum of x on log-log
  axes with the paper's two chatter bands, and a spectrogram of x (frequency against sim
  time), each a 2-D plot with its own axes, ticks and units (`PlotFrame`: Rerun's plot
  views have no log axis and no x-y plot);
- the dominant frequency of x against sim time (the chatter frequency, where x chatters);
- the monitor's stability margin (the least-damped growth rate, the flow to the nearest
  unstable range), finite-time exponent and log10 SALI, each in its own view;
- the alarms and the predictive warnings as a text log.
Units are in the series names and axis titles; the axes are scaled for reading (x in mm,
p in MPa, Q in L/min).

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

from valve_twin.chaos.spectra import dominant_frequency, welch_psd
from valve_twin.contract import N_TELEMETRY, STATUS_MONITOR, T, V, X
from valve_twin.core.model import LPM
from valve_twin.core.params import ValveParams
from valve_twin.io.log_config import VizConfig
from valve_twin.io.rerun_sinks import DEFAULT_PORT, parse_sink
from valve_twin.monitor.detector import BANDS_HZ

TIMELINE = 'sim_time'
DEFAULT_MEMORY_LIMIT = '1GiB'
SPECTRUM_HZ = (50.0, 10000.0)  # the log-frequency axis (Nyquist of 20 kHz telemetry)
SPECTROGRAM_MAX_HZ = 5000.0  # the paper's chatter bands lie below 3 kHz
SPECTROGRAM_STEP_S = 0.05    # [s sim] one spectrogram column per step, of the step's samples
SPECTROGRAM_COLUMNS = 160    # columns shown (8 s of sim time); older ones are dropped
SPECTROGRAM_DB = 60.0        # colour range below the image's peak [dB]
CHATTER_MIN_HZ = 200.0       # the dominant frequency of x above this is shown where the
CHATTER_RMS_MM = 1e-3        # rms of x above it exceeds this [mm] (1 um): a chatter, not
                             # the valve following the flow
BAND_COLORS = {'heavy_poppet': (80, 200, 255), 'pretension': (255, 120, 200)}
LIVE_TRAILING_S = 10.0       # live views of series show the trailing 10 s of sim time
LIVE_TICK_WALL_S = 2.0       # live: everything goes out in one burst every 2 s (wall time):
LIVE_DRAW_WALL_S = 4.0       # the series every burst, the drawn views every other one; a
                             # web viewer under software rendering paints a frame in seconds
                             # and takes in a few chunks a frame (docs/views.md: the lag)
LIVE_SEND_S = 0.5            # (tick 0) the series in columns of 0.5 s of sim time
LIVE_SERIES_HZ = 100.0       # live: the envelope merged to 10 ms intervals (2 points each;
                             # 10 s in a plot of some 500 pixels: 4 points per pixel)
MONITOR_STATUS = STATUS_MONITOR              # the monitor's DiagnosticStatus name
STROKE_M = ValveParams.lift_max              # [m] the baseline stroke: the lift axis' top
FULL_RATE_MAX_SAMPLES = 1_200_000   # offline runs up to this many samples (60 s of sim
                                    # time at 20 kHz): every sample by default
OVERVIEW_SEND_S = 0.25       # [s sim] overview points are sent in columns of this span (few
                             # large chunks: the viewer's cost per chunk dominates small ones)
OVERVIEW_SEND_WALL_S = 0.5   # [s wall] ... or at least this often (a slow live run)
PROBE_BITS = 16              # the lag probe: sim time in PROBE_UNIT_S steps, 16 bits
PROBE_UNIT_S = 0.01          # (655 s before it wraps)
SERIES_SOURCES = ('telemetry', 'envelope')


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


FIGURES = ('chaos/lambda_1', 'chaos/sali', 'stability/growth_rate', 'stability/distance')
"""The monitor's figures on the dashboard, in the order of `DashboardLogger.figures`."""


def dashboard_blueprint(lift_max: float = STROKE_M, *, live: bool = False,
                        probe: bool = False):
    """The dashboard layout sent with every recording (lift axis 0..x2 in mm). live: the
    series views show the trailing LIVE_TRAILING_S of sim time (a viewer that redraws the
    whole run every frame falls behind); probe: a view of the lag probe."""
    import rerun.blueprint as rrb
    top = lift_max * 1e3 * 1.05
    trailing = None
    if live:
        trailing = [rrb.VisibleTimeRange(
            TIMELINE, start=rrb.TimeRangeBoundary.cursor_relative(seconds=-LIVE_TRAILING_S),
            end=rrb.TimeRangeBoundary.cursor_relative())]

    def series(origin: str, name: str, **kwargs):       # (the view's name is the legend)
        return rrb.TimeSeriesView(origin=origin, name=name, time_ranges=trailing,
                                  plot_legend=rrb.PlotLegend(visible=False), **kwargs)

    def plot(origin: str, name: str):
        return rrb.Spatial2DView(origin=origin, name=name, visual_bounds=PlotFrame(
            (0, 1), (0, 1), '', '').bounds(), background=(20, 20, 24))

    bottom = [series('/stability/growth_rate',
                     'stability margin: least-damped growth rate [1/s] (> 0: unstable)'),
              series('/stability/distance', 'flow to the nearest unstable range [L/min]'),
              series('/chaos/lambda_1', 'finite-time lambda_1 [1/s]'),
              series('/chaos/sali', 'log10 SALI (to -16: chaotic; near 0: regular)',
                     axis_y=rrb.ScalarAxis(range=(-16.0, 0.5))),
              rrb.TextLogView(origin='/alarms', name='alarms and warnings')]
    if probe:
        bottom.append(rrb.Spatial2DView(origin='/probe', name='sim-time probe'))
    return rrb.Blueprint(
        rrb.Vertical(
            rrb.Horizontal(
                series('/signals/x', 'lift x [mm]',
                       axis_y=rrb.ScalarAxis(range=(-0.02 * top, top))),
                plot('/recent', 'lift x [mm] at full rate, the last window'),
                series('/signals/p', 'pressure p [MPa]'),
                column_shares=[3, 2, 3]),
            rrb.Horizontal(
                series('/signals/v', 'velocity v [m/s]'),
                series('/signals/q', 'flow Q [L/min]'),
                series('/chatter', 'dominant frequency of x [Hz]',
                       axis_y=rrb.ScalarAxis(range=(0.0, SPECTROGRAM_MAX_HZ)))),
            rrb.Horizontal(
                plot('/phase', 'phase portrait: v [m/s] vs x [mm]'),
                plot('/spectrum', 'spectrum of x [dB mm^2/Hz] vs f [Hz], log-log'),
                plot('/spectrogram', 'spectrogram of x: f [Hz] vs sim time [s]')),
            rrb.Horizontal(*bottom),
            row_shares=[2, 2, 3, 2]),
        rrb.TimePanel(timeline=TIMELINE, state='collapsed',
                      play_state='following' if live else None),
        rrb.SelectionPanel(state='collapsed'), rrb.BlueprintPanel(state='collapsed'))


def viewer_command(port: int, memory_limit: str) -> list[str]:
    """The native viewer, listening on 127.0.0.1:port only, with a memory limit."""
    exe = shutil.which('rerun') or str(Path(sys.executable).with_name('rerun'))
    return [exe, '--bind', '127.0.0.1', '--port', str(port), '--memory-limit', memory_limit,
            '--hide-welcome-screen']


def open_stream(spec: str, application_id: str = 'valve_twin', *, lift_max: float = STROKE_M,
                memory_limit: str = DEFAULT_MEMORY_LIMIT, recording_id: str | None = None,
                live: bool = False, probe: bool = False):
    """A Rerun RecordingStream sending to the sink spec, with the dashboard (live, probe:
    see dashboard_blueprint); None for 'none'. Servers bind to 127.0.0.1 only."""
    kind, arg = parse_sink(spec)
    if kind == 'none':
        return None
    import rerun as rr
    stream = rr.RecordingStream(application_id, recording_id=recording_id)
    stream.set_log_time_enabled(False)     # sim_time is the one timeline (a viewer picks it)
    blueprint = dashboard_blueprint(lift_max, live=live, probe=probe)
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


# ---------------------------------------------------------------------------------------
# 2-D plots drawn in a Spatial2DView: Rerun's plot views have a time axis (TimeSeriesView)
# or a linear bar axis (BarChartView), neither with a log scale; a phase portrait, a log-log
# spectrum and a spectrogram need their own axes, so these draw them: a box, ticks and tick
# labels in data units, on a canvas of CANVAS_W x CANVAS_H units (y down, as in images).

CANVAS_W, CANVAS_H = 160.0, 100.0
AXIS_COLOR = (150, 150, 150)
LABEL_COLOR = (210, 210, 210)


def nice_ticks(lo: float, hi: float, count: int = 5) -> np.ndarray:
    """Round tick values (1, 2 or 5 times a power of ten apart) inside [lo, hi]."""
    if not (np.isfinite(lo) and np.isfinite(hi)) or hi <= lo:
        return np.array([lo])
    raw = (hi - lo) / max(count, 1)
    mag = 10.0 ** np.floor(np.log10(raw))
    step = mag * min((m for m in (1.0, 2.0, 5.0, 10.0) if m * mag >= raw), default=10.0)
    ticks = np.arange(np.ceil(lo / step - 1e-9), np.floor(hi / step + 1e-9) + 1) * step
    return np.round(ticks, 12)


def padded_range(values: np.ndarray, floor: float) -> tuple[float, float]:
    """[min, max] of the finite values widened by 5 % (and to at least floor wide)."""
    v = values[np.isfinite(values)]
    if v.size == 0:
        return 0.0, floor
    lo, hi = float(v.min()), float(v.max())
    mid, half = 0.5 * (lo + hi), max(0.5 * (hi - lo) * 1.05, 0.5 * floor)
    return mid - half, mid + half


def _format(value: float) -> str:
    return f'{value + 0.0:.6g}'              # (+ 0.0: no '-0')


@dataclasses.dataclass(frozen=True)
class PlotFrame:
    """Data (x, y) onto the canvas, x linear or log10; its axes as Rerun primitives."""

    x_range: tuple[float, float]
    y_range: tuple[float, float]
    x_label: str
    y_label: str
    x_log: bool = False
    width: float = CANVAS_W
    height: float = CANVAS_H

    def _x(self, x) -> np.ndarray:
        lo, hi = self.x_range
        x = np.asarray(x, dtype=float)
        if self.x_log:
            x, lo, hi = np.log10(np.maximum(x, 1e-300)), np.log10(lo), np.log10(hi)
        return (x - lo) / (hi - lo) * self.width

    def _y(self, y) -> np.ndarray:
        lo, hi = self.y_range
        return (1.0 - (np.asarray(y, dtype=float) - lo) / (hi - lo)) * self.height

    def to_canvas(self, x, y) -> np.ndarray:
        """(n, 2) canvas points of the data, clipped to the box."""
        pts = np.column_stack([self._x(x), self._y(y)])
        pts[:, 0] = np.clip(pts[:, 0], 0.0, self.width)
        pts[:, 1] = np.clip(pts[:, 1], 0.0, self.height)
        return pts.astype(np.float32)

    def x_ticks(self) -> np.ndarray:
        lo, hi = self.x_range
        if not self.x_log:
            return nice_ticks(lo, hi)
        decades = 10.0 ** np.arange(np.floor(np.log10(lo)), np.ceil(np.log10(hi)) + 1)
        ticks = np.outer(decades, [1.0, 2.0, 5.0]).ravel()
        return ticks[(ticks >= lo * (1 - 1e-9)) & (ticks <= hi * (1 + 1e-9))]

    def bounds(self):
        """The view's fixed visual bounds: the canvas with room for the labels."""
        import rerun.blueprint as rrb
        return rrb.VisualBounds2D(x_range=(-0.16 * self.width, 1.04 * self.width),
                                  y_range=(-0.12 * self.height, 1.3 * self.height))

    def axes(self) -> tuple[list, list]:
        """The box, the ticks, their labels (in data units) and the axis titles: line
        strips [(points, colour, radius)] and texts [(position, text, colour)]."""
        w, h = self.width, self.height
        xt, yt = self.x_ticks(), nice_ticks(*self.y_range)
        xs, ys = self._x(xt), self._y(yt)
        tick = 0.02 * h
        strips = [([[0, 0], [w, 0], [w, h], [0, h], [0, 0]], AXIS_COLOR, 0.15)]
        strips += [([[x, h], [x, h + tick]], AXIS_COLOR, 0.15) for x in xs]
        strips += [([[0, y], [-tick, y]], AXIS_COLOR, 0.15) for y in ys]
        texts = [([x, h + 0.07 * h], _format(v), LABEL_COLOR) for x, v in zip(xs, xt, strict=True)]
        texts += [([-0.08 * w, y], _format(v), LABEL_COLOR) for y, v in zip(ys, yt, strict=True)]
        texts += [([0.5 * w, h + 0.22 * h], self.x_label, LABEL_COLOR),
                  ([0.1 * w, -0.07 * h], self.y_label, LABEL_COLOR)]
        return strips, texts

    def bands(self, *, frequency_on_y: bool = False) -> tuple[list, list]:
        """The paper's chatter bands (BANDS_HZ) across the frame: boxes [(min, size,
        colour)] and their names as texts."""
        boxes, texts = [], []
        for k, (name, (lo, hi)) in enumerate(BANDS_HZ.items()):
            color = BAND_COLORS[name]
            if frequency_on_y:
                top, bottom = self._y([hi, lo])
                boxes.append(([0.0, top], [self.width, bottom - top], color))
                at = [0.3 * self.width, 0.5 * (top + bottom)]
            else:
                left, right = self._x([lo, hi])
                boxes.append(([left, 0.0], [right - left, self.height], color))
                at = [0.5 * (left + right), (0.05 + 0.09 * k) * self.height]
            texts.append((at, f'{name.replace("_", " ")} {lo:.0f}-{hi:.0f} Hz', color))
        return boxes, texts


def log_plot(stream, entity: str, strips: list, texts: list, *, boxes: list = (),
             image: np.ndarray | None = None, static: bool = True) -> None:
    """A drawn plot in one log call (one chunk for the viewer): its line strips, texts
    (as labelled points), boxes and an RGB image under them."""
    import rerun as rr
    parts = [rr.LineStrips2D([np.asarray(pts, dtype=np.float32) for pts, _, _ in strips],
                             colors=[c for _, c, _ in strips],
                             radii=[r for _, _, r in strips], draw_order=3.0),
             rr.Points2D(np.asarray([at for at, _, _ in texts], dtype=np.float32),
                         labels=[text for _, text, _ in texts], show_labels=True,
                         colors=[c for _, _, c in texts], radii=0.01, draw_order=4.0)]
    if boxes:
        parts.append(rr.Boxes2D(mins=[m for m, _, _ in boxes], sizes=[z for _, z, _ in boxes],
                                colors=[c for _, _, c in boxes], radii=0.3, draw_order=2.0))
    if image is not None:
        parts.append(rr.Image(image, draw_order=-1.0))
    stream.log(entity, *parts, static=static)


_LUT_ANCHORS = np.array([[13, 8, 135], [126, 3, 168], [204, 71, 120], [248, 149, 64],
                         [240, 249, 33]], dtype=float)          # plasma-like, dark to bright


def colormap(level: np.ndarray) -> np.ndarray:
    """Levels in [0, 1] -> uint8 RGB (dark blue to yellow)."""
    u = np.clip(np.nan_to_num(level, nan=0.0), 0.0, 1.0) * (len(_LUT_ANCHORS) - 1)
    i = np.minimum(u.astype(int), len(_LUT_ANCHORS) - 2)
    f = (u - i)[..., None]
    return ((1 - f) * _LUT_ANCHORS[i] + f * _LUT_ANCHORS[i + 1]).astype(np.uint8)


def lag_probe_image(t: float, bits: int = PROBE_BITS) -> np.ndarray:
    """The sim time as a machine-readable marker: a 3 x (bits + 2) RGB image whose top and
    bottom rows and end columns are pure red (to find it in a screenshot) and whose middle
    row holds round(t / PROBE_UNIT_S) in binary, most significant bit first, white = 1."""
    code = int(round(t / PROBE_UNIT_S)) % (1 << bits)
    img = np.zeros((3, bits + 2, 3), dtype=np.uint8)
    img[:, :] = (255, 0, 0)
    row = np.array([(code >> (bits - 1 - k)) & 1 for k in range(bits)], dtype=np.uint8)
    img[1, 1:-1] = row[:, None] * 255
    return img


def read_lag_probe(image: np.ndarray, bits: int = PROBE_BITS) -> float | None:
    """The sim time [s] a screenshot's lag probe shows (see lag_probe_image); None if no
    probe is found. image: (h, w, 3) ints 0-255."""
    red = (image[..., 0] > 200) & (image[..., 1] < 60) & (image[..., 2] < 60)
    rows = np.flatnonzero(red.sum(axis=1) > 20)
    if rows.size == 0:
        return None
    top = rows[0]
    bottom = rows[rows - top < 0.5 * image.shape[0]][-1]   # the first marker only
    cols = np.flatnonzero(red[top:bottom + 1].sum(axis=0) > 0.5 * (bottom - top + 1))
    if cols.size < 2 or bottom - top < 6:
        return None
    left, right = cols[0], cols[-1]
    cell = (right - left + 1) / (bits + 2)
    y = int(round(top + 0.5 * (bottom - top)))
    xs = (left + (np.arange(bits) + 1.5) * cell).astype(int)
    value = image[y, xs].astype(float).mean(axis=1)
    code = 0
    for bit in value > 127:
        code = (code << 1) | int(bit)
    return code * PROBE_UNIT_S


@dataclasses.dataclass
class DashboardLogger:
    """Logs telemetry blocks, envelopes and the monitor's figures to a stream (see the
    module).

    config (VizConfig, the one source of the defaults): the phase portrait over the
    trailing phase_window [s sim], redrawn every phase_period; the spectrum of x over
    spectrum_window every spectrum_period; the overview series at overview_hz (the min and
    the max of each 1/overview_hz bucket, at their sample times, so that every peak stays
    visible; 0 = every sample); the lift over the trailing
    recent_window at full rate, a panel that replaces itself (static) every
    spectrum_period, and the phase portrait and the spectrum replaced in the same way, so
    that the viewer holds one window of them, never the whole run (docs/views.md: the
    memory measured). The spectrogram is always one image that replaces itself.

    series_source 'envelope': x, v and p come from `envelope` (the sim's per-millisecond
    min/max, what the live graph sends; envelope_hz > 0: merged into intervals of
    1/envelope_hz), Q and the other views from the telemetry.
    probe: a static image of the sim time of the latest series point sent
    (`lag_probe_image`), to measure how far a viewer lags behind. draw_wall_s: the drawn
    views (phase portrait, spectrum, spectrogram, recent window) are redrawn at most this
    often in wall time (live: a viewer gets fewer, larger updates; 0 = by sim time only).
    tick_wall_s > 0 (live): nothing goes out between ticks of this wall period; at a tick
    the series waiting (envelope, telemetry, dominant frequency, lambda_1 and SALI) go out
    in one column each, then the drawn views if draw_wall_s has passed, then the probe: one
    burst of a few chunks a tick, whatever the stream's rate.
    """

    stream: object
    config: VizConfig = dataclasses.field(default_factory=VizConfig)
    series_source: str = 'telemetry'
    probe: bool = False
    draw_wall_s: float = 0.0
    envelope_hz: float = 0.0
    send_s: float = OVERVIEW_SEND_S
    tick_wall_s: float = 0.0
    samples: int = 0
    envelope_rows: int = 0
    _recent: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, N_TELEMETRY)))
    _pending: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, N_TELEMETRY)))
    _pending_env: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 7)))
    _next_phase: float = -np.inf
    _next_spectrum: float = -np.inf
    _next_column: float = -np.inf
    _columns: list = dataclasses.field(default_factory=list)     # (t, dB per row)
    _dominant: list = dataclasses.field(default_factory=list)    # (t, Hz) not yet sent
    _last_send: float = dataclasses.field(default_factory=time.monotonic)
    _last_env_send: float = dataclasses.field(default_factory=time.monotonic)
    _last_draw: float = -np.inf
    _last_tick: float = dataclasses.field(default_factory=time.monotonic)
    _figures: list = dataclasses.field(default_factory=list)     # FIGURES rows
    _probe_t: float | None = None                                # latest series time sent

    def __post_init__(self) -> None:
        import rerun as rr
        if self.series_source not in SERIES_SOURCES:
            raise ValueError(f'series_source = {self.series_source!r}: one of '
                             f'{", ".join(SERIES_SOURCES)}')
        for s in SIGNALS:                  # (min/max: Rerun averages the points that share
            self.stream.log(s.entity, rr.SeriesLines(   # a pixel; a chatter band would vanish)
                names=s.label, colors=[s.color], aggregation_policy='MinMax'), static=True)
        self.stream.log('chaos/lambda_1', rr.SeriesLines(names='finite-time lambda_1 [1/s]',
                                                         colors=[[170, 60, 200]]), static=True)
        self.stream.log('chaos/sali', rr.SeriesLines(names='log10 SALI',
                                                     colors=[[230, 230, 230]]), static=True)
        self.stream.log('stability/growth_rate', rr.SeriesLines(
            names='least-damped growth rate [1/s]', colors=[[240, 120, 60]]), static=True)
        self.stream.log('stability/distance', rr.SeriesLines(
            names='distance to instability [L/min]', colors=[[80, 200, 200]]), static=True)
        self.stream.log('chatter/dominant_hz', rr.SeriesPoints(
            names='dominant frequency of x [Hz]', colors=[[250, 200, 60]], marker_sizes=3.0),
            static=True)

    @property
    def decimates(self) -> bool:
        """Whether the series are the min/max overview (else every sample)."""
        return self.config.overview_hz > 0

    @property
    def _overview_hz(self) -> float:
        """The telemetry's overview buckets [Hz]: envelope_hz for Q beside an envelope."""
        if self.series_source == 'envelope' and self.envelope_hz > 0:
            return self.envelope_hz
        return self.config.overview_hz

    @property
    def _series_signals(self) -> tuple[Signal, ...]:
        """The signals whose series come from the telemetry."""
        return SIGNALS if self.series_source == 'telemetry' else SIGNALS[3:]

    def telemetry(self, block: np.ndarray) -> None:
        """One [n x 5] block (t, x, v, p, q in SI) at full rate: the series (every sample or
        the overview), then the phase portrait, the spectrum, the spectrogram and the
        recent window when due."""
        block = block[np.all(np.isfinite(block), axis=1)]
        if block.shape[0] == 0:
            return
        back = np.flatnonzero(np.diff(block[:, T]) < 0)
        if back.size:                                # time goes back inside the block:
            self.telemetry(block[:back[0] + 1])      # the parts one after the other
            self.telemetry(block[back[0] + 1:])
            return
        if self._recent.shape[0] and block[0, 0] < self._recent[-1, 0]:
            if self.tick_wall_s > 0:                 # sim time went back (a loop, a reset):
                self._flush_pending(final=True)      # send what waits,
            else:
                self._flush_overview()
            self._recent = self._recent[:0]          # start the windows over
            self._columns, self._dominant = [], []
            self._next_phase = self._next_spectrum = self._next_column = -np.inf
        if self.tick_wall_s > 0:
            self._pending = np.concatenate([self._pending, block])   # sent at the tick
        elif self.decimates:
            rows = np.concatenate([self._pending, block])
            if (rows[-1, 0] - rows[0, 0] >= self.send_s
                    or time.monotonic() - self._last_send >= max(OVERVIEW_SEND_WALL_S,
                                                                 self.send_s)):
                bucket = np.floor(rows[:, 0] * self._overview_hz + 1e-9)
                done = bucket < bucket[-1]           # the last bucket may still grow
                self._pending = rows[~done]
                self._send_series(rows[done], bucket[done])
            else:
                self._pending = rows
        else:
            self._send_series(block, None)
        self.samples += block.shape[0]
        cfg = self.config
        keep = max(cfg.phase_window, cfg.spectrum_window, cfg.recent_window,
                   SPECTROGRAM_STEP_S)
        recent = np.concatenate([self._recent, block])
        self._recent = recent[recent[:, T] >= block[-1, T] - keep]
        t = float(block[-1, 0])
        if t >= self._next_column:
            self._column(t)
            self._next_column = (t if np.isinf(self._next_column) else
                                 self._next_column) + SPECTROGRAM_STEP_S
            if self._next_column <= t:
                self._next_column = t + SPECTROGRAM_STEP_S
        if self.tick_wall_s > 0:
            self._maybe_tick()
            return
        paced = time.monotonic() - self._last_draw >= self.draw_wall_s
        if t >= self._next_phase and paced:
            self._phase(t)
            self._next_phase = t + self.config.phase_period
        if t >= self._next_spectrum and paced:
            self._spectrum(t)
            self._recent_window(t)
            self._spectrogram()
            self._next_spectrum = t + self.config.spectrum_period
            self._last_draw = time.monotonic()

    def envelope(self, rows: np.ndarray) -> None:
        """The sim's envelope rows [n x 7] (t = interval end, x_min, x_max, v_min, v_max,
        p_min, p_max in SI) as the x, v and p series: each interval's min at its middle and
        its max at its end, sent in columns of OVERVIEW_SEND_S (or OVERVIEW_SEND_WALL_S)."""
        rows = rows[np.all(np.isfinite(rows), axis=1)]
        if rows.shape[0] == 0:
            return
        if self._pending_env.shape[0] and rows[0, 0] <= self._pending_env[-1, 0]:
            self._flush_envelope()                   # time went back: send what waits
        self.envelope_rows += rows.shape[0]
        self._pending_env = np.concatenate([self._pending_env, rows])
        if self.tick_wall_s > 0:
            self._maybe_tick()
            return
        span = self._pending_env[-1, 0] - self._pending_env[0, 0]
        if span >= self.send_s or time.monotonic() - self._last_env_send >= \
                max(OVERVIEW_SEND_WALL_S, self.send_s):
            self._flush_envelope()

    def _maybe_tick(self, force: bool = False) -> None:
        """At a tick (tick_wall_s since the last, or force): the waiting series, the drawn
        views when draw_wall_s has passed, then the probe."""
        now = time.monotonic()
        if not force and now - self._last_tick < self.tick_wall_s:
            return
        self._last_tick = now
        self._flush_envelope()
        self._flush_pending(final=force)
        self._flush_figures()
        if self._recent.shape[0] and (force or now - self._last_draw >= self.draw_wall_s):
            t = float(self._recent[-1, T])
            self._phase(t)
            self._spectrum(t)
            self._recent_window(t)
            self._spectrogram()
            self._last_draw = now
        elif self._dominant:
            self._send_dominant()
        if self._probe_t is not None:
            self._log_probe(self._probe_t)
            self._probe_t = None

    def _flush_pending(self, final: bool = False) -> None:
        """(tick) The telemetry rows waiting: every row, or the overview of the complete
        buckets (all of them when final)."""
        rows = self._pending
        if rows.shape[0] == 0:
            return
        if not self.decimates:
            self._pending = rows[:0]
            self._send_series(rows, None)
            return
        bucket = np.floor(rows[:, 0] * self._overview_hz + 1e-9)
        done = np.ones(bucket.size, dtype=bool) if final else bucket < bucket[-1]
        self._pending = rows[~done]
        self._send_series(rows[done], bucket[done])

    def _flush_figures(self) -> None:
        """(tick) the monitor's figures waiting (FIGURES), one column each."""
        import rerun as rr
        if not self._figures:
            return
        rows = np.array(self._figures, dtype=float)
        self._figures = []
        for col, entity in enumerate(FIGURES, start=1):
            ok = np.isfinite(rows[:, col])
            if ok.any():
                self.stream.send_columns(entity,
                                         indexes=[rr.TimeColumn(TIMELINE, duration=rows[ok, 0])],
                                         columns=rr.Scalars.columns(scalars=rows[ok, col]))

    def _flush_envelope(self) -> None:
        import rerun as rr
        rows = self._pending_env
        self._pending_env = rows[:0]
        self._last_env_send = time.monotonic()
        if rows.shape[0] == 0:
            return
        if self.envelope_hz > 0:                     # coarser intervals: merged
            bucket = np.ceil(rows[:, 0] * self.envelope_hz - 1e-6)
            starts = np.flatnonzero(np.r_[True, bucket[1:] != bucket[:-1]])
            merged = np.maximum.reduceat(rows, starts, axis=0)     # t: the interval end
            merged[:, 1::2] = np.minimum.reduceat(rows[:, 1::2], starts, axis=0)
            rows = merged
        t = rows[:, 0]
        dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0 / max(
            self.envelope_hz or self.config.overview_hz, 1.0)
        times = np.column_stack([t - 0.5 * dt, t]).ravel()
        for s, col in zip(SIGNALS[:3], (1, 3, 5), strict=True):
            values = rows[:, col:col + 2].ravel() * s.scale
            self.stream.send_columns(s.entity,
                                     indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                                     columns=rr.Scalars.columns(scalars=values))
        self._sent_up_to(float(t[-1]))

    def _sent_up_to(self, t: float) -> None:
        """The series are sent up to sim time t: the probe shows it (at the tick's end)."""
        if self.tick_wall_s > 0:
            self._probe_t = t
        else:
            self._log_probe(t)

    def _log_probe(self, t: float) -> None:
        if self.probe:
            import rerun as rr
            self.stream.log('probe', rr.Image(lag_probe_image(t)), static=True)

    def _send_series(self, rows: np.ndarray, bucket: np.ndarray | None) -> None:
        """The telemetry's series of rows: every row (bucket None) or each bucket's min and
        max."""
        import rerun as rr
        if rows.shape[0] == 0:
            return
        self._last_send = time.monotonic()
        if bucket is not None:
            starts = np.flatnonzero(np.r_[True, bucket[1:] != bucket[:-1]])
            ends = np.r_[starts[1:], bucket.size] - 1
        for s in self._series_signals:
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
        if self.series_source == 'telemetry':
            self._sent_up_to(float(rows[-1, 0]))

    def _flush_overview(self) -> None:
        if self._pending.shape[0]:
            rows = self._pending
            self._send_series(rows, np.floor(rows[:, 0] * self._overview_hz + 1e-9))
            self._pending = rows[:0]

    def _window(self, t: float, span: float) -> np.ndarray:
        return self._recent[self._recent[:, T] >= t - span - 1e-12]

    def _recent_window(self, t: float) -> None:
        """The lift over the trailing recent_window at full rate, replacing the last one."""
        w = self._window(t, self.config.recent_window)
        if w.shape[0] < 2:
            return
        ms, mm = (w[:, T] - t) * 1e3, w[:, X] * 1e3
        frame = PlotFrame((float(ms[0]), 0.0), padded_range(mm, 0.01),
                          'ms before the latest sample', 'x [mm]')
        strips, texts = frame.axes()
        strips.append((frame.to_canvas(ms, mm), SIGNALS[0].color, 0.25))
        log_plot(self.stream, 'recent', strips, texts)

    def _phase(self, t: float) -> None:
        """v against x over the trailing phase_window (axes scaled to the orbit)."""
        w = self._window(t, self.config.phase_window)
        if w.shape[0] < 2:
            return
        mm, v = w[:, X] * 1e3, w[:, V]
        frame = PlotFrame(padded_range(mm, 0.01), padded_range(v, 0.01), 'lift x [mm]',
                          'velocity v [m/s]')
        strips, texts = frame.axes()
        strips.append((frame.to_canvas(mm, v), (230, 80, 60), 0.3))
        self.stream.set_time(TIMELINE, duration=t)
        log_plot(self.stream, 'phase', strips, texts,
                 static=self.decimates)            # a long run keeps only the latest

    def _spectrum(self, t: float) -> None:
        """The Welch PSD of x over spectrum_window, in dB on a log-frequency axis, with the
        paper's bands."""
        w = self._window(t, self.config.spectrum_window)
        if w.shape[0] < 64:
            return
        rate = 1.0 / float(np.median(np.diff(w[:, 0])))
        freqs, power = welch_psd(w[:, X] * 1e3, rate)
        shown = (freqs >= SPECTRUM_HZ[0]) & (freqs <= SPECTRUM_HZ[1])
        db = 10.0 * np.log10(np.maximum(power[shown], 1e-30))
        top = 10.0 * np.ceil(db.max() / 10.0 + 1e-9)
        frame = PlotFrame(SPECTRUM_HZ, (top - 100.0, top), 'f [Hz] (log)',
                          'PSD of x [dB re 1 mm^2/Hz]', x_log=True)
        strips, texts = frame.axes()
        boxes, names = frame.bands()
        strips.append((frame.to_canvas(freqs[shown], db), (240, 240, 90), 0.3))
        self.stream.set_time(TIMELINE, duration=t)
        log_plot(self.stream, 'spectrum', strips, texts + names, boxes=boxes,
                 static=self.decimates)

    def _column(self, t: float) -> None:
        """One spectrogram column: the PSD of x over the trailing SPECTROGRAM_STEP_S, on
        rows of 0..SPECTROGRAM_MAX_HZ; and the dominant frequency where x chatters."""
        w = self._window(t, SPECTROGRAM_STEP_S)
        if w.shape[0] < 64:
            return
        rate = 1.0 / float(np.median(np.diff(w[:, 0])))
        mm = w[:, X] * 1e3
        s = w[:, 0] - w[-1, 0]                       # the slow motion (the valve following
        mm = mm - np.polyval(np.polyfit(s, mm, 2), s)   # the flow) off: it leaks upwards
        freqs, power = welch_psd(mm, rate, segment=min(512, mm.size))
        rows = np.linspace(0.0, SPECTROGRAM_MAX_HZ, int(CANVAS_H))
        index = np.clip(np.searchsorted(freqs, rows), 0, freqs.size - 1)
        self._columns.append((t, 10.0 * np.log10(np.maximum(power[index], 1e-30))))
        del self._columns[:-SPECTROGRAM_COLUMNS]
        fast = freqs > CHATTER_MIN_HZ                # the rms of x above 200 Hz
        if np.sqrt(power[fast].sum() * (freqs[1] - freqs[0])) > CHATTER_RMS_MM:
            self._dominant.append((t, dominant_frequency(freqs, power,
                                                         f_min=CHATTER_MIN_HZ)))

    def _send_dominant(self) -> None:
        """The dominant frequencies not yet sent, in one column."""
        import rerun as rr
        if self._dominant:
            t, hz = np.array(self._dominant).T
            self._dominant = []
            self.stream.send_columns('chatter/dominant_hz',
                                     indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                                     columns=rr.Scalars.columns(scalars=hz))

    def _spectrogram(self) -> None:
        """The spectrogram image (newest column right, high frequencies up), with its
        axes and the bands, replacing the last one; the dominant frequencies since."""
        self._send_dominant()
        if not self._columns:
            return
        times = np.array([c[0] for c in self._columns])
        db = np.array([c[1] for c in self._columns]).T[::-1]       # rows: high f first
        level = (db - (db.max() - SPECTROGRAM_DB)) / SPECTROGRAM_DB
        cols = np.minimum((np.arange(int(CANVAS_W)) * len(times)) // int(CANVAS_W),
                          len(times) - 1)
        frame = PlotFrame((float(times[0]) - SPECTROGRAM_STEP_S, float(times[-1])),
                          (0.0, SPECTROGRAM_MAX_HZ), 'sim time [s]', 'f [Hz]')
        strips, texts = frame.axes()
        boxes, names = frame.bands(frequency_on_y=True)
        log_plot(self.stream, 'spectrogram', strips, texts + names, boxes=boxes,
                 image=colormap(level[:, cols]))

    def figures(self, t: float, lambda_1: float | None, sali: float | None,
                growth_rate: float | None = None, distance_lpm: float | None = None) -> None:
        """The monitor's figures at sim time t [s]: finite-time exponent [1/s], SALI (shown
        as log10), the stability margin's growth rate [1/s] and distance [L/min] (an
        unknown or infinite one is not drawn)."""
        import rerun as rr
        log_sali = None if sali is None or not np.isfinite(sali) else \
            float(np.log10(max(sali, 1e-16)))
        row = [np.nan if v is None or not np.isfinite(v) else float(v)
               for v in (lambda_1, log_sali, growth_rate, distance_lpm)]
        if not np.isfinite(row).any():
            return
        if self.tick_wall_s > 0:                     # sent at the next tick
            self._figures.append((t, *row))
            return
        self.stream.set_time(TIMELINE, duration=t)
        for entity, value in zip(FIGURES, row, strict=True):
            if np.isfinite(value):
                self.stream.log(entity, rr.Scalars(value))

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
        """Log the overview's last bucket, the waiting envelope and the last spectrogram,
        flush (at most timeout_s: a viewer that went away must not hang us) and
        disconnect; a saved .rrd is complete after this."""
        try:
            if self.tick_wall_s > 0:
                self._maybe_tick(force=True)
            else:
                self._flush_overview()
                self._flush_envelope()
                self._spectrogram()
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
    lambda_1, SALI and the stability margin as series, each alarm and warning change once,
    at its exact sim time."""

    logger: DashboardLogger
    _last_change: float | None = None
    _last_warning: float | None = None
    _last_window: float | None = None

    def push(self, values: dict[str, str], t_fallback: float) -> bool:
        """One status; True if it carried a new alarm change. Figures of a window already
        logged (the monitor repeats them while its window stands still) are skipped."""
        window = _number(values, 'window_end_sim_time') or t_fallback
        if window != self._last_window:
            self._last_window = window
            self.logger.figures(window, _number(values, 'finite_time_lambda_1'),
                                _number(values, 'sali'), _number(values, 'margin_growth_rate'),
                                _number(values, 'margin_distance_lpm'))
        warning = _number(values, 'last_warning_change_sim_time')
        if warning is not None and warning != self._last_warning:
            self._last_warning = warning
            active = values.get('warning') == 'true'
            onset = _number(values, 'warning_onset_sim_time')
            self.logger.alarm(warning, active, f'chatter warning: the twin chatters from sim '
                              f't = {onset:.4f} s' if active and onset is not None else
                              'chatter warning cleared')
        change = _number(values, 'last_alarm_change_sim_time')
        if change is None or change == self._last_change:
            return False
        self._last_change = change
        active = values.get('alarm') == 'true'
        self.logger.alarm(change, active, alarm_text(active, values))
        return True
