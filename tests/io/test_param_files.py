"""Parameter override files (the ROS params-file layout) and telemetry gap bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.errors import ParameterError
from valve_twin.io.param_files import read_overrides, read_ros_params
from valve_twin.io.recording_info import MAX_LISTED_GAPS, telemetry_gaps, telemetry_times


def write(tmp_path, text, name='p.yaml'):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_overrides_from_the_ros_layout_the_wildcard_and_a_flat_mapping(tmp_path):
    ros = write(tmp_path, 'valve_sim:\n  ros__parameters:\n    mass: 0.0105\n'
                          '    use_sim_time: true\n')
    assert read_overrides(ros) == {'mass': 0.0105}                 # use_sim_time dropped
    both = write(tmp_path, '/**:\n  ros__parameters:\n    mass: 0.01\n'
                           'valve_sim:\n  ros__parameters:\n    damping: 5.0\n', 'b.yaml')
    assert read_overrides(both) == {'mass': 0.01, 'damping': 5.0}
    flat = write(tmp_path, 'mass: 0.02\ndischarge_law: tanh\n', 'f.yaml')
    assert read_overrides(str(flat)) == {'mass': 0.02, 'discharge_law': 'tanh'}


def test_unknown_parameters_are_named_in_order(tmp_path):
    path = write(tmp_path, 'zeta: 1\nmass: 0.01\nalpha: 2\n')
    with pytest.raises(ParameterError, match=rf'^{path}: unknown parameter\(s\) alpha, zeta$'):
        read_overrides(path)


@pytest.mark.parametrize('text, message', [
    ('', 'not a ROS params YAML file (it is empty)'),
    ('- 1\n- 2\n', 'not a ROS params YAML file: expected a mapping at the top level '
                   '(node name: ros__parameters: ...), got a list'),
    ('a: [1\nb: 2\n', 'not a ROS params YAML file (invalid YAML: '),
    ('valve_sim:\n  ros__parameters: 3\n', 'not a ROS params YAML file: ros__parameters '
                                           'must be a mapping'),
])
def test_bad_files_are_one_line_errors_naming_the_file(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        read_overrides(path)
    assert str(info.value).startswith(f'{path}: {message}')
    assert '\n' not in str(info.value)


def test_invalid_yaml_names_its_line(tmp_path):
    path = write(tmp_path, 'mass: 1\nmass: [\n')
    with pytest.raises(ParameterError) as info:
        read_overrides(path)
    assert str(info.value) == (f"{path}: not a ROS params YAML file (invalid YAML: expected "
                               f"the node content, but found '<stream end>' at line 3)")


def test_unreadable_and_binary_files(tmp_path):
    with pytest.raises(ParameterError, match=r'^cannot read parameter file .*missing.yaml: '
                                             r'No such file or directory$'):
        read_overrides(tmp_path / 'missing.yaml')
    binary = tmp_path / 'b.yaml'
    binary.write_bytes(b'\xff\xfe\x00mass')
    with pytest.raises(ParameterError, match=r'not a ROS params YAML file \(not UTF-8 text\)$'):
        read_overrides(binary)


def test_ros_params_by_node_name_with_namespaces(tmp_path):
    path = write(tmp_path, 'valve_sim:\n  ros__parameters:\n    mass: 0.01\n'
                           'twin:\n  valve_monitor:\n    ros__parameters:\n      hop: 0.01\n'
                           '/**:\n  ros__parameters:\n    use_sim_time: true\n')
    assert read_ros_params(path) == {'/valve_sim': {'mass': 0.01},
                                     '/twin/valve_monitor': {'hop': 0.01},
                                     '/**': {'use_sim_time': True}}


@pytest.mark.parametrize('text, message', [
    ('mass: 0.01\n', "'mass' is not under a node name's ros__parameters"),
    ('valve_sim:\n  ros__parameters: [1]\n', 'ros__parameters of /valve_sim must be a '
                                              'mapping'),
    ('valve_sim:\n  other: {}\n', 'no ros__parameters block'),
])
def test_the_ros_layout_is_required_by_read_ros_params(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(ParameterError) as info:
        read_ros_params(path)
    assert str(info.value) == f'{path}: not a ROS params YAML file: {message}'


def test_telemetry_gaps_count_missing_samples_and_restarts():
    t = np.concatenate([np.arange(10) * 1e-3, 0.013 + np.arange(5) * 1e-3])
    gaps = telemetry_gaps(t)
    # one step of 4 periods: 3 samples missing
    assert gaps['count'] == 1 and gaps['restarts'] == 0
    assert gaps['samples_missing'] == 3
    assert gaps['period_s'] == pytest.approx(1e-3) and gaps['samples'] == 15
    assert gaps['gaps'] == [[pytest.approx(0.009), pytest.approx(0.013)]]
    steady = telemetry_gaps(np.array([0.0, 1e-3, 2.4e-3, 3.4e-3]))   # 1.4 periods: no gap
    assert steady['count'] == 0 and steady['samples_missing'] == 0
    restart = telemetry_gaps(np.array([0.0, 1e-3, 2e-3, 0.0, 1e-3]))
    assert restart['restarts'] == 1 and restart['count'] == 0


def test_telemetry_gaps_of_short_or_frozen_series_and_the_listed_gaps_cap():
    assert telemetry_gaps(np.array([0.5])) == {'count': 0, 'samples_missing': 0,
                                               'restarts': 0, 'period_s': None,
                                               'samples': 1, 'gaps': []}
    frozen = telemetry_gaps(np.zeros(4))
    assert frozen['period_s'] == 0.0 and frozen['count'] == 0
    t = np.cumsum(np.tile([1e-3, 1e-3, 5e-3], 30))                    # 30 gaps of 4 missing
    gaps = telemetry_gaps(t)
    assert gaps['count'] == 30 and gaps['samples_missing'] == 120
    assert len(gaps['gaps']) == MAX_LISTED_GAPS == 20
    assert telemetry_times([]).size == 0
    np.testing.assert_array_equal(telemetry_times([np.array([1.0]), np.array([2.0, 3.0])]),
                                  [1.0, 2.0, 3.0])


def test_csv_profile_comments_columns_and_loop_default(tmp_path):
    from valve_twin.core.flow_input import flow_at
    from valve_twin.io.profile_files import read_csv_profile
    path = write(tmp_path, '# measured\ntime_s,flow_lpm\n0.0,0\n1.0,60\n', 'p.csv')
    spec = read_csv_profile(path)                      # held, not looped, by default
    assert flow_at(0.5, spec) == pytest.approx(0.5e-3)
    assert flow_at(1.5, spec) == pytest.approx(1e-3)
    looped = read_csv_profile(path, loop=True)
    assert flow_at(1.5, looped) == pytest.approx(0.5e-3)
    late = write(tmp_path, '1.0,0\n2.0,60\n', 'late.csv')      # period: last - first time
    assert flow_at(2.5, read_csv_profile(late, loop=True)) == pytest.approx(0.5e-3)
    for text in ('0.0,1\n', '0.0\n1.0\n2.0\n', '0.0,1\n1.0,x\n2.0,3\n'):
        bad = write(tmp_path, text, 'bad.csv')
        with pytest.raises(ParameterError) as info:
            read_csv_profile(bad)
        assert str(info.value) == (f'{bad}: expected rows of "time [s], flow [L/min]", '
                                   'at least two, all numbers'), text


@pytest.mark.parametrize('profile, fields, t, want', [
    ('constant', dict(q=2e-3), 5.0, 2e-3),
    ('step', dict(q0=1e-3, q1=3e-3, t_step=0.5), 0.49, 1e-3),
    ('step', dict(q0=1e-3, q1=3e-3, t_step=0.5), 0.5, 3e-3),
    ('ramp', dict(q0=0.0, q1=2e-3, t_start=1.0, t_end=2.0), 1.5, 1e-3),
    ('sine', dict(amplitude=1e-3, frequency=2.0, offset=5e-4, phase=np.pi / 2), 0.0, 1.5e-3),
    ('chirp', dict(amplitude=1e-3, f0=1.0, f1=2.0, duration=1.0, offset=2e-4), 0.0, 2e-4),
])
def test_the_dyno_config_builds_its_named_profile(profile, fields, t, want):
    from valve_twin.core.flow_input import flow_at
    from valve_twin.core.run_config import DynoConfig
    from valve_twin.io.profile_files import profile_from_config
    spec = profile_from_config(DynoConfig(profile=profile, **fields))
    assert flow_at(t, spec) == pytest.approx(want, abs=1e-15)


def test_the_dyno_config_sequence_and_csv_profiles(tmp_path):
    from valve_twin.core.flow_input import flow_at
    from valve_twin.core.run_config import DynoConfig
    from valve_twin.io.profile_files import profile_from_config
    seq = profile_from_config(DynoConfig(profile='sequence', levels='1e-3, 2e-3', dwell=0.5))
    assert [flow_at(t, seq) for t in (0.25, 0.75, 1.25)] == [1e-3, 2e-3, 2e-3]
    looped = profile_from_config(DynoConfig(profile='sequence', levels='1e-3, 2e-3',
                                            dwell=0.5, loop='true'))
    assert flow_at(1.25, looped) == 1e-3
    for levels in ('', '1e-3,,2e-3', 'a'):
        with pytest.raises(ParameterError) as info:
            profile_from_config(DynoConfig(profile='sequence', levels=levels))
        assert str(info.value) == (f'levels = {levels!r}: expected comma-separated flows '
                                   '[m^3/s]')
    with pytest.raises(ParameterError, match=r'^profile csv: csv_path is empty$'):
        profile_from_config(DynoConfig(profile='csv'))
    path = write(tmp_path, '0.0,0\n1.0,60\n', 'p.csv')
    csv = profile_from_config(DynoConfig(profile='csv', csv_path=str(path), loop='true'))
    assert flow_at(1.5, csv) == pytest.approx(0.5e-3)
    held = profile_from_config(DynoConfig(profile='csv', csv_path=str(path)))
    assert flow_at(1.5, held) == pytest.approx(1e-3)


def test_the_info_summary_of_the_sample_agrees_with_a_plain_mcap_read():
    from collections import Counter

    from mcap.reader import make_reader
    from conftest import REPO
    from valve_twin.io.recording_info import summarize
    sample = REPO / 'recordings' / 'sample_chatter.mcap'
    counts, first, last, types = Counter(), {}, {}, {}
    with open(sample, 'rb') as f:
        for schema, channel, message in make_reader(f).iter_messages():
            counts[channel.topic] += 1
            first.setdefault(channel.topic, message.log_time)
            last[channel.topic] = message.log_time
            types[channel.topic] = schema.name
    info = summarize(sample)
    assert info['path'] == str(sample) and info['bag'] is None
    assert info['files'] == [str(sample)] and info['size_bytes'] == sample.stat().st_size
    assert info['integrity'] == 'complete' and info['problems'] == []
    assert info['messages'] == sum(counts.values())
    assert info['start_time_ns'] == min(first.values())
    assert info['duration_s'] == pytest.approx((max(last.values()) - min(first.values())) * 1e-9)
    assert list(info['topics']) == sorted(counts)
    for topic, entry in info['topics'].items():
        span = (last[topic] - first[topic]) * 1e-9
        assert entry['type'] == types[topic] and entry['count'] == counts[topic]
        assert entry['rate_hz'] == pytest.approx((counts[topic] - 1) / span if span else 0.0)
    # the sample: 0.6 s of 20 kHz telemetry, no gap (recordings/make_sample.py)
    gaps = info['telemetry_gaps']
    assert info['sim_time_s'] == [0.0, pytest.approx(0.6)]
    assert gaps['samples'] == 12001 and gaps['count'] == 0 and gaps['undecodable_blocks'] == 0
    assert gaps['period_s'] == pytest.approx(5e-5)


def test_telemetry_gaps_at_their_edges():
    two = telemetry_gaps(np.array([0.0, 1e-3]))                   # two samples: one step
    assert two['period_s'] == pytest.approx(1e-3) and two['count'] == 0
    # repeated times are no step of the period and no restart
    repeated = telemetry_gaps(np.array([0.0, 0.0, 0.0, 1e-3, 2e-3]))
    assert repeated['period_s'] == pytest.approx(1e-3) and repeated['restarts'] == 0
    # exactly 1.5 periods is no gap, 2 periods is one (one sample missing)
    assert telemetry_gaps(np.array([0.0, 1.0, 2.0, 3.5]))['count'] == 0
    double = telemetry_gaps(np.array([0.0, 1.0, 2.0, 4.0, 5.0]))
    assert double['count'] == 1 and double['samples_missing'] == 1


def bag_with_messages(tmp_path, n=3, garbage=2):
    from valve_twin.io.mcap_writer import ChannelSpec, McapRecorder
    from valve_twin.io.msg_definitions import schema_text
    bag = tmp_path / 'bag'
    rec = McapRecorder(bag)
    rec.add_channel(ChannelSpec('/note', 'std_msgs/msg/String',
                                schema_text('std_msgs/msg/String')))
    rec.add_channel(ChannelSpec('/valve/telemetry', 'std_msgs/msg/Float64MultiArray',
                                schema_text('std_msgs/msg/Float64MultiArray')))
    for i in range(n):
        rec.write('/note', b'\x00\x01\x00\x00\x02\x00\x00\x00a\x00', 1000 + i, 1000 + i)
    for i in range(garbage):                 # telemetry blocks that do not decode
        rec.write('/valve/telemetry', b'\x00', 2000 + i, 2000 + i)
    rec.close()
    return bag


def test_the_info_summary_of_a_bag_compares_its_metadata_with_its_files(tmp_path):
    import yaml
    from valve_twin.io.recording_info import summarize
    bag = bag_with_messages(tmp_path)
    info = summarize(bag)
    assert info['bag'] == {'directory': str(bag), 'metadata': True, 'version': 9,
                           'storage_identifier': 'mcap', 'message_count': 5,
                           'relative_file_paths': ['bag_0.mcap']}
    assert info['problems'] == [] and info['messages'] == 5
    assert info['telemetry_gaps']['undecodable_blocks'] == 2
    assert info['sim_time_s'] is None and info['profile'] == 'ros2'
    assert info['chunks'] >= 1 and info['start_time_ns'] == 1000
    assert info['duration_s'] == pytest.approx(1001 * 1e-9)
    meta_path = bag / 'metadata.yaml'
    meta = yaml.safe_load(meta_path.read_text())
    for stated, tail in ((4, ' (the recorder did not finish: its metadata is that of its '
                              'last split or start)'), (6, '')):
        meta['rosbag2_bagfile_information']['message_count'] = stated
        meta_path.write_text(yaml.safe_dump(meta))
        assert summarize(bag)['problems'] == [
            f'metadata.yaml counts {stated} messages, the files hold 5{tail}']
    meta_path.unlink()
    assert summarize(bag)['bag'] == {'directory': str(bag), 'metadata': False}


def test_the_info_summary_of_a_bare_file_has_no_bag_entry(tmp_path):
    from valve_twin.io.mcap_writer import McapRecorder
    from valve_twin.io.recording_info import summarize
    rec = McapRecorder(tmp_path / 'empty.mcap')
    rec.close()
    info = summarize(tmp_path / 'empty.mcap')
    assert info['bag'] is None and info['messages'] == 0
    assert info['start_time_ns'] == 0 and info['duration_s'] == 0.0 and info['topics'] == {}
