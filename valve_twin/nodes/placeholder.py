"""Entry points of the ament executables whose nodes do not exist yet.

Each answers --help with what it will do and otherwise exits with status 2 and a clear
"not implemented yet". Replaced one by one as the nodes land.
"""

from __future__ import annotations

import sys

NODES = {
    'viz': 'viz node: streams telemetry into a Rerun viewer',
}


def _run(name: str, argv: list[str]) -> int:
    if any(a in ('-h', '--help') for a in argv):
        print(f'usage: ros2 run valve_twin {name} [--ros-args ...]\n\n{NODES[name]}.\n'
              'Status: not implemented yet (see the project issues).')
        return 0
    print(f'valve_twin {name}: not implemented yet ({NODES[name]})', file=sys.stderr)
    return 2


def viz() -> int:
    return _run('viz', sys.argv[1:])
