"""The tracker (`valve_twin.calibrate.tracking`): quiet beside the valve it was
calibrated on, whatever the noise, the sensor's offset and drift; an alarm once the valve
changes mid-run. Each rig is the default profile twice (0.8 s, the change at 0.4 s, the
first 0.2 s the learning period), made once per module."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.calibrate.drift_rig import make_drift_rig, repeated_profile
from valve_twin.calibrate.offset_filter import OffsetFilter
from valve_twin.calibrate.synthetic_rig import HEAVY_POPPET
from valve_twin.calibrate.track_features import dominant_hz, features, noise_std
from valve_twin.calibrate.tracking import RESIDUALS, track_rig, Tracker, TrackerConfig
from valve_twin.core.params import ValveParams
from valve_twin.errors import ParameterError

TRUE = ValveParams().replace(mass=HEAVY_POPPET)
T_CHANGE, DURATION = 0.4, 0.8


def _rig(seed: int, **after):
    return make_drift_rig(TRUE, TRUE.replace(**after), T_CHANGE, repeated_profile(2),
                          DURATION, seed=seed).rig_data()


@pytest.fixture(scope='module')
def true_runs():
    return [track_rig(_rig(seed), TRUE) for seed in (0, 1, 2)]


def test_the_true_valve_raises_no_alarm_over_noise_seeds(true_runs):
    for res in true_runs:
        assert res.alarm_time is None, res.changes
        assert not res.alarm.any()
        compared = res.status == 'compared'
        assert compared.sum() >= 0.6 * res.status.size      # most windows are compared
        assert res.counts['received'] == res.counts['compared'] + res.counts['skipped'] + 1


def test_the_sensor_offset_and_drift_are_followed_not_alarmed(true_runs):
    """Default pressure sensor: 2 kPa offset, 1 kPa/s drift: the offset estimate follows
    them (within the transducer's lag and the noise), and they raise nothing."""
    for res in true_runs:
        late = res.t0 > 0.6
        expected = 2000.0 + 1000.0 * res.t0[late]
        assert np.all(np.abs(res.bias[late] - expected) < 800.0)
        assert 3000.0 < res.noise < 6000.0       # the stated 0.1 % of a 4.4 MPa range


def test_a_rising_compressibility_raises_the_alarm_after_the_change():
    res = track_rig(_rig(0, compressibility=TRUE.compressibility * 1.3), TRUE)
    assert res.alarm_time is not None
    assert T_CHANGE < res.alarm_time < T_CHANGE + 0.15
    assert res.alarm[res.t0 > res.alarm_time].all()


@pytest.mark.parametrize('change', [{'pretension': TRUE.pretension * 0.9},
                                    {'bleed_area': TRUE.bleed_area * 3.0}],
                         ids=['pretension-10%', 'bleed+200%'])
def test_a_weaker_spring_or_a_larger_bleed_raises_the_alarm(change):
    res = track_rig(_rig(0, **change), TRUE)
    assert res.alarm_time is not None and res.alarm_time > T_CHANGE


def test_the_residual_table_has_one_row_per_window(true_runs):
    res = true_runs[0]
    assert res.r.shape == res.z.shape == (res.t0.size, len(RESIDUALS))
    learning = res.status == 'learning'
    assert np.isnan(res.z[learning]).all()
    assert res.t1[learning].max() < TrackerConfig().learn_s + 0.011


def test_blocks_of_any_size_give_the_same_windows(true_runs):
    rig = _rig(0)
    small = track_rig(rig, TRUE, block_s=0.003)
    np.testing.assert_allclose(small.r, true_runs[0].r, rtol=1e-9, atol=1e-9)


def test_features_of_a_noisy_sine():
    rate, f = 20000.0, 743.0
    t = np.arange(400) / rate
    rng = np.random.default_rng(1)
    p = 5e5 + 1e5 * np.sin(2 * np.pi * f * t) + rng.normal(0, 1000.0, t.size)
    feat = features(p, rate, noise_std(p))
    assert abs(feat.mean - 5e5) < 2e3
    assert abs(feat.rms - 1e5 / np.sqrt(2)) < 2e3
    assert abs(dominant_hz(p, rate) - f) < 10.0
    assert abs(noise_std(rng.normal(0, 1000.0, 4000)) - 1000.0) < 60.0


def test_the_offset_filter_follows_a_ramp():
    filt = OffsetFilter(drift_pa_s=2000.0, drift_change_s=10.0)
    rng = np.random.default_rng(0)
    for t in np.arange(0, 2, 0.01):
        filt.update(t, 2000.0 + 1000.0 * t + rng.normal(0, 300.0), 300.0 ** 2)
    assert abs(filt.at(2.0) - 4000.0) < 150.0
    assert abs(filt.drift - 1000.0) < 200.0


def test_bad_input_is_refused():
    with pytest.raises(ParameterError, match='window_s = -1 s'):
        TrackerConfig(window_s=-1)
    tracker = Tracker(TRUE)
    with pytest.raises(ParameterError, match='same length'):
        tracker.push([0.0, 1e-4], [0.0], [0.0, 0.0])
    tracker.push([0.0, 1e-4], [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ParameterError, match='not after the last sample'):
        tracker.push([1e-4], [0.0], [0.0])


def test_without_the_lift_only_quiet_windows_are_compared_and_nothing_is_raised():
    for seed in (0, 2):
        rig = make_drift_rig(TRUE, TRUE, T_CHANGE, repeated_profile(2), DURATION,
                             sensors={'x': None}, seed=seed).rig_data()
        res = track_rig(rig, TRUE)
        assert res.alarm_time is None
        compared = res.status == 'compared'
        assert compared.sum() > 20
        assert np.all([w.measured.rms <= TrackerConfig().chatter_pa
                       for w, c in zip(res.windows, compared, strict=True) if c])
        assert np.isnan(res.r[:, RESIDUALS.index('lift')]).all()


def test_windows_that_lost_samples_are_skipped_not_compared():
    rig = _rig(0)
    keep = np.ones(rig.n, dtype=bool)
    keep[6000:8000:3] = False                           # a third lost over 0.3-0.4 s
    lossy = track_rig(type(rig)(t=rig.t[keep], q=rig.q[keep], p=rig.p[keep],
                                x=rig.x[keep]), TRUE)
    gaps = lossy.status == 'gaps'
    assert gaps.any() and np.all((lossy.t0[gaps] > 0.29) & (lossy.t0[gaps] < 0.4))
    assert lossy.alarm_time is None
