"""ros2msg texts of made-up message packages: field types, dependency order, lookup errors."""

from __future__ import annotations

import pytest

from valve_twin.io import msg_definitions as md


@pytest.fixture
def share(tmp_path, monkeypatch):
    """A prefix with share/pkg/msg/*.msg: Root uses A, B, C and A uses B."""
    msg = tmp_path / 'prefix' / 'share' / 'pkg' / 'msg'
    msg.mkdir(parents=True)
    (msg / 'Root.msg').write_text('pkg/A a\nB b  # a comment\nC[2] c\nint32 K=3\n')
    (msg / 'A.msg').write_text('B[<=5] bs\nfloat64 x\n')
    (msg / 'B.msg').write_text('string<=8 name\nbyte[] raw\n')
    (msg / 'C.msg').write_text('char y\n')
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(tmp_path / 'prefix'))
    return tmp_path / 'prefix'


def test_fields_spell_idl_types_and_skip_constants_and_comments():
    text = ('float64 x\nbool[3] flags\nstring<=8 name\nbyte[] raw\nint32[<=4] few\n'
            'Header header\npkg/Other o   # note\nint32 LIMIT=5\n\n# only a comment\n'
            'float32 gain 1.5\n')
    assert md.fields(text, 'mine') == {
        'x': 'double', 'flags': 'boolean[3]', 'name': 'string<8>', 'raw': 'sequence<octet>',
        'few': 'sequence<int32, 4>', 'header': 'std_msgs/Header', 'o': 'pkg/Other',
        'gain': 'float'}
    with pytest.raises(md.SchemaError, match=r"^cannot parse the field type '\[3\]x'$"):
        md.fields('[3]x y\n', 'mine')


def test_dependencies_of_arrays_and_bounded_sequences_are_their_element_types(share):
    assert md._dependencies('pkg/A[3] a\npkg/B[<=5] b\npkg/A again\nfloat64 x\n', 'pkg') == \
        ['pkg/A', 'pkg/B']


def test_a_definition_lists_each_dependency_once_depth_first(share):
    text = md.definition_text('pkg/msg/Root')
    blocks = md.blocks(text)
    assert list(blocks) == ['', 'pkg/A', 'pkg/B', 'pkg/C']
    assert blocks[''] == (share / 'share' / 'pkg' / 'msg' / 'Root.msg').read_text()
    assert blocks['pkg/C'] == 'char y\n'
    assert text.count(md.SEPARATOR) == 3
    assert md.definition_text('pkg/Root') == text               # 'pkg/Type' means pkg/msg


def test_a_missing_type_names_its_file_and_every_prefix(share, tmp_path, monkeypatch):
    other = tmp_path / 'other'
    monkeypatch.setenv('AMENT_PREFIX_PATH', f'{share}:{other}')
    with pytest.raises(md.SchemaError) as info:
        md.msg_file('pkg/msg/Nope')
    assert str(info.value) == (f'no definition of pkg/msg/Nope: pkg/msg/Nope.msg is not under '
                               f'share/ of {share}, {other}, {md.sys.prefix}')
    for bad in ('Nope', 'a/b/c/d', 'pkg//Nope', '/msg/X'):
        with pytest.raises(md.SchemaError, match=r'not a message type name: .* \(use '
                                                 r'pkg/msg/Type\)$'):
            md.msg_file(bad)


def test_schema_files_are_written_where_schema_path_says(share, tmp_path):
    out = tmp_path / 'schemas'
    written = md.write_schemas(['pkg/msg/C', 'pkg/msg/Root'], out)
    assert written == [out / 'pkg' / 'msg' / 'C.msg', out / 'pkg' / 'msg' / 'Root.msg']
    assert md.shipped_types(out) == ['pkg/msg/C', 'pkg/msg/Root']
    assert written[1].read_text() == md.definition_text('pkg/msg/Root')


def test_idl_type_details():
    assert md._idl_type('string<=8', 'p') == 'string<8>'
    assert md._idl_type('string<=8[<=2]', 'p') == 'sequence<string<8>, 2>'
    assert md._idl_type('uint8[4]', 'p') == 'uint8[4]'
    assert md._idl_type('Header', 'p') == 'std_msgs/Header'
    assert md._idl_type('Headers', 'p') == 'p/Headers'
    assert md._idl_type('geometry_msgs/Point[<=3]', 'p') == 'sequence<geometry_msgs/Point, 3>'
    with pytest.raises(md.SchemaError) as info:
        md._idl_type('x[3', 'p')
    assert str(info.value) == "cannot parse the field type 'x[3'"


def test_a_comment_may_hold_hashes_and_a_default_may_follow():
    assert md.fields('float64 x  # one # two\nint32 n 3 # a default\n', 'p') == \
        {'x': 'double', 'n': 'int32'}


def test_main_regenerates_the_shipped_types_and_adds_the_named_ones(share, tmp_path,
                                                                     monkeypatch, capsys):
    repo = tmp_path / 'repo'
    monkeypatch.setattr(md, '_REPO_SCHEMAS', repo / 'msg_schemas')
    assert md.main(['pkg/msg/C']) == 0
    assert capsys.readouterr().out == 'msg_schemas/pkg/msg/C.msg\n'
    (repo / 'msg_schemas' / 'pkg' / 'msg' / 'C.msg').write_text('stale\n')
    assert md.main(['pkg/msg/B']) == 0
    assert capsys.readouterr().out == 'msg_schemas/pkg/msg/B.msg\nmsg_schemas/pkg/msg/C.msg\n'
    assert (repo / 'msg_schemas' / 'pkg' / 'msg' / 'C.msg').read_text() == 'char y\n'
    assert md.shipped_schema('pkg/msg/C') == repo / 'msg_schemas' / 'pkg' / 'msg' / 'C.msg'
    assert md.schema_text('pkg/msg/Root') == md.definition_text('pkg/msg/Root')   # unshipped
    monkeypatch.setattr(md.sys, 'argv', ['msg_definitions', 'pkg/msg/Root'])
    assert md.main() == 0                                       # the command line's types
    assert capsys.readouterr().out.splitlines()[-1] == 'msg_schemas/pkg/msg/Root.msg'


def test_a_loose_split_series_is_read_in_index_order_not_name_order(tmp_path):
    from valve_twin.io.mcap_reader import recording_files
    for i in (10, 0, 2):
        (tmp_path / f'run_{i}.mcap').write_bytes(b'')
    (tmp_path / 'run_x.mcap').write_bytes(b'')               # not a part
    (tmp_path / 'other_1.mcap').write_bytes(b'')
    want = [tmp_path / 'run_0.mcap', tmp_path / 'run_2.mcap', tmp_path / 'run_10.mcap']
    assert recording_files(tmp_path / 'run_0.mcap') == want
    assert recording_files(tmp_path / 'run.mcap') == want     # the series' common name


def test_a_metadata_record_lands_in_the_file(tmp_path):
    from mcap.reader import make_reader
    from valve_twin.io.mcap_writer import McapRecorder
    rec = McapRecorder(tmp_path / 'run.mcap')
    rec.add_metadata('valve_twin', {'mass': '0.01', 'law': 'tanh'})
    files = rec.close()
    with open(files[0], 'rb') as f:
        records = {m.name: m.metadata for m in make_reader(f).iter_metadata()}
    assert records['valve_twin'] == {'mass': '0.01', 'law': 'tanh'}
