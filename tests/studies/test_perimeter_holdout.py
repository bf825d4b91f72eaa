"""The perimeter fitted on part of the paper's data: the items, the fit, one split."""

from __future__ import annotations

from valve_twin.studies.perimeter_holdout import (errors, evaluate_splits, fit,
                                                  table2_linear)


def test_the_default_perimeter_gets_every_tab2_item_right_and_the_literal_one_does_not():
    default = table2_linear(0.2258, 'constant')
    assert len(default) == 16
    assert errors(default, ('class', 'freq'), lambda c: True) == (0, 16 + 8)   # 8 frequencies
    literal = table2_linear(0.0301, 'constant')
    wrong, _ = errors(literal, ('class',), lambda c: True)
    assert wrong == 4                                 # 30/50, 60/50, 60/100, 90/100
    assert errors(literal, ('freq',), lambda c: True)[0] >= 4


def test_fit_takes_the_best_points_and_the_one_nearest_their_median():
    score = {0.1: 3, 0.2: 0, 0.25: 0, 0.3: 0, 0.4: 1}
    chosen, est = fit([(s, 'constant') for s in score], lambda s, law: score[s])
    assert [s for s, _ in chosen] == [0.2, 0.25, 0.3] and est == (0.25, 'constant')


def test_a_split_reports_in_sample_and_held_out_errors_apart():
    scan = {(s, law): table2_linear(s, law) for s in (0.15, 0.2258) for law in
            ('constant', 'tanh')}
    rows = evaluate_splits(scan)
    first = [r for r in rows if r['split'].startswith('in-sample') and
             r['laws_free'] == ['constant']][0]
    assert first['estimate_s'] == 0.2258 and first['train_errors'] == 0
    assert first['test_errors'] == 0
    for r in rows:
        assert r['test_errors_best'] <= r['test_errors'] <= r['test_errors_worst']
        assert r['fitted_s_min'] <= r['estimate_s'] <= r['fitted_s_max']
