"""Watching a running valve against its calibrated twin: per-window residuals and a
model-mismatch alarm (pure: numpy, scipy; the twin runs on `integrate.session`).

`Tracker` is fed the measured samples in time order (t [s], q [m³/s], p [Pa], and the
lift x [m] where it is measured). It cuts them into windows of `window_s` and, for each,
runs the twin over the window, driven by the measured flow, from a state synchronised
with the valve at the window's start:

    x, v   where the lift is measured and the valve chatters, or the window is the
           first quiet one after chatter, a flow step or a skipped window: from the
           measured lift (`track_features.sync_lift`: a parabola through
           `sync_samples` samples of a poppet in flight); else the twin's own state at
           the end of the previous window (a quiet valve has one state the twin
           settles to: a mismatch then shows in the pressure and the lift, which a lift
           imposed on the twin every window would hide)
    p      the measured pressure less the sensor's estimated offset b(t)

A chattering valve is chaotic, so the windows are compared by their features
(`track_features`: mean pressure, RMS about it, dominant frequency; the mean lift) and
only where both are in the same regime (both quiet, or both chattering, the RMS above
`chatter_pa`, with RMSs within a factor of 2); a window where one chatters and the other
does not is skipped and counted (the twin did not reach the valve's attractor).
Without a measured lift only quiet windows are compared: from the pressure alone the
twin cannot be put on the valve's chaotic orbit. Residuals, measured minus twin:

    r_mean = mean_m - mean_t - b(t)      [Pa]
    r_rms  = rms_m - rms_t               [Pa]  (the noise removed from rms_m; where one
                                                exceeds rms_noise_factor noise stds)
    r_freq = (f_m - f_t) / f_t           [-]   (windows where both chatter)
    r_lift = mean x_m - mean x_t         [m]   (with a lift, settle_s after a flow step)

A window with a flow step inside is skipped as a transient, one that lost samples (a
lossy transport) as 'gaps'. Each residual is normalised
by the spread learnt over the first `learn_s` (the calibrated valve is taken as true
there): z = r / sqrt(s² + (c A)²), with s [SI] the robust spread of the quiet windows
(at least the noise's share of a window mean), c [-] the relative spread of the
chattering windows (at least `min_relative_spread`) and A the window's larger pressure
RMS [Pa] or lift std [m]; a freq residual is divided by c_freq alone (each spread
counted `spread_factor` times). The pressure sensor's offset and slow drift enter
r_mean only: b(t) is followed by a Kalman filter of the offset and its rate
(`offset_filter`) updated with the quiet windows' mean residuals, during the learning
period and after it, but not while the mean's CUSUM is above `offset_freeze` of its
threshold, so a drifting sensor moves b and a changed valve does not.

The alarm is a two-sided CUSUM on each z (clipped to +-`z_clip`, so one transient window
counts little): S+ = max(0, S+ + z - k), S- = max(0, S- - z - k); raised when a sum
exceeds h, cleared (hysteresis) once every sum is below `clear_fraction` h.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from valve_twin.calibrate.offset_filter import OffsetFilter
from valve_twin.calibrate.track_features import Features, features, noise_std, sync_lift
from valve_twin.core.params import ValveParams
from valve_twin.errors import IntegrationError, ParameterError

RESIDUALS = ('mean', 'rms', 'freq', 'lift')
"""The residuals of a window, in the order of `WindowResult.r` and `.z`."""


@dataclasses.dataclass(frozen=True)
class TrackerConfig:
    """Settings of the tracker (SI).

    window_s [s]: window length; learn_s [s]: the learning period from the first sample;
    chatter_pa [Pa]: the RMS above which a window chatters; sync_samples: lift samples the
    start state is fitted to, sync_search: the first samples of a window searched for
    the start (`track_features.sync_lift`); cusum_k, cusum_h: the CUSUM's allowance and
    threshold (in z); clear_fraction: the alarm clears once every sum is below this share of h;
    z_clip: |z| is clipped to this; min_relative_spread, min_freq_spread [-]: floors of c
    and c_freq; drift_pa_s [Pa/s]: the expected size of the pressure sensor's drift
    rate, drift_change_s [s]: the time over which that rate may change by as much
    (`offset_filter`); offset_freeze: the offset is not updated while the mean's CUSUM
    is above this share of h; spread_factor: the learnt spreads are counted this many
    times (few windows learn them, and neighbouring windows' residuals correlate);
    max_lost: a window missing more than this share of its samples (against the
    smallest interval seen) is skipped as 'gaps'; rtol: the twin's
    integrator tolerance; rms_noise_factor: the RMS is
    compared only where one of the two exceeds this many noise stds; alarm_on: the
    residuals (of `RESIDUALS`) whose CUSUMs raise the alarm; settle_s [s]: the lift is
    not compared for this long after a window with a flow step (the heavy poppet's slow
    transient after a step the flow sensor smoothed differs from the twin's);
    lift_floor_m [m]: floor of the lift's quiet spread; step_m3_s2
    [m³/s²]: a window whose measured flow changes faster than this somewhere (a step:
    the flow sensor cannot show how sharp it was, the twin's transient differs) is
    skipped as 'transient' (the default, 9 L/min per ms, passes the
    profile's ramps and the flow noise).
    """

    window_s: float = 0.01
    learn_s: float = 0.2
    chatter_pa: float = 1e5
    sync_samples: int = 8
    sync_search: int = 60
    rms_noise_factor: float = 3.0
    step_m3_s2: float = 0.15
    settle_s: float = 0.04
    lift_floor_m: float = 1e-7
    alarm_on: tuple[str, ...] = RESIDUALS
    cusum_k: float = 0.5
    cusum_h: float = 8.0
    clear_fraction: float = 0.25
    z_clip: float = 4.0
    min_relative_spread: float = 0.03
    min_freq_spread: float = 0.02
    drift_pa_s: float = 1000.0
    drift_change_s: float = 10.0
    offset_freeze: float = 0.5
    spread_factor: float = 1.25
    max_lost: float = 0.05
    rtol: float = 1e-6

    def __post_init__(self) -> None:
        for name, unit in (('window_s', 's'), ('learn_s', 's'), ('chatter_pa', 'Pa'),
                           ('cusum_h', ''), ('z_clip', ''), ('min_relative_spread', ''),
                           ('min_freq_spread', ''), ('step_m3_s2', 'm^3/s^2'),
                           ('settle_s', 's'), ('lift_floor_m', 'm'), ('drift_pa_s', 'Pa/s'),
                           ('drift_change_s', 's'), ('rtol', '')):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ParameterError(f'tracker {name} = {value!r}{" " + unit if unit else ""}'
                                     ' must be positive and finite')
        if not (isinstance(self.cusum_k, (int, float)) and 0 <= self.cusum_k < self.cusum_h):
            raise ParameterError(f'tracker cusum_k = {self.cusum_k!r} must lie in [0, '
                                 f'cusum_h = {self.cusum_h})')
        if not 0 < self.clear_fraction < 1:
            raise ParameterError(f'tracker clear_fraction = {self.clear_fraction!r} must lie '
                                 'in (0, 1)')
        if not (isinstance(self.sync_samples, int) and self.sync_samples >= 2):
            raise ParameterError(f'tracker sync_samples = {self.sync_samples!r} must be an '
                                 'integer >= 2')


@dataclasses.dataclass(frozen=True)
class WindowResult:
    """One window: t0, t1 [s] (first and last sample), n samples; the measured and twin
    features (`track_features.Features`); status 'learning', 'compared', 'skipped'
    (regimes differ), 'transient' (a flow step inside), 'gaps' (samples lost) or
    'failed' (the twin's integration failed); r = (r_mean [Pa],
    r_rms [Pa], r_freq [-], r_lift [m]) and z (normalised; nan where not compared); cusum (the
    largest sum); bias [Pa] (the offset b at the window); alarm after it."""

    t0: float
    t1: float
    n: int
    measured: Features
    twin: Features | None
    status: str
    r: tuple[float, ...]
    z: tuple[float, ...]
    cusum: float
    bias: float
    alarm: bool


NAN4 = (math.nan,) * 4


class Tracker:
    """The twin run beside a valve, window by window (see the module docstring)."""

    def __init__(self, params: ValveParams, config: TrackerConfig | None = None) -> None:
        from valve_twin.core.model import ValveModel
        self.params = params
        self.config = config or TrackerConfig()
        self.model = ValveModel(params)
        self._buf: dict[str, list[np.ndarray]] = {'t': [], 'q': [], 'p': [], 'x': []}
        self._has_x: bool | None = None
        self._t_start: float | None = None
        self._state = np.zeros(3)             # the twin's state at the end of a window
        self._rate = 1.0                      # the last window's sample rate [Hz]
        self._noises: list[tuple[float, bool]] = []
        self.received = 0                     #: samples pushed
        self.compared = 0                     #: samples in compared windows
        self.skipped = 0                      #: samples in skipped or failed windows
        self.noise = math.nan                 #: the pressure sensor's noise std [Pa]
        self.spread: dict[str, float] = {}    #: s_mean, s_rms [Pa], c_mean, c_rms, c_freq
        self._learn: list[tuple] = []       # (t0, raw residuals, amplitudes, quiet)
        self.offset = OffsetFilter(self.config.drift_pa_s, self.config.drift_change_s)
        """The pressure sensor's offset b(t) and drift."""
        self._sums = np.zeros((len(RESIDUALS), 2))         # S+ and S- of each residual
        self.alarm = False                    #: the mismatch alarm now
        self.alarm_time: float | None = None  #: the end of the window that first raised it
        self.changes: list[tuple[float, bool]] = []   #: (t [s], alarm) at each change
        self._step_t = -math.inf              # the end of the last window with a flow step
        self._unsynced_t = -math.inf          # without a lift: the last skipped window's end
        self._resync = True                   # start the next window from the lift
        self._dt: float | None = None         # the smallest sample interval seen [s]

    @property
    def learning(self) -> bool:
        """Whether the tracker is still in its learning period."""
        return not self.spread

    def bias_at(self, t: float) -> float:
        """The estimated sensor offset [Pa] at t [s]."""
        return self.offset.at(t)

    def push(self, t, q, p, x=None) -> list[WindowResult]:
        """Feed samples (t [s] increasing, q [m³/s], p [Pa], x [m] or None), after those
        pushed before; returns the windows they completed."""
        t, q, p = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (t, q, p))
        if not (t.shape == q.shape == p.shape) or (x is not None and np.shape(x) != t.shape):
            raise ParameterError(f'tracker: t, q, p{", x" if x is not None else ""} must have '
                                 f'the same length, got {t.size}, {q.size}, {p.size}')
        if self._has_x is None:
            self._has_x = x is not None
        if (x is not None) != self._has_x:
            raise ParameterError('tracker: give the lift x in every block or in none')
        if t.size == 0:
            return []
        if self._buf['t'] and t[0] <= self._buf['t'][-1][-1]:
            raise ParameterError(f'tracker: t = {t[0]} s is not after the last sample, '
                                 f'{self._buf["t"][-1][-1]} s')
        if self._t_start is None:
            self._t_start = float(t[0])
        self.received += t.size
        for name, a in (('t', t), ('q', q), ('p', p), ('x', x)):
            if a is not None:
                self._buf[name].append(np.asarray(a, dtype=float))
        return self._drain()

    def _drain(self) -> list[WindowResult]:
        data = {k: np.concatenate(v) if v else None for k, v in self._buf.items()}
        t = data['t']
        done = []
        start = 0
        while True:
            end_t = t[start] + self.config.window_s
            stop = int(np.searchsorted(t, end_t - 1e-12, side='left'))
            if stop >= t.size:             # the window's end sample is not there yet
                break
            sl = slice(start, stop + 1)
            done.append(self._window({k: (v[sl] if v is not None else None)
                                      for k, v in data.items()}))
            start = stop
        for k, v in data.items():
            self._buf[k] = [v[start:]] if v is not None else []
        return done

    def _window(self, w: dict[str, np.ndarray | None]) -> WindowResult:
        """Run the twin over one window (its samples and the next window's first) and
        compare; the window's own samples are all but the last."""
        from valve_twin.core.flow_input import table_flow
        from valve_twin.integrate.session import simulate_rodas
        cfg, prm = self.config, self.params
        t, q, p = w['t'], w['q'], w['p']
        n = t.size - 1
        rate = (t.size - 1) / (t[-1] - t[0])
        step = float(np.min(np.diff(t)))
        self._dt = step if self._dt is None else min(self._dt, step)
        if rate * self._dt < 1.0 - cfg.max_lost:         # samples lost inside the window
            self.skipped += n
            self._resync = True
            feat = features(p[:-1], rate)
            return self._result(t, n, feat, None, 'gaps', NAN4, NAN4)
        self._rate = rate
        if self.learning:      # the noise: the median over the learning's quiet windows
            self._noises.append((noise_std(p), float(np.std(p)) <= cfg.chatter_pa))
            quiet = [v for v, ok in self._noises if ok] or [v for v, _ in self._noises]
            self.noise = float(np.median(quiet))
        j = 0
        chatters = features(p[:-1], rate, self.noise).rms > cfg.chatter_pa
        if w['x'] is not None and (chatters or self._resync):
            self._resync = chatters
            j, x0, v0 = sync_lift(t[:cfg.sync_search], w['x'][:cfg.sync_search],
                                  prm.lift_min, prm.lift_max, cfg.sync_samples)
        else:
            x0, v0 = (float(v) for v in self._state[:2])
        y0 = (x0, v0, max(float(p[j]) - self.bias_at(float(t[j])), 0.0))
        ts = t[j:]
        meas = features(p[j:-1], rate, self.noise)
        try:
            traj = simulate_rodas(self.model, table_flow(ts - ts[0], q[j:]),
                                  float(ts[-1] - ts[0]), y0=y0, rate_hz=rate, rtol=cfg.rtol)
        except IntegrationError:
            self.skipped += n
            self._state = np.array([x0, v0, y0[2]])
            return self._result(t, n, meas, None, 'failed', NAN4, NAN4)
        self._state = traj.y[-1].copy()
        p_twin = np.interp(ts[:-1], ts[0] + traj.t, traj.y[:, 2])
        twin = features(p_twin, rate)
        raw, amp = self._residuals(meas, twin, w['x'], j, ts, traj)
        same = _same_regime(meas.rms, twin.rms, cfg.chatter_pa)
        if w['x'] is None:         # a chattering twin not synchronised to the valve: skip
            same = same and max(meas.rms, twin.rms) <= cfg.chatter_pa
        if np.max(np.abs(np.diff(q) * rate)) > cfg.step_m3_s2:    # a flow step inside
            self._step_t = float(t[-1])
            self._resync = True
            self.skipped += n
            return self._result(t, n, meas, twin, 'transient', raw, NAN4)
        quiet = twin.rms <= cfg.chatter_pa
        if self.learning:
            if same and quiet:
                self.offset.update(float(t[0]), raw[0], 9.0 * self.noise ** 2 / (ts.size - 1))
            if same:
                self._learn.append((float(t[0]), raw, amp, quiet))
            self.compared += n if same else 0
            self.skipped += 0 if same else n
            if t[-1] - self._t_start >= cfg.learn_s:
                self._finish_learning()
            return self._result(t, n, meas, twin, 'learning', raw, NAN4)
        if not same or (w['x'] is None and t[0] - self._unsynced_t < cfg.settle_s):
            self._resync = True
            self.skipped += n
            if not same and w['x'] is None:
                self._unsynced_t = float(t[-1])
            return self._result(t, n, meas, twin, 'skipped', NAN4, NAN4)
        self.compared += n
        r = (raw[0] - self.bias_at(float(t[0])), *raw[1:])
        z = self._normalise(r, amp)
        self._cusum(z, float(t[-1]))
        if quiet and abs(z[0]) < cfg.z_clip and \
                self._sums[0].max() < cfg.offset_freeze * cfg.cusum_h:
            self.offset.update(float(t[0]), raw[0], self.spread['s_mean'] ** 2)
        return self._result(t, n, meas, twin, 'compared', r, z)

    def _residuals(self, meas: Features, twin: Features, x, j: int, ts, traj):
        """(raw residuals: mean [Pa] before the offset, rms [Pa], freq [-], lift [m]) and
        (pressure amplitude [Pa], lift amplitude [m]) of a window."""
        cfg = self.config
        loud = max(meas.rms, twin.rms) > cfg.rms_noise_factor * self.noise
        both = min(meas.rms, twin.rms) > cfg.chatter_pa
        r_lift, amp_x = math.nan, 0.0
        if x is not None and ts[0] - self._step_t >= cfg.settle_s:
            xm = x[j:-1]
            xt = np.interp(ts[:-1], ts[0] + traj.t, traj.y[:, 0])
            r_lift = float(xm.mean() - xt.mean())
            amp_x = float(max(xm.std(), xt.std()))
        raw = (meas.mean - twin.mean, meas.rms - twin.rms if loud else math.nan,
               (meas.dominant - twin.dominant) / twin.dominant if both else math.nan, r_lift)
        return raw, (max(meas.rms, twin.rms), amp_x)

    def _result(self, t, n, meas, twin, status, r, z) -> WindowResult:
        return WindowResult(t0=float(t[0]), t1=float(t[-2]), n=n, measured=meas, twin=twin,
                            status=status, r=tuple(float(v) for v in r),
                            z=tuple(float(v) for v in z), cusum=float(self._sums.max()),
                            bias=self.bias_at(float(t[0])), alarm=self.alarm)

    def _finish_learning(self) -> None:
        """The spreads from the learning windows: per residual, the robust spread of the
        quiet windows [SI] and that of the chattering ones relative to their amplitude."""
        cfg = self.config
        floor = self.noise / math.sqrt(max(cfg.window_s * self._rate, 1.0))
        quiet = [(t0, r, a) for t0, r, a, ok in self._learn if ok]
        loud = [(r, a) for _, r, a, ok in self._learn if not ok]
        s_mean = _robust_std([r[0] - self.bias_at(t0) for t0, r, _ in quiet])
        s_rms = _robust_std([r[1] for _, r, _ in quiet])
        s_lift = _robust_std([r[3] for _, r, _ in quiet])
        c = [_robust_std([r[i] / a[0] for r, a in loud]) for i in (0, 1)]
        c_freq = _robust_std([r[2] for r, _ in loud])
        c_lift = _robust_std([r[3] / a[1] for r, a in loud if a[1] > 0])
        f = cfg.spread_factor
        self.spread = {'s_mean': f * max(s_mean, floor), 's_rms': f * max(s_rms, floor),
                       's_lift': f * max(s_lift, cfg.lift_floor_m),
                       'c_mean': f * max(c[0], cfg.min_relative_spread),
                       'c_rms': f * max(c[1], cfg.min_relative_spread),
                       'c_freq': f * max(c_freq, cfg.min_freq_spread),
                       'c_lift': f * max(c_lift, cfg.min_relative_spread)}
        self._learn.clear()

    def _normalise(self, r, amp) -> tuple[float, ...]:
        """z of each residual: r / sqrt(s^2 + (c A)^2), clipped to +-z_clip."""
        s, clip = self.spread, self.config.z_clip
        z = (r[0] / math.hypot(s['s_mean'], s['c_mean'] * amp[0]),
             r[1] / math.hypot(s['s_rms'], s['c_rms'] * amp[0]),
             r[2] / s['c_freq'],
             r[3] / math.hypot(s['s_lift'], s['c_lift'] * amp[1]))
        return tuple(float(np.clip(v, -clip, clip)) if math.isfinite(v) else math.nan
                     for v in z)

    def _cusum(self, z, t_end: float) -> None:
        cfg = self.config
        for i, v in enumerate(z):
            if math.isfinite(v) and RESIDUALS[i] in cfg.alarm_on:
                self._sums[i, 0] = max(0.0, self._sums[i, 0] + v - cfg.cusum_k)
                self._sums[i, 1] = max(0.0, self._sums[i, 1] - v - cfg.cusum_k)
        top = float(self._sums.max())
        if not self.alarm and top > cfg.cusum_h:
            self.alarm = True
            self.alarm_time = t_end if self.alarm_time is None else self.alarm_time
            self.changes.append((t_end, True))
        elif self.alarm and top < cfg.clear_fraction * cfg.cusum_h:
            self.alarm = False
            self.changes.append((t_end, False))


def _same_regime(rms_m: float, rms_t: float, chatter_pa: float) -> bool:
    """Whether a window of the valve (RMS rms_m [Pa]) and of the twin (rms_t [Pa]) are in
    one regime: both quiet (RMS at most chatter_pa), or both chattering with RMSs within
    a factor of 2 (a twin whose transient decays while the valve chatters on is not)."""
    if rms_m <= chatter_pa and rms_t <= chatter_pa:
        return True
    return min(rms_m, rms_t) > chatter_pa and max(rms_m, rms_t) <= 2.0 * min(rms_m, rms_t)


def _robust_std(values) -> float:
    """1.4826 x the median of |values| (about zero, so a systematic part counts too):
    the std of zero-mean normal values, robust to outliers; 0 for no finite values."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(values)))


@dataclasses.dataclass(frozen=True)
class TrackResult:
    """The tracker over a whole recording: per window t0, t1 [s], status, r (n, 4) and
    z (n, 4) (`RESIDUALS`: mean [Pa], rms [Pa], freq [-], lift [m]; nan where not
    compared), cusum,
    bias [Pa], alarm (bool, after the window); the alarm time [s] (the end of the window
    that first raised it, None: no mismatch), the alarm's changes, the sample counts
    (received, compared, skipped), the learnt noise [Pa] and spreads, the windows."""

    t0: np.ndarray
    t1: np.ndarray
    status: np.ndarray
    r: np.ndarray
    z: np.ndarray
    cusum: np.ndarray
    bias: np.ndarray
    alarm: np.ndarray
    alarm_time: float | None
    changes: tuple[tuple[float, bool], ...]
    counts: dict[str, int]
    noise: float
    spread: dict[str, float]
    windows: tuple[WindowResult, ...]


def track_rig(rig, params: ValveParams, config: TrackerConfig | None = None,
              block_s: float = 0.05) -> TrackResult:
    """Track a whole `RigData` (t [s], q [m³/s], p [Pa], x [m] or None) against the twin
    of `params`, fed in blocks of block_s [s] as a live tracker would see it."""
    tracker = Tracker(params, config)
    windows: list[WindowResult] = []
    t = rig.t
    edges = np.searchsorted(t, np.arange(t[0], t[-1] + block_s, block_s))
    edges = np.unique(np.concatenate([edges, [t.size]]))
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        if b > a:
            windows += tracker.push(t[a:b], rig.q[a:b], rig.p[a:b],
                                    None if rig.x is None else rig.x[a:b])
    return TrackResult(
        t0=np.array([w.t0 for w in windows]), t1=np.array([w.t1 for w in windows]),
        status=np.array([w.status for w in windows]),
        r=np.array([w.r for w in windows]).reshape(-1, len(RESIDUALS)),
        z=np.array([w.z for w in windows]).reshape(-1, len(RESIDUALS)),
        cusum=np.array([w.cusum for w in windows]), bias=np.array([w.bias for w in windows]),
        alarm=np.array([w.alarm for w in windows], dtype=bool),
        alarm_time=tracker.alarm_time, changes=tuple(tracker.changes),
        counts={'received': tracker.received, 'compared': tracker.compared,
                'skipped': tracker.skipped},
        noise=tracker.noise, spread=dict(tracker.spread), windows=tuple(windows))
