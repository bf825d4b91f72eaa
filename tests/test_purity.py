"""Layering: the physics, numerics and I/O layers never import rclpy; nodes hold no physics."""

from __future__ import annotations

import ast
import subprocess
import sys

from conftest import REPO

PURE_PACKAGES = ['core', 'integrate', 'chaos', 'monitor', 'studies', 'io', 'cli', 'calibrate',
                 'analysis']
ROS_MODULES = ('rclpy', 'std_msgs', 'sensor_msgs', 'diagnostic_msgs', 'rosgraph_msgs')


def _imported_modules(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            yield from (alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            yield node.module


def test_pure_layers_do_not_import_ros_in_source():
    checked = 0
    for pkg in PURE_PACKAGES:
        for path in (REPO / 'valve_twin' / pkg).rglob('*.py'):
            checked += 1
            for module in _imported_modules(path):
                assert module.split('.')[0] not in ROS_MODULES, f'{path}: imports {module}'
    assert checked > 10


def test_importing_the_core_pulls_in_no_rclpy():
    code = ('import sys\n'
            'import valve_twin.core.params, valve_twin.core.model, valve_twin.core.equilibria\n'
            'import valve_twin.core.compiled, valve_twin.integrate.reference\n'
            'import valve_twin.studies.fixed_points, valve_twin.io.tables, valve_twin.cli\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in '
            f'{ROS_MODULES!r}]\n'
            'print(bad); sys.exit(1 if bad else 0)\n')
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          cwd=REPO, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_package_import_is_light():
    code = ('import sys, valve_twin\n'
            'heavy = [m for m in ("numba", "scipy", "rclpy", "matplotlib") if m in sys.modules]\n'
            'sys.exit(1 if heavy else 0)\n')
    assert subprocess.run([sys.executable, '-c', code], cwd=REPO, timeout=60).returncode == 0
