"""Lint as a test: ruff with the ament_flake8 profile (ruff.toml)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from conftest import REPO


def test_ruff_clean():
    ruff = Path(sys.executable).parent / 'ruff'
    proc = subprocess.run([str(ruff), 'check', '--no-cache', str(REPO)], capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_package_xml_is_format_3_ament_python():
    import xml.etree.ElementTree as ET
    root = ET.parse(REPO / 'package.xml').getroot()
    assert root.get('format') == '3'
    assert root.findtext('name') == 'valve_twin'
    assert root.find('export/build_type').text == 'ament_python'
    assert 'rclpy' in [e.text for e in root.findall('exec_depend')]
