"""Benchmark of the replay node's timing: arrival times of played messages against their log times.

Not a test. A recording of 100 Hz flow commands (10 s) is played by `valve-twin replay`
into a listener in this process; reported: the played span against the recorded 10 s,
and the largest offset of an arrival from its log time (both relative to the first).

    .venv/bin/python bench/replay_timing.py [--seconds 10] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / 'tests'))
sys.path.insert(0, str(REPO / 'tests' / 'nodes'))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--seconds', type=float, default=10.0)
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Float64
    from test_record_replay import write_command_recording
    from valve_twin.nodes.graph_topics import COMMAND_QOS, FLOW_RATE
    count = int(args.seconds * 100) + 1
    domain = 150 + os.getpid() % 50
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'commands.mcap'
        write_command_recording(path, count, 0.01)
        ctx = rclpy.context.Context()
        rclpy.init(context=ctx, domain_id=domain)
        node = rclpy.create_node('timing_listener', context=ctx)
        arrivals = []
        node.create_subscription(Float64, FLOW_RATE,
                                 lambda m: arrivals.append((m.data, time.monotonic())),
                                 COMMAND_QOS)
        executor = SingleThreadedExecutor(context=ctx)
        executor.add_node(node)
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        proc = subprocess.Popen([sys.executable, '-m', 'valve_twin.cli', 'replay', str(path),
                                 '--wait-subscribers', '1'], cwd=REPO, env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        while proc.poll() is None or len(arrivals) < count:
            executor.spin_once(timeout_sec=0.01)
            if proc.poll() is not None and len(arrivals) < count:
                for _ in range(100):
                    executor.spin_once(timeout_sec=0.01)
                break
        node.destroy_node()
        rclpy.shutdown(context=ctx)
    index, wall = np.array(arrivals).T
    offsets = (wall - wall[0]) - (index - index[0]) * 0.01
    row = {'messages': int(index.size), 'recorded_span_s': (count - 1) * 0.01,
           'played_span_s': float(wall[-1] - wall[0]),
           'span_error_percent': float(100 * ((wall[-1] - wall[0]) / ((count - 1) * 0.01) - 1)),
           'max_offset_ms': float(np.max(np.abs(offsets)) * 1e3),
           'p99_offset_ms': float(np.percentile(np.abs(offsets), 99) * 1e3)}
    print(f'replay of {row["messages"]} messages over {row["recorded_span_s"]:.2f} s: played '
          f'over {row["played_span_s"]:.3f} s ({row["span_error_percent"]:+.2f} %), offsets '
          f'p99 {row["p99_offset_ms"]:.1f} ms, max {row["max_offset_ms"]:.1f} ms')
    if args.json:
        args.json.write_text(json.dumps(row, indent=2))


if __name__ == '__main__':
    main()
