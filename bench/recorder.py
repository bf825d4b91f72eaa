"""Benchmark of the MCAP recorder: throughput, CPU and loss at 20 kHz telemetry, SIGKILL loss.

Not a test: one run of each part on this machine, printed side by side.

1. writer: the pure McapRecorder (no DDS) writing the graph's message mix (a 400-sample
   telemetry block and 20 x 4 scalar messages, a flow command and a /clock per 20 ms
   chunk, as the sim publishes them): messages/s and MB/s it sustains on one core.
2. graph: `valve-twin up --record` at RTF 1 (the baseline valve on the dyno's 8 Hz sine,
   20 kHz telemetry) for --duration s: the recorder's CPU (share of one core from its
   first message), telemetry samples published vs recorded (loss), bytes per simulated
   second, what `valve-twin info` says.
3. SIGKILL: a publisher in this process sends the same mix at the same rates; the record
   process is SIGKILLed after --kill-after s; messages published before the kill vs
   messages recovered from the file; the loss against the chunk size.

    .venv/bin/python bench/recorder.py [--duration 60] [--kill-after 10] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from valve_twin.contract import (CLOCK, DIAGNOSTICS, FLOW_RATE, OUTPUT_RATE_HZ, ROSOUT,
                                 SCALAR_TOPICS, TELEMETRY)

REPO = Path(__file__).resolve().parents[1]
CHUNK_S = 0.02
RATE_HZ = OUTPUT_RATE_HZ


def _mix(k: int):
    """The messages of the k-th 20 ms chunk: (topic, ROS message)."""
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import Float64
    from valve_twin.nodes._convert import scalar_messages, stamp, telemetry_block
    n = int(CHUNK_S * RATE_HZ)
    t = k * CHUNK_S + np.arange(n) / RATE_HZ
    y = np.column_stack([np.sin(t) * 1e-3, np.cos(t), 1e5 + t])
    out = [(TELEMETRY, telemetry_block(t, y, np.full(n, 1e-3)))]
    for i in range(0, n, 20):
        for topic, msg in zip(SCALAR_TOPICS, scalar_messages(t[i], *y[i], 0.1), strict=True):
            out.append((topic, msg))
    out.append((FLOW_RATE, Float64(data=1e-3)))
    out.append((CLOCK, Clock(clock=stamp(t[-1]))))
    return out


def writer_throughput(seconds_sim: float = 20.0) -> dict:
    from rclpy.serialization import serialize_message
    from valve_twin.io.mcap_writer import ChannelSpec, McapRecorder
    from valve_twin.io.msg_definitions import schema_text
    from valve_twin.nodes.graph_topics import GRAPH_TOPICS
    chunks = int(seconds_sim / CHUNK_S)
    data = [[(topic, serialize_message(msg)) for topic, msg in _mix(k)] for k in range(50)]
    with tempfile.TemporaryDirectory() as tmp:
        rec = McapRecorder(Path(tmp) / 'w.mcap')
        for topic, spec in GRAPH_TOPICS.items():
            rec.add_channel(ChannelSpec(topic, spec.type_name, schema_text(spec.type_name)))
        start = time.process_time()
        for k in range(chunks):
            for topic, payload in data[k % 50]:
                rec.write(topic, payload, k, k)
        rec.close()
        cpu = time.process_time() - start
        size = sum(p.stat().st_size for p in rec.files)
    raw = sum(len(p) for block in data for _, p in block) * chunks / 50
    return {'messages': rec.messages, 'cpu_s': cpu, 'messages_per_s': rec.messages / cpu,
            'mb_per_s_in': raw / cpu / 1e6, 'file_bytes': size,
            'messages_per_sim_s': rec.messages / seconds_sim,
            'compression_ratio': raw / size}


def graph_run(duration: float) -> dict:
    from valve_twin.io.recording_info import summarize
    from valve_twin.nodes.graph_launcher import GraphOptions, launch_graph
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'graph.mcap'
        summary = launch_graph(GraphOptions(duration=duration, domain_id=71,
                                            record_args=['-p', f'path:="{path}"']))
        info = summarize(path)
    recorded = info['telemetry_gaps']['samples']
    sim_s = summary['sim_time_s']
    return {'duration_s': summary['duration_s'], 'rtf_achieved': summary['rtf_achieved'],
            'samples_published': summary['samples_published'], 'samples_recorded': recorded,
            'samples_lost': summary['samples_published'] - recorded,
            'telemetry_gaps': info['telemetry_gaps']['count'],
            'recorder_cpu_percent': float(summary['recorder'].get('cpu_percent', 'nan')),
            'recorder_messages': int(summary['recorder'].get('messages', '0')),
            'messages_per_s': info['messages'] / max(info['duration_s'], 1e-9),
            'bytes': info['size_bytes'], 'bytes_per_sim_s': info['size_bytes'] / sim_s,
            'integrity': info['integrity'], 'exit_codes': summary['exit_codes'],
            'topics': {t: v['count'] for t, v in info['topics'].items()}}


def sigkill_run(kill_after: float, chunk_size: int = 128 * 1024) -> dict:
    import rclpy
    from valve_twin.io.mcap_reader import RecordingReader
    from valve_twin.nodes.graph_topics import GRAPH_TOPICS, message_class
    domain = 72
    env = {**os.environ, 'ROS_DOMAIN_ID': str(domain)}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'killed.mcap'
        proc = subprocess.Popen([sys.executable, '-m', 'valve_twin.cli', 'record', str(path),
                                 '--chunk-size', str(chunk_size)], cwd=REPO, env=env,
                                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        ctx = rclpy.context.Context()
        rclpy.init(context=ctx, domain_id=domain)
        node = rclpy.create_node('bench_publisher', context=ctx)
        pubs = {t: node.create_publisher(message_class(s.type_name), t, s.qos)
                for t, s in GRAPH_TOPICS.items() if t not in (ROSOUT, DIAGNOSTICS)}
        deadline = time.monotonic() + 60
        while pubs[TELEMETRY].get_subscription_count() < 1 and \
                time.monotonic() < deadline:
            time.sleep(0.05)
        time.sleep(1.0)
        published, start, k = 0, time.monotonic(), 0
        while time.monotonic() - start < kill_after:
            for topic, msg in _mix(k):
                pubs[topic].publish(msg)
                published += 1
            k += 1
            time.sleep(max(0.0, start + k * CHUNK_S - time.monotonic()))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        node.destroy_node()
        rclpy.shutdown(context=ctx)
        reader = RecordingReader(path)
        recovered = sum(1 for m in reader.messages() if m.topic in pubs)
        size = path.stat().st_size
    per_chunk = chunk_size / (size / max(recovered, 1)) if recovered else float('nan')
    return {'published': published, 'recovered': recovered, 'lost': published - recovered,
            'integrity': reader.integrity, 'chunk_size': chunk_size,
            'messages_per_chunk_estimate': per_chunk, 'file_bytes': size}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--duration', type=float, default=60.0)
    parser.add_argument('--kill-after', type=float, default=10.0)
    parser.add_argument('--json', type=Path)
    args = parser.parse_args()
    results = {'writer': writer_throughput()}
    w = results['writer']
    print(f"writer (no DDS): {w['messages_per_s']:.0f} messages/s, {w['mb_per_s_in']:.1f} MB/s "
          f"of CDR in, one core; the graph's mix is {w['messages_per_sim_s']:.0f} messages per "
          f"sim s, so {w['messages_per_s'] / w['messages_per_sim_s']:.1f}x real time; zstd "
          f"{w['compression_ratio']:.2f}:1", flush=True)
    results['graph'] = g = graph_run(args.duration)
    print(f"graph, RTF 1, {g['duration_s']:.1f} s: recorder {g['recorder_cpu_percent']:.1f} % of "
          f"one core, {g['messages_per_s']:.0f} messages/s; telemetry {g['samples_published']} "
          f"published, {g['samples_recorded']} recorded, lost {g['samples_lost']}, gaps "
          f"{g['telemetry_gaps']}; {g['bytes_per_sim_s'] / 1e6:.2f} MB per sim s; "
          f"{g['integrity']}; exit codes {g['exit_codes']}", flush=True)
    results['sigkill'] = k = sigkill_run(args.kill_after)
    print(f"SIGKILL after {args.kill_after:g} s: {k['published']} published, {k['recovered']} "
          f"recovered ({k['integrity']}), lost {k['lost']} (one {k['chunk_size'] // 1024} KiB "
          f"chunk holds ~{k['messages_per_chunk_estimate']:.0f} messages)", flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == '__main__':
    main()
