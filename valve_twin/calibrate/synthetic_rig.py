"""Synthetic rig recordings: the valve simulated with chosen true parameters, measured by
model sensors (pure: numpy, scipy; the integrator is the project's `simulate_rodas`).

The valve runs from rest under a flow profile on a fine grid (`sim_rate_hz`, a common
multiple of every sensor's rate, at least `MIN_SIM_RATE_HZ`). Each sensor (`Sensor`)
then measures its signal (flow q [m³/s], pressure p [Pa], lift x [m]):

    filtered = H(s) applied to the clean signal on the fine grid
               H = 1 / (s/w + 1)                      order 1, w = 2 pi bandwidth_hz
               H = w^2 / (s^2 + 2 zeta w s + w^2)     order 2 (zeta = damping)
    measured(t_k) = filtered(t_k) + offset + drift t_k + noise_k,   t_k = k / rate_hz
    noise_k ~ N(0, sigma^2),  sigma = noise * (max - min of the clean signal over the run)

The filter is discretised exactly for an input linear between fine samples (first-order
hold); its low-frequency delay is 1/w (order 1) or 2 zeta / w (order 2). The noise comes
from one seeded generator (numpy's default, PCG64), so a seed gives the same rig.
"""

from __future__ import annotations

import dataclasses
import json
import math
from typing import Any

import numpy as np

from valve_twin.calibrate.rig_data import align, LPM, RigData
from valve_twin.core.flow_input import table_flow
from valve_twin.core.params import describe, ValveParams
from valve_twin.errors import ParameterError

MIN_SIM_RATE_HZ = 200_000.0
"""[Hz] the fine grid the valve is simulated on is at least this fast."""
MAX_SIM_RATE_HZ = 5_000_000.0
HEAVY_POPPET = 0.0205
"""[kg] the paper's heavy poppet (Tab. 1): it chatters after a step to 100 L/min."""

DEFAULT_PROFILE_LPM = (
    (0.000, 0.0), (0.010, 0.0), (0.010001, 100.0),   # rest, then a step to 100 L/min:
    (0.080, 100.0),                                  # the heavy poppet chatters
    (0.140, 5.0), (0.200, 5.0),                      # ramp down to 5 L/min, hold
    (0.200001, 20.0), (0.260, 20.0),                 # step to 20 L/min, hold
    (0.320, 300.0), (0.340, 300.0),                  # ramp up to 300 L/min, hold
    (0.340001, 2.0), (0.400, 2.0))                   # step down to 2 L/min, hold
"""(t [s], Q [L/min]) of the default profile, linear between points (steps rise in 1 µs)."""
DEFAULT_DURATION = 0.4      #: [s]


def default_profile() -> np.ndarray:
    """Flow spec [m³/s] of the default rig profile: steps, ramps and, with the heavy
    poppet, a chattering segment after the step to 100 L/min (from 10 ms to about 95 ms)."""
    t, q = zip(*DEFAULT_PROFILE_LPM, strict=True)
    return table_flow(t, np.asarray(q) * LPM)


