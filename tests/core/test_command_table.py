"""Time-stamped flow commands: merging look-ahead blocks, the flow they make, starvation."""

from __future__ import annotations

import numpy as np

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
