"""Shared fixtures and helpers of the valve_twin test suite."""

from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys

import pytest

from valve_twin.core.model import ValveModel
from valve_twin.core.params import ValveParams

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent

DOMAINS_PER_PROCESS = 25


def ros_domain(offset: int) -> int:
    """A ROS domain id (1-100) of this test process's own, `offset` < 25 apart per use.

    Under pytest-xdist the two workers of a run get disjoint ranges (worker 0 and 1), and
    two runs side by side most likely do too (the run's process id picks a pair of ranges),
    so live graphs of separate tests never meet on one domain."""
    if not 0 <= offset < DOMAINS_PER_PROCESS:
        raise ValueError(f'domain offset {offset} outside 0..{DOMAINS_PER_PROCESS - 1}')
    worker = os.environ.get('PYTEST_XDIST_WORKER')
    run = os.getppid() if worker else os.getpid()
    slot = 2 * (run % 2) + (int(worker.removeprefix('gw')) % 2 if worker else 0)
    return 1 + DOMAINS_PER_PROCESS * slot + offset


# every child a test starts without a domain of its own stays on this process's
os.environ.setdefault('ROS_DOMAIN_ID', str(ros_domain(DOMAINS_PER_PROCESS - 2)))


@pytest.fixture
def model() -> ValveModel:
    """The baseline valve (paper Appendix A with the documented choices)."""
    return ValveModel(ValveParams())


def run_cli(*args: str, check: bool = True, timeout: float = 300) -> subprocess.CompletedProcess:
    """Run the installed `valve-twin` command; returns the completed process."""
    exe = VENV_BIN / 'valve-twin'
    proc = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=timeout,
                          cwd=REPO, env=dict(os.environ))
    if check and proc.returncode != 0:
        raise AssertionError(f'valve-twin {" ".join(args)} failed ({proc.returncode}):\n'
                             f'{proc.stdout}\n{proc.stderr}')
    return proc


@pytest.fixture
def context():
    """An isolated rclpy Context (own domain id, localhost discovery), shut down after."""
    rclpy = pytest.importorskip('rclpy')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=ros_domain(DOMAINS_PER_PROCESS - 1))
    yield ctx
    rclpy.shutdown(context=ctx)


def pytest_collection_modifyitems(items):
    """Under pytest-xdist (`make test`): a file's tests run on one worker, so its module
    fixtures run once, unless the file names a group of its own (the live-graph files
    share one, so that one graph runs at a time)."""
    for item in items:
        if not any(item.iter_markers('xdist_group')):
            item.add_marker(pytest.mark.xdist_group(item.path.relative_to(REPO).as_posix()))