@dataclasses.dataclass(frozen=True)
class Sensor:
    """A measuring chain: sample rate [Hz], filter, noise, offset and drift.

    rate_hz: sample rate [Hz]; bandwidth_hz: the filter's corner (order 1) or natural
    frequency (order 2, the -3 dB point at damping 1/sqrt 2) [Hz], None for no filter;
    order: 1 or 2; damping: zeta of order 2 [-]; noise: Gaussian noise std as a fraction
    of the clean signal's range over the run [-]; offset [SI unit of the signal];
    drift [SI unit per s], from t = 0.
    """

    rate_hz: float
    bandwidth_hz: float | None = None
    order: int = 1
    damping: float = 1.0 / math.sqrt(2.0)
    noise: float = 0.0
    offset: float = 0.0
    drift: float = 0.0

    def __post_init__(self) -> None:
        def positive(name: str, value: float, unit: str) -> None:
            if isinstance(value, bool) or not isinstance(value, (int, float)) or \
                    not (math.isfinite(value) and value > 0):
                raise ParameterError(f'sensor {name} = {value!r} {unit} must be positive '
                                     'and finite')
        positive('rate_hz', self.rate_hz, 'Hz')
        if self.bandwidth_hz is not None:
            positive('bandwidth_hz', self.bandwidth_hz, 'Hz')
        if self.order not in (1, 2):
            raise ParameterError(f'sensor order = {self.order!r} must be 1 or 2')
        positive('damping', self.damping, '')
        for name in ('noise', 'offset', 'drift'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ParameterError(f'sensor {name} = {value!r} must be a finite number')
        if self.noise < 0:
            raise ParameterError(f'sensor noise = {self.noise} (fraction of the range) must '
                                 'be >= 0')

    @property
    def delay_s(self) -> float:
        """Low-frequency delay of the filter [s] (its group delay at 0 Hz)."""
        if self.bandwidth_hz is None:
            return 0.0
        w = 2.0 * math.pi * self.bandwidth_hz
        return 1.0 / w if self.order == 1 else 2.0 * self.damping / w

    def coefficients(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(b, a) of the filter discretised at step dt [s] with a first-order hold."""
        from scipy.signal import cont2discrete
        w = 2.0 * math.pi * self.bandwidth_hz
        if self.order == 1:
            num, den = [1.0], [1.0 / w, 1.0]
        else:
            num, den = [w * w], [1.0, 2.0 * self.damping * w, w * w]
        b, a, _ = cont2discrete((num, den), dt, method='foh')
        b = np.ravel(b)
        return b / a[0], np.asarray(a) / a[0]

    def filter(self, dt: float, clean: np.ndarray) -> np.ndarray:
        """The clean signal on a grid of step dt [s] through the filter, from its steady
        state at the first value."""
        if self.bandwidth_hz is None:
            return clean.copy()
        from scipy.signal import lfilter, lfilter_zi
        b, a = self.coefficients(dt)
        out, _ = lfilter(b, a, clean, zi=lfilter_zi(b, a) * clean[0])
        return out

    def measure(self, dt: float, clean: np.ndarray, rng: np.random.Generator
                ) -> dict[str, Any]:
        """Measure a clean signal given on the fine grid k dt [s] (from t = 0).

        Returns t [s] (the sample times), measured, clean and filtered (at the sample
        times, without offset, drift and noise) and sigma (the noise std, SI).
        """
        every = _ratio(1.0 / dt, self.rate_hz)
        idx = np.arange(0, clean.size, every)
        t = idx * dt
        filtered = self.filter(dt, clean)[idx]
        span = float(np.max(clean) - np.min(clean))
        sigma = self.noise * span
        measured = filtered + self.offset + self.drift * t + rng.normal(0.0, 1.0, idx.size) \
            * sigma
        return {'t': t, 'measured': measured, 'clean': clean[idx], 'filtered': filtered,
                'sigma': sigma}


def default_sensors() -> dict[str, Sensor | None]:
    """The default measuring chains: pressure at 20 kHz through a 5 kHz first-order
    transducer filter, 0.1 % noise, 2 kPa offset, 1 kPa/s drift; the dyno's flow at
    1 kHz, 0.2 % noise; the lift at 20 kHz through 10 kHz, 0.2 % noise."""
    return {'p': Sensor(20_000.0, 5_000.0, noise=1e-3, offset=2_000.0, drift=1_000.0),
            'q': Sensor(1_000.0, noise=2e-3),
            'x': Sensor(20_000.0, 10_000.0, noise=2e-3)}


def _ratio(fine_hz: float, rate_hz: float) -> int:
    k = fine_hz / rate_hz
    if abs(k - round(k)) > 1e-9 * k or round(k) < 1:
        raise ParameterError(f'sensor rate_hz = {rate_hz:g} Hz must divide the simulation '
                             f'rate {fine_hz:g} Hz')
    return int(round(k))


def sim_rate_for(rates: list[float]) -> float:
    """The fine simulation rate [Hz]: the least common multiple of the (whole-Hz) sensor
    rates, times the smallest whole number that makes it at least MIN_SIM_RATE_HZ."""
    whole = []
    for rate in rates:
        if abs(rate - round(rate)) > 1e-9 * rate:
            raise ParameterError(f'sensor rate_hz = {rate} Hz must be a whole number of Hz')
        whole.append(int(round(rate)))
    base = math.lcm(*whole)
    fine = base * max(1, math.ceil(MIN_SIM_RATE_HZ / base))
    if fine > MAX_SIM_RATE_HZ:
        raise ParameterError(f'the sensor rates {", ".join(f"{r:g}" for r in rates)} Hz '
                             f'need a {fine:g} Hz simulation (above {MAX_SIM_RATE_HZ:g} Hz)')
    return float(fine)


@dataclasses.dataclass(frozen=True)
class SyntheticRig:
    """A synthetic rig recording and its truth.

    `signals[name]` = (t [s], measured [SI]) per measured quantity (q, p, x);
    `clean[name]` and `filtered[name]` the true signal and the filter's output at the same
    times (no offset, drift, noise); `sigma[name]` the noise std [SI]; `params` the true
    ValveParams, `flow_spec` the flow input [m³/s], `sensors`, `seed`, `duration` [s],
    `sim_rate_hz` [Hz] of the simulation grid.
    """

    params: ValveParams
    flow_spec: np.ndarray
    sensors: dict[str, Sensor]
    seed: int
    duration: float
    sim_rate_hz: float
    signals: dict[str, tuple[np.ndarray, np.ndarray]]
    clean: dict[str, np.ndarray]
    filtered: dict[str, np.ndarray]
    sigma: dict[str, float]

    def rig_data(self) -> RigData:
        """The measured signals as `read_rig` returns them: on the pressure's times, the
        others linearly interpolated."""
        t, values, notes = align(self.signals, 'synthetic rig')
        return RigData(t=t, q=values['q'], p=values['p'], x=values.get('x'),
                       rates={n: s.rate_hz for n, s in self.sensors.items()},
                       source='synthetic rig', notes=tuple(notes), meta=self.metadata(),
                       series=dict(self.signals))

    def metadata(self) -> dict[str, str]:
        """What made the rig, as strings (JSON values): true_params (every ValveParams
        field [SI]), flow_spec [m³/s], sensors, sigma [SI], seed, duration_s, sim_rate_hz."""
        values = {k: v['value'] for k, v in describe(self.params).items()}
        return {
            'true_params': json.dumps(values),
            'flow_spec': json.dumps([float(v) for v in self.flow_spec]),
            'sensors': json.dumps({n: dataclasses.asdict(s) for n, s in self.sensors.items()}),
            'sigma': json.dumps(self.sigma),
            'seed': str(self.seed), 'duration_s': repr(self.duration),
            'sim_rate_hz': repr(self.sim_rate_hz),
        }


def make_rig(params: ValveParams | None = None, flow_spec: np.ndarray | None = None,
             duration: float | None = None, sensors: dict[str, Sensor | None] | None = None,
             seed: int = 0, rtol: float = 1e-6) -> SyntheticRig:
    """Simulate the valve from rest and measure it.

    params: the true parameters (default: the paper's valve with the heavy poppet,
    mass = 0.0205 kg); flow_spec: the flow input [m³/s] (a `core.flow_input` spec, e.g.
    from `core.profiles.build_profile`; default `default_profile()`); duration [s]
    (default 0.4 s with the default profile, else required); sensors: {q, p, x: Sensor or
    None} overriding `default_sensors()` (x = None: no lift); seed of the noise; rtol of
    the integrator.
    """
    from valve_twin.core.model import ValveModel
    from valve_twin.integrate.session import simulate_rodas
    params = ValveParams().replace(mass=HEAVY_POPPET) if params is None else params
    if flow_spec is None:
        flow_spec = default_profile()
        duration = DEFAULT_DURATION if duration is None else duration
    if duration is None:
        raise ParameterError('make_rig: give the duration [s] of a profile of your own')
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ParameterError(f'duration = {duration!r} s must be positive and finite')
    chosen = {**default_sensors(), **(sensors or {})}
    for name in ('q', 'p'):
        if chosen.get(name) is None:
            raise ParameterError(f'sensors: {name} cannot be None (the rig measures q and p)')
    unknown = sorted(set(chosen) - {'q', 'p', 'x'})
    if unknown:
        raise ParameterError(f'sensors: unknown signal(s) {", ".join(unknown)}; known: q, p, x')
    active = {n: s for n, s in chosen.items() if s is not None}
    fine = sim_rate_for([s.rate_hz for s in active.values()])
    traj = simulate_rodas(ValveModel(params), np.asarray(flow_spec, dtype=float), duration,
                          rate_hz=fine, rtol=rtol)
    truth = {'q': traj.q, 'p': traj.y[:, 2], 'x': traj.y[:, 0]}
    rng = np.random.default_rng(seed)
    signals, clean, filtered, sigma = {}, {}, {}, {}
    for name in ('q', 'p', 'x'):                     # fixed order: the same noise per seed
        if name not in active:
            continue
        m = active[name].measure(1.0 / fine, truth[name], rng)
        signals[name] = (m['t'], m['measured'])
        clean[name], filtered[name], sigma[name] = m['clean'], m['filtered'], m['sigma']
    return SyntheticRig(params=params, flow_spec=np.asarray(flow_spec, dtype=float),
                        sensors=active, seed=seed, duration=float(duration),
                        sim_rate_hz=fine, signals=signals, clean=clean, filtered=filtered,
                        sigma=sigma)
