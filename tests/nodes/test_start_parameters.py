"""Parameters a node reads once, at start, are read-only: a later set is refused, never
reported as done while it changes nothing; the ones it follows live stay settable."""

from __future__ import annotations

from rclpy.parameter import Parameter

from conftest import REPO
from valve_twin.io.log_config import RecordConfig
from valve_twin.core.params import field_names
from valve_twin.nodes.record_node import RecordNode
from valve_twin.nodes.replay_node import READ_AT_START, ReplayNode

SAMPLE = REPO / 'recordings' / 'sample_chatter.mcap'


def test_the_recorders_parameters_are_refused_while_it_records(context, tmp_path):
    path = tmp_path / 'r.mcap'
    node = RecordNode(context=context, parameter_overrides=[Parameter('path', value=str(path))])
    try:
        for name, value in (('path', str(tmp_path / 'other.mcap')), ('chunk_size', 4096.0),
                            ('compression', 'none')):
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful, name
            assert node.get_parameter(name).value != value, name
        assert node.config_params.current.path == str(path)
        assert node.describe_parameter('chunk_size').read_only
        assert all(node.describe_parameter(n).read_only for n in field_names(RecordConfig))
    finally:
        node.destroy_node()


def test_the_replay_follows_rate_and_loop_live_and_refuses_a_new_file(context):
    node = ReplayNode(context=context, parameter_overrides=[
        Parameter('path', value=str(SAMPLE)), Parameter('wait_subscribers', value=0.0)])
    try:
        assert node.set_parameters([Parameter('rate', value=2.0)])[0].successful
        assert node.config_params.current.rate == 2.0
        assert node.set_parameters([Parameter('loop', value='true')])[0].successful
        result = node.set_parameters([Parameter('path', value='/tmp/other.mcap')])[0]
        assert not result.successful and node.config_params.current.path == str(SAMPLE)
        for name in READ_AT_START:
            assert node.describe_parameter(name).read_only, name
        assert not node.describe_parameter('rate').read_only
    finally:
        node.destroy_node()


def test_the_sim_refuses_what_it_reads_at_start_and_applies_the_rest_live(context):
    from valve_twin.core.run_config import SimConfig
    from valve_twin.nodes.sim_node import READ_AT_START, SimNode
    node = SimNode(context=context)
    try:
        for name in READ_AT_START:
            assert node.describe_parameter(name).read_only, name
            value = getattr(SimConfig(), name) + 1.0
            assert not node.set_parameters([Parameter(name, value=value)])[0].successful
        live = set(field_names(SimConfig)) - READ_AT_START
        assert not any(node.describe_parameter(n).read_only for n in live)
        assert node.set_parameters([Parameter('diagnostics_rate', value=4.0)])[0].successful
        assert node._diag_timer.timer_period_ns == 250_000_000      # applied, not stored
    finally:
        node.destroy_node()
