"""Shared fixtures and helpers of the valve_twin test suite."""

from __future__ import annotations

import fcntl
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import threading
import time
import warnings

import pytest

from valve_twin.core.model import ValveModel
from valve_twin.core.params import ValveParams

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent

DOMAINS_PER_PROCESS = 25
DOMAIN_SLOTS = 4                 # 4 x 25 domains: 1-100, below Linux's ephemeral ports
_LOCKS = Path(tempfile.gettempdir()) / 'valve_twin_test_domains'
_HELD: list = []                 # the open lock file of this process's range
_SLOT: list[int] = []            # this process's range, once claimed


def _claim_slot() -> int:
    """The first of DOMAIN_SLOTS ranges no other test process on this machine holds: a
    lock on a file per range, held until this process ends (the kernel drops it then,
    however the process ends), so concurrent runs and xdist workers never share one
    (beyond DOMAIN_SLOTS processes at once, a warning and a shared range)."""
    _LOCKS.mkdir(exist_ok=True)
    for slot in range(DOMAIN_SLOTS):
        handle = open(_LOCKS / f'{slot}.lock', 'a')      # noqa: SIM115 (held: the lock)
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        _HELD.append(handle)
        return slot
    warnings.warn(f'more than {DOMAIN_SLOTS} test processes hold ROS domain ranges (locks in '
                  f'{_LOCKS}): this one shares one, chosen by its process id', stacklevel=2)
    return os.getpid() % DOMAIN_SLOTS


def ros_domain(offset: int) -> int:
    """A ROS domain id (1-100) of this test process's own, `offset` < 25 apart per use:
    a range no other test process on the machine uses while this one runs."""
    if not 0 <= offset < DOMAINS_PER_PROCESS:
        raise ValueError(f'domain offset {offset} outside 0..{DOMAINS_PER_PROCESS - 1}')
    if not _SLOT:
        _SLOT.append(_claim_slot())
    return 1 + DOMAINS_PER_PROCESS * _SLOT[0] + offset


def pytest_configure(config):
    """Every child a test starts without a domain of its own stays on this process's
    (a worker's, under pytest-xdist; the controller runs no test and claims none)."""
    if os.environ.get('PYTEST_XDIST_WORKER') or not config.getoption('numprocesses', None):
        os.environ['ROS_DOMAIN_ID'] = str(ros_domain(DOMAINS_PER_PROCESS - 2))


@pytest.fixture
def model() -> ValveModel:
    """The baseline valve (paper Appendix A with the documented choices)."""
    return ValveModel(ValveParams())


class ChildStderr:
    """A child's stderr, read line by line on a thread, so that a test can wait for the
    line that says the child reached a phase (readiness, never a sleep)."""

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.lines: list[str] = []
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line)

    def wait_for(self, *texts: str, timeout: float = 120.0) -> None:
        """Until a line holds one of texts; fails if the child ends first or timeout [s]
        (a hang guard) passes."""
        deadline = time.monotonic() + timeout
        while not any(t in line for line in self.lines for t in texts):
            assert self.proc.poll() is None, \
                f'the child ended ({self.proc.returncode}) before {texts}:\n{self.text()}'
            assert time.monotonic() < deadline, \
                f'no {texts} from the child within {timeout} s:\n' + ''.join(self.lines)
            time.sleep(0.05)

    def text(self) -> str:
        """Everything it wrote (waits for its stderr to close, 30 s at most)."""
        self._thread.join(timeout=30)
        return ''.join(self.lines)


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
