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
    rclpy.init(context=ctx, domain_id=90 + os.getpid() % 100)
    yield ctx
    rclpy.shutdown(context=ctx)
