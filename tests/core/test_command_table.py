"""Time-stamped flow commands: merging look-ahead blocks, the flow they make, starvation."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.core.command_table import CommandTable
from valve_twin.core.flow_input import flow_at


def _block(t0, t1, f=lambda t: 1e-3 * t):
    t = np.arange(round(t0 * 1000), round(t1 * 1000) + 1) / 1000
    return np.column_stack([t, f(t)])


def test_the_flow_is_linear_between_samples_and_held_beyond():
    table = CommandTable()
    table.merge(_block(0.0, 0.1), t_keep=0.0)
    spec = table.spec()
    assert abs(flow_at(0.0505, spec) - 5.05e-5) < 1e-15
    assert flow_at(0.5, spec) == 1e-4                        # held at the last sample


def test_a_newer_block_replaces_the_table_from_its_first_time_on():
    table = CommandTable()
    table.merge(_block(0.0, 0.1), t_keep=0.0)
    table.merge(_block(0.05, 0.15, lambda t: 0 * t + 7e-4), t_keep=0.06)
    spec = table.spec()
    assert abs(flow_at(0.0595, spec) - 7e-4) < 1e-15         # the newer profile
    assert table.t[0] == 0.06                                 # from the sample at t_keep
    assert table.t[-1] == 0.15 and table.blocks == 2


def test_bad_blocks_are_refused_with_the_value():
    table = CommandTable()
    bad = _block(0.0, 0.01)
    bad[3, 1] = np.nan
    assert 'nan m^3/s at t = 0.003 s' in table.check(bad, 0.0)
    assert 'increasing' in table.check(bad[::-1].copy(), 0.0)
    assert 'shape' in table.check(np.zeros((3, 3)), 0.0)
    assert 'sim time' in table.check(_block(1000.0, 1000.01), 0.0)
    assert table.check(_block(0.0, 0.01), 0.0) is None


def test_starvation_counts_the_time_beyond_the_last_sample_once():
    table = CommandTable()
    assert table.note_advance(0.0, 1.0) == 0.0               # no commands: nothing to miss
    table.merge(_block(0.0, 0.1), t_keep=0.0)
    assert table.note_advance(0.0, 0.08) == 0.0
    assert abs(table.note_advance(0.08, 0.14) - 0.04) < 1e-12
    assert abs(table.note_advance(0.14, 0.2) - 0.06) < 1e-12
    assert abs(table.starved_s - 0.1) < 1e-12


def test_the_look_ahead_limit_is_sixty_seconds_past_the_sim_time():
    table = CommandTable()
    assert table.check(np.array([[70.0, 0.0], [71.0, 0.0]]), 10.0) is None      # 60 s ahead
    message = table.check(np.array([[70.001, 0.0], [71.0, 0.0]]), 10.0)
    assert message == ('flow command block at t = 70.001 s lies more than 60 s ahead of '
                       'the sim (t = 10 s): is its sender on sim time?')


def test_block_shape_and_time_messages():
    table = CommandTable()
    assert table.check(np.zeros((0, 2)), 0.0) == \
        'flow command block of shape (0, 2) is not (n, 2) rows of t, q'
    assert table.check(np.zeros(2), 0.0) == \
        'flow command block of shape (2,) is not (n, 2) rows of t, q'
    assert table.check(np.array([[0.0, 1.0], [0.0, 1.0]]), 0.0) == \
        'flow command block times [s] are not finite and increasing'
    assert table.check(np.array([[0.0, 1.0], [np.inf, 1.0]]), 0.0) == \
        'flow command block times [s] are not finite and increasing'
    assert table.check(np.array([[0.0, 1.0], [0.5, np.inf]]), 0.0) == \
        'flow command inf m^3/s at t = 0.5 s is not finite'
    assert table.check(np.array([[0.25, 1.0]]), 0.0) is None        # one sample is a block


def test_an_empty_table_is_inactive_and_ends_at_minus_infinity():
    table = CommandTable()
    assert not table.active and table.end == -np.inf
    table.merge(_block(0.0, 0.01), t_keep=0.0)
    assert table.active and table.end == 0.01
    table.clear()
    assert not table.active and table.t.size == table.q.size == 0


def test_merge_keeps_one_sample_before_t_keep():
    table = CommandTable()
    table.merge(_block(0.0, 0.01), t_keep=0.0045)
    assert table.t[0] == 0.004 and table.t.size == 7                  # 0.004 .. 0.010
    table.merge(_block(0.02, 0.03), t_keep=0.0)                         # a later block
    assert table.t[0] == 0.004 and table.t[-1] == 0.03
    table.merge(_block(0.02, 0.03), t_keep=0.025)                       # exactly at a sample
    assert table.t[0] == 0.025 and table.blocks == 3
    before = CommandTable()
    before.merge(_block(0.1, 0.2), t_keep=0.0)                          # t_keep before all
    assert before.t[0] == 0.1


def test_starvation_starts_at_the_last_sample_even_mid_step():
    table = CommandTable()
    table.merge(_block(0.0, 0.1), t_keep=0.0)
    assert table.note_advance(0.05, 0.25) == pytest.approx(0.15, abs=1e-12)
    assert table.note_advance(0.2, 0.25) == 0.0                        # counted already
    assert table.note_advance(0.3, 0.2) == 0.0                         # never negative
    assert table.starved_s == pytest.approx(0.15, abs=1e-12)
    later = CommandTable()
    later.merge(_block(0.0, 0.1), t_keep=0.0)
    assert later.note_advance(0.5, 0.6) == pytest.approx(0.1, abs=1e-12)   # from t_from


def test_a_block_replaces_the_sample_at_its_first_time_and_keeps_those_before():
    table = CommandTable()
    table.merge(_block(0.0, 0.01), t_keep=0.0)                  # q = 1e-3 t
    table.merge(_block(0.005, 0.015, lambda t: 0 * t + 7.0), t_keep=0.0)
    assert np.all(np.diff(table.t) > 0) and table.t.size == 16     # 0 .. 0.015, once each
    np.testing.assert_array_equal(table.q[:5], 1e-3 * np.arange(5) / 1000)
    assert table.q[5] == 7.0                                     # the newer sample at 0.005
