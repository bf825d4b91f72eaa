"""Settings of the chatter detector (the monitor node's parameters), SI units.

Pure module. Declared once here, with units, bounds and meaning; the monitor node
declares them as ROS parameters from this dataclass. Times are sim time. The reasoning
behind the defaults is in docs/indicators.md.
"""

from __future__ import annotations

import dataclasses

from valve_twin.core.params import CheckedFields, param_field

CHOICE = 'choice: docs/indicators.md'


@dataclasses.dataclass(frozen=True)
class MonitorConfig(CheckedFields):
    """Windows, thresholds, hysteresis and debounce of the chatter alarm."""

    window: float = param_field(
        0.02, 's', 'T_w', CHOICE, 'analysis window (>= 8 cycles of the slowest band, 400 Hz)',
        min=0.002, max=1.0)
    hop: float = param_field(
        0.005, 's', 'T_hop', CHOICE, 'time between window evaluations', min=0.001, max=1.0)
    highpass_hz: float = param_field(
        300.0, 'Hz', 'f_hp', CHOICE, 'the lift is high-passed at this frequency before '
        'the amplitude and spectrum tests: a valve following a dyno profile (< ~50 Hz), and '
        'the 150-180 Hz ringing of the baseline valve each time it cracks open, are not '
        "chatter; the paper's chatter lies at 400 Hz and above",
        min=1.0, max=5000.0)
    amplitude_on: float = param_field(
        0.01, '', 'A_on', CHOICE, 'peak-to-peak lift, fraction of the stroke, that counts '
        'as oscillation', min=0.0, max=1.0, min_open=True)
    amplitude_off: float = param_field(
        0.005, '', 'A_off', CHOICE, 'peak-to-peak lift below which an alarm clears '
        '(hysteresis, <= amplitude_on)', min=0.0, max=1.0)
    sustain_ratio: float = param_field(
        0.8, '', 'g_min', CHOICE, 'oscillation counts as sustained when the second half of '
        "the window keeps this share of the first half's peak-to-peak", min=0.0, max=1.0)
    impact_rate_on: float = param_field(
        50.0, '1/s', 'r_on', CHOICE, 'impacts per second at the stops that make an '
        'oscillation chatter', min=0.0, max=1e6)
    peak_fraction_on: float = param_field(
        0.5, '', 'c_on', CHOICE, 'spectral concentration (power share of the dominant '
        'peak) that makes an oscillation without impacts chatter', min=0.0, max=1.0)
    contact_band: float = param_field(
        0.002, '', 'delta_in', CHOICE, 'within this fraction of the stroke from a stop the '
        'poppet is in contact (an impact starts)', min=0.0, max=0.5, min_open=True)
    release_band: float = param_field(
        0.005, '', 'delta_out', CHOICE, 'beyond this fraction of the stroke from the stop '
        'the next contact counts as a new impact (>= contact_band)', min=0.0, max=0.5,
        min_open=True)
    set_windows: int = param_field(
        3, '', 'N_set', CHOICE, 'consecutive chattering windows that raise the alarm',
        min=1, max=1000)
    clear_windows: int = param_field(
        5, '', 'N_clear', CHOICE, 'consecutive quiet windows that clear the alarm',
        min=1, max=1000)
    spectrum_window: float = param_field(
        0.1, 's', 'T_spec', CHOICE, 'length of the spectrum of x (frequency resolution '
        '~2 / T_spec)', min=0.005, max=10.0)
    ftle_interval: float = param_field(
        0.5, 's', 'T_ftle', CHOICE, 'time between finite-time exponent estimates while '
        'the alarm is up, once the label is decided', min=0.001, max=100.0)
    ftle_cycles: float = param_field(
        8.0, '', 'N_cyc', CHOICE, 'length of a finite-time exponent window, in dominant '
        'periods (>= 3, docs/indicators.md); the deviation vector is first aligned over '
        'as long again', min=1.0, max=1000.0)
    ftle_max_window: float = param_field(
        0.005, 's', 'T_max', CHOICE, 'longest finite-time exponent window (bounds the '
        'CPU time of an estimate for slow chatter)', min=0.0005, max=10.0)
    ftle_budget: float = param_field(
        0.3, '', 'b_ftle', CHOICE, 'share of one core the live monitor may spend on '
        'finite-time exponent estimates on average (a window offered while an estimate '
        'runs or within budget rest is skipped, and counted)', min=0.0, max=1.0,
        min_open=True)
    ftle_rtol: float = param_field(
        1e-8, '', 'rtol_ftle', CHOICE, 'relative tolerance of the deviation-vector '
        'integration (through impacts it needs ~100x tighter than the state)',
        min=1e-12, max=1e-4)
    chaos_per_cycle: float = param_field(
        0.3, '', 'lambda T', CHOICE, 'finite-time lambda_1 per dominant period above '
        'which the motion counts as chaotic', min=0.0, max=100.0, min_open=True)
    chaos_windows: int = param_field(
        2, '', 'N_chaos', CHOICE, 'consecutive chaotic exponent windows that label the '
        'chatter chaotic', min=1, max=1000)
    forecast_horizon: float = param_field(
        0.1, 's', 'T_f', CHOICE, 'predictive warning: how far ahead (sim time) the twin is '
        "run from the latest state over the dyno's announced flow; 0 = no forecast",
        min=0.0, max=2.0)
    forecast_period: float = param_field(
        0.02, 's', 'T_fp', CHOICE, 'time between two forecasts', min=0.001, max=10.0)
    forecast_persist: float = param_field(
        0.01, 's', 'T_fs', CHOICE, 'a forecast warns when its oscillation (amplitude_on, '
        'sustain_ratio) lasts this long to the end of the forecast', min=0.001, max=1.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.amplitude_off > self.amplitude_on:
            raise ValueError(f'amplitude_off = {self.amplitude_off} must not exceed '
                             f'amplitude_on = {self.amplitude_on}')
        if self.release_band < self.contact_band:
            raise ValueError(f'release_band = {self.release_band} must be >= '
                             f'contact_band = {self.contact_band}')
        if self.spectrum_window < self.window:
            raise ValueError(f'spectrum_window = {self.spectrum_window} s must be >= '
                             f'window = {self.window} s')
        if self.forecast_horizon and self.forecast_persist > self.forecast_horizon:
            raise ValueError(f'forecast_persist = {self.forecast_persist} s must not exceed '
                             f'forecast_horizon = {self.forecast_horizon} s')
        if self.hop > self.window:
            raise ValueError(f'hop = {self.hop} s must not exceed window = {self.window} s')
