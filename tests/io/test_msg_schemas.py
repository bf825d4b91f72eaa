"""msg_schemas/: one ros2msg text per type the graph publishes, true to the installed classes."""

from __future__ import annotations

import importlib

import pytest

from valve_twin.io.msg_definitions import (blocks, definition_text, fields, SEPARATOR,
                                           shipped_types, write_schemas)
from valve_twin.nodes.graph_topics import GRAPH_TOPICS, message_class


def test_every_graph_type_has_a_schema_and_nothing_else_is_shipped():
    assert set(shipped_types()) == {t.type_name for t in GRAPH_TOPICS.values()}


@pytest.mark.parametrize('type_name', shipped_types())
def test_each_block_has_the_fields_and_types_of_the_installed_class(type_name):
    from valve_twin.io.msg_definitions import schema_text
    text = schema_text(type_name)
    parts = blocks(text)
    package = type_name.split('/')[0]
    root_cls = message_class(type_name)
    assert fields(parts[''], package) == root_cls.get_fields_and_field_types()
    for name, block in parts.items():
        if not name:
            continue
        pkg, msg = name.split('/')
        cls = getattr(importlib.import_module(f'{pkg}.msg'), msg)
        assert fields(block, pkg) == cls.get_fields_and_field_types(), name
    assert text.count(SEPARATOR) == len(parts) - 1


def test_the_multiarray_schema_lists_its_dependencies_in_rosbag2_layout():
    text = definition_text('std_msgs/msg/Float64MultiArray')
    assert f'\n{SEPARATOR}\nMSG: std_msgs/MultiArrayLayout\n' in text
    assert text.index('MSG: std_msgs/MultiArrayLayout') < \
        text.index('MSG: std_msgs/MultiArrayDimension')


def test_regenerating_the_schemas_changes_nothing(tmp_path):
    from valve_twin.io.msg_definitions import schema_path
    for path in write_schemas(shipped_types(), tmp_path):
        type_name = str(path.relative_to(tmp_path).with_suffix(''))
        assert path.read_text() == schema_path(type_name).read_text(), type_name


def test_a_type_that_is_not_installed_is_a_clear_error():
    from valve_twin.io.msg_definitions import SchemaError
    with pytest.raises(SchemaError, match='no definition of nope_msgs/msg/Nothing'):
        definition_text('nope_msgs/msg/Nothing')
