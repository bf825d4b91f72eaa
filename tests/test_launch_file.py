"""launch/valve_twin.launch.py, checked without `launch` installed: the file is run with
stand-ins for launch and launch_ros that record what it builds, and every node,
executable, parameter and argument it names is checked against the package."""

from __future__ import annotations

import ast
import importlib.util
import sys
import types

import pytest

from conftest import REPO
from valve_twin.core.params import field_names, ValveParams
from valve_twin.core.run_config import DynoConfig, SimConfig
from valve_twin.io.log_config import RecordConfig, VizConfig
from valve_twin.monitor.config import MonitorConfig

LAUNCH_FILE = REPO / 'launch' / 'valve_twin.launch.py'
NODE_PARAMETERS = {                   # executable -> what the node declares
    'sim': set(field_names(SimConfig)) | set(field_names(ValveParams)),
    'dyno': set(field_names(DynoConfig)) | {'use_sim_time'},
    'monitor': set(field_names(MonitorConfig)) | set(field_names(ValveParams)),
    'record': set(field_names(RecordConfig)),
    'viz': set(field_names(VizConfig)),
}


class _Recorded:
    """A stand-in for any launch class: keeps its arguments."""

    def __init__(self, *args, **kwargs) -> None:
        self.args, self.kwargs = args, kwargs


def _stub_modules() -> dict[str, types.ModuleType]:
    names = {'launch': ['LaunchDescription'],
             'launch.actions': ['DeclareLaunchArgument', 'GroupAction'],
             'launch.conditions': ['IfCondition'],
             'launch.substitutions': ['LaunchConfiguration', 'PythonExpression'],
             'launch_ros.actions': ['Node', 'PushRosNamespace']}
    modules = {'launch_ros': types.ModuleType('launch_ros')}
    for module, classes in names.items():
        modules[module] = types.ModuleType(module)
        for cls in classes:
            setattr(modules[module], cls, type(cls, (_Recorded,), {}))
    return modules


@pytest.fixture
def description(monkeypatch):
    for name, module in _stub_modules().items():
        monkeypatch.setitem(sys.modules, name, module)
    spec = importlib.util.spec_from_file_location('valve_twin_launch', LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.generate_launch_description()


def _nodes(description):
    group = next(a for a in description.args[0] if type(a).__name__ == 'GroupAction')
    return [a for a in group.args[0] if type(a).__name__ == 'Node']


def _installed_executables() -> set[str]:
    """The console scripts the installed valve_twin distribution provides."""
    from importlib.metadata import distribution
    return {ep.name for ep in distribution('valve_twin').entry_points
            if ep.group == 'console_scripts'}


def test_every_node_is_an_installed_executable_with_parameters_it_declares(description):
    nodes = _nodes(description)
    assert {n.kwargs['executable'] for n in nodes} == set(NODE_PARAMETERS)
    assert set(NODE_PARAMETERS) <= _installed_executables()
    for node in nodes:
        assert node.kwargs['package'] == 'valve_twin'
        for params in node.kwargs['parameters']:
            if isinstance(params, dict):
                unknown = set(params) - NODE_PARAMETERS[node.kwargs['executable']]
                assert not unknown, (node.kwargs['executable'], unknown)


def test_the_arguments_are_declared_and_documented(description):
    declared = {a.args[0] for a in description.args[0]
                if type(a).__name__ == 'DeclareLaunchArgument'}
    assert declared == {'namespace', 'params_file', 'profile', 'record', 'rerun'}
    doc = ast.get_docstring(ast.parse(LAUNCH_FILE.read_text()))
    for name in declared:
        assert f'  {name} ' in doc, name
    used = {sub.args[0] for node in _nodes(description) for params in node.kwargs['parameters']
            if isinstance(params, dict) for sub in params.values()
            if type(sub).__name__ == 'LaunchConfiguration'}
    assert used <= declared


def test_the_twin_runs_in_the_namespace_argument(description):
    group = next(a for a in description.args[0] if type(a).__name__ == 'GroupAction')
    push = group.args[0][0]
    assert type(push).__name__ == 'PushRosNamespace'
    assert push.args[0].args[0] == 'namespace'


def test_every_node_but_the_sim_runs_on_the_twins_own_clock(description):
    for node in _nodes(description):
        remapped = dict(node.kwargs.get('remappings') or [])
        if node.kwargs['executable'] == 'sim':
            assert '/clock' not in remapped
        else:
            assert remapped.get('/clock') == 'clock', node.kwargs['executable']
