"""The damping threshold for a heavy poppet, on a tiny grid."""

from __future__ import annotations

from valve_twin.studies.damping_heavy import damping_case, thresholds


def test_a_heavy_poppet_chatters_at_low_damping_and_not_at_high():
    low = damping_case(0.0205, 10.0, 500.0, duration=0.05)
    high = damping_case(0.0205, 400.0, 500.0, duration=0.05)
    assert low['class'] == 'unstable' and low['rebounds'] > 20
    assert 5000 < low['dominant_hz'] < 8000          # the full-stroke cycle, ~6.6 kHz
    assert high['class'] == 'stable' and high['rebounds'] < 3
    assert high['t_first_stop'] > low['t_first_stop']    # damping delays the opening


def test_thresholds_read_the_grid():
    rows = [{'mass': 1.0, 'q_lpm': 5.0, 'damping': c, 'class': k}
            for c, k in ((1, 'unstable'), (10, 'unstable'), (50, 'transient_chatter'),
                         (100, 'stable'), (200, 'transient_chatter'), (400, 'stable'))]
    (t,) = thresholds(rows)
    assert t['max_c_sustained'] == 10 and t['max_c_any_chatter'] == 200
    assert t['stable_from_c'] == 400
