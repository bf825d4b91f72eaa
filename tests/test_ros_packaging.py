"""colcon build in a temporary workspace, then resolve executables the way `ros2 run` does.

ros2cli is not on PyPI, so the resolution of `ros2 run valve_twin sim` is reproduced:
ament_index_python.get_package_prefix('valve_twin') after sourcing install/setup.bash, then
the one executable file named `sim` under <prefix>/lib/valve_twin.
"""

from __future__ import annotations

import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

import pytest

from conftest import ChildStderr, REPO, ros_domain

VENV_BIN = Path(sys.executable).parent
EXECUTABLES = ('sim', 'dyno', 'monitor', 'record', 'replay', 'viz', 'tracker')
IGNORED = shutil.ignore_patterns('.venv', '.git', 'build', 'install', 'log', 'recordings',
                                 '__pycache__', '*.egg-info', '.pytest_cache', '.ruff_cache')

RESOLVE = r"""
import os, sys, subprocess
from ament_index_python.packages import get_package_prefix
prefix = get_package_prefix('valve_twin')
matches = []
for root, dirs, files in os.walk(os.path.join(prefix, 'lib', 'valve_twin')):
    dirs[:] = [d for d in dirs if not d.startswith('.')]
    matches += [os.path.join(root, f) for f in files
                if f == sys.argv[1] and os.access(os.path.join(root, f), os.X_OK)]
assert len(matches) == 1, matches
print(matches[0], flush=True)
sys.exit(subprocess.run([matches[0]] + sys.argv[2:]).returncode)
"""


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    ws = tmp_path_factory.mktemp('ws')
    shutil.copytree(REPO, ws / 'src' / 'valve_twin', ignore=IGNORED)
    env = dict(os.environ, PATH=f'{VENV_BIN}{os.pathsep}{os.environ["PATH"]}')
    proc = subprocess.run(['colcon', 'build', '--event-handlers', 'console_direct-'], cwd=ws,
                          env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return ws


def ros2_run(ws: Path, executable: str, *args: str) -> subprocess.CompletedProcess:
    script = ws / 'resolve.py'
    if not script.exists() or script.read_text() != RESOLVE:
        script.write_text(RESOLVE)
    argv = ' '.join([executable, *args])
    cmd = (f'source install/setup.bash && export PATH={VENV_BIN}:$PATH && '
           f'python {script} {argv}')
    return subprocess.run(['bash', '-c', cmd], cwd=ws, capture_output=True, text=True,
                          timeout=120, env={k: v for k, v in os.environ.items()
                                            if not k.startswith(('AMENT', 'COLCON'))})


def test_install_tree_has_the_ament_layout(workspace):
    prefix = workspace / 'install' / 'valve_twin'
    assert (prefix / 'share/ament_index/resource_index/packages/valve_twin').is_file()
    assert (prefix / 'share/valve_twin/package.xml').is_file()
    assert sorted(p.name for p in (prefix / 'share/valve_twin/config').glob('*.yaml'))
    assert (prefix / 'share/valve_twin/launch/valve_twin.launch.py').is_file()
    for name in EXECUTABLES:
        assert os.access(prefix / 'lib' / 'valve_twin' / name, os.X_OK), name


def test_the_installed_recorder_finds_the_shipped_schemas(workspace):
    cmd = ('source install/setup.bash && python -c "from valve_twin.io.msg_definitions '
           'import shipped_schema as s; print(s(\'std_msgs/msg/Float64MultiArray\'))"')
    env = dict(os.environ, PATH=f'{VENV_BIN}{os.pathsep}{os.environ["PATH"]}')
    proc = subprocess.run(['bash', '-c', cmd], cwd=workspace, capture_output=True, text=True,
                          env={k: v for k, v in env.items() if not k.startswith('AMENT')},
                          timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(workspace / 'install/valve_twin/share/valve_twin/'
                                      'msg_schemas/std_msgs/msg/Float64MultiArray.msg')


def test_ros2_run_resolves_sim_through_the_ament_index(workspace):
    proc = ros2_run(workspace, 'sim', '--help')
    assert proc.returncode == 0, proc.stdout + proc.stderr
    resolved = proc.stdout.splitlines()[0]
    assert resolved == str(workspace / 'install/valve_twin/lib/valve_twin/sim')
    assert 'ros2 run valve_twin sim' in proc.stdout


def test_installed_package_is_imported_from_the_install_tree(workspace):
    cmd = ('source install/setup.bash && python -c '
           '"import valve_twin.core.model as m; print(m.__file__)"')
    env = dict(os.environ, PATH=f'{VENV_BIN}{os.pathsep}{os.environ["PATH"]}')
    proc = subprocess.run(['bash', '-c', cmd], cwd=workspace, capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip().startswith(str(workspace / 'install'))


def test_installed_sim_runs_with_a_params_file_and_stops_cleanly_on_sigint(workspace):
    resolved = ros2_run(workspace, 'sim', '--help').stdout.splitlines()[0]
    params = workspace / 'install/valve_twin/share/valve_twin/config/heavy_poppet.yaml'
    cmd = (f'source install/setup.bash && exec {resolved} --ros-args --params-file {params} '
           f'-p initial_flow:=0.00167')
    env = {k: v for k, v in os.environ.items() if not k.startswith(('AMENT', 'COLCON'))}
    env['ROS_DOMAIN_ID'] = str(ros_domain(18))
    proc = subprocess.Popen(['bash', '-c', cmd], cwd=workspace, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    stderr = ChildStderr(proc)
    # its parameters taken, it compiles (the install is a new path to numba's cache) or,
    # compiled before, runs: either line says the installed node got there
    stderr.wait_for('compiling', 'running:')
    proc.send_signal(signal.SIGINT)
    try:
        proc.wait(timeout=30)
    except subprocess.TimeoutExpired:                 # say where it hangs, then fail
        proc.send_signal(signal.SIGUSR1)
        time.sleep(2.0)
        proc.kill()
        proc.wait()
        raise AssertionError(f'sim still running 30 s after SIGINT; its threads:\n'
                             f'{stderr.text()}') from None
    err = stderr.text()
    assert proc.returncode == 0, err
    assert 'Traceback' not in err


def test_every_installed_node_answers_help(workspace):
    from concurrent.futures import ThreadPoolExecutor
    (workspace / 'resolve.py').write_text(RESOLVE)
    with ThreadPoolExecutor(len(EXECUTABLES)) as pool:     # the imports side by side
        procs = list(pool.map(lambda n: ros2_run(workspace, n, '--help'), EXECUTABLES))
    for name, proc in zip(EXECUTABLES, procs, strict=True):
        assert proc.returncode == 0, (name, proc.stderr)
        assert f'ros2 run valve_twin {name}' in proc.stdout, name


ROSDEP_KEYS = {      # keys of rosdistro's rosdep/python.yaml the package names -> module
    'python3-numpy': 'numpy', 'python3-scipy': 'scipy', 'python3-numba': 'numba',
    'python3-matplotlib': 'matplotlib', 'python3-yaml': 'yaml', 'python3-tqdm': 'tqdm',
    'python3-psutil': 'psutil', 'mcap-ros2-support': 'mcap_ros2',
    'python3-pytest': 'pytest', 'python3-rosbags-pip': 'rosbags'}
ROS_PACKAGES = {'rclpy', 'builtin_interfaces', 'rosgraph_msgs', 'std_msgs', 'sensor_msgs',
                'diagnostic_msgs', 'rcl_interfaces', 'ament_index_python', 'std_srvs',
                'lifecycle_msgs', 'launch', 'launch_ros'}
NO_WHEEL = {'launch', 'launch_ros'}     # ROS packages with no PyPI wheel: ros2 launch only


def test_every_package_xml_key_resolves_and_the_rest_is_in_requirements_ros():
    import importlib.util
    import re
    import xml.etree.ElementTree as ET
    root = ET.parse(REPO / 'package.xml').getroot()
    keys = {e.text for e in root if e.tag.endswith('depend')}
    assert keys <= set(ROSDEP_KEYS) | ROS_PACKAGES, keys - set(ROSDEP_KEYS) - ROS_PACKAGES
    runtime = {e.text for e in root if e.tag in ('exec_depend', 'depend')}
    for key in runtime - NO_WHEEL:            # each names something the code imports
        module = ROSDEP_KEYS.get(key, key)
        assert importlib.util.find_spec(module) is not None, key
    pip_only = re.search(r'No rosdep key: (.*?)\.', (REPO / 'package.xml').read_text(),
                         re.S).group(1)
    names = {re.split(r'[<>=\[ ]', line)[0].lower() for line in
             (REPO / 'requirements-ros.txt').read_text().splitlines()
             if line and not line.startswith('#')}
    for name in names:                        # every pip requirement has a key or is listed
        module = {'pyyaml': 'yaml', 'dask': 'distributed', 'rerun-sdk': 'rerun-sdk'}.get(
            name, name.replace('-', '_'))
        assert module in ROSDEP_KEYS.values() or name in ROSDEP_KEYS or \
            name.split('-')[0] in pip_only or module in pip_only, name
