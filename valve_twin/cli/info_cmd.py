"""`valve-twin info PATH`: what a recording (a bag directory or an MCAP file) holds and
whether it is intact."""

from __future__ import annotations

import argparse

from valve_twin.cli._common import add_json_option, emit_json

HELP = 'summarise a recording (bag or .mcap): topics, counts, rates, gaps, integrity'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('path', help='the recording: a bag directory, a .mcap file (the '
                        'first of a split: the whole split), or the base name of a split')
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    from valve_twin.cli import _checks
    _checks.nonempty_path(args.path, 'recording')
    from valve_twin.io.recording_info import summarize
    info = summarize(args.path)
    if args.json:
        emit_json(info)
        return 0
    print(f'{info["path"]}: {info["integrity"]}, {info["messages"]} messages, '
          f'{info["duration_s"]:.3f} s, {info["size_bytes"] / 1e6:.2f} MB in '
          f'{len(info["files"])} file(s), {info["chunks"]} chunks, profile '
          f'{info["profile"] or "-"}')
    bag = info['bag']
    if bag is not None:
        print(f'  bag {bag["directory"]}: ' + (
            f'{bag["storage_identifier"]}, metadata version {bag["version"]}, '
            f'{bag["message_count"]} messages stated' if bag['metadata']
            else 'no readable metadata.yaml'))
    for problem in info['problems']:
        print(f'  problem: {problem}')
    print(f'  {"topic":24} {"type":38} {"count":>8} {"rate Hz":>10}')
    for topic, entry in info['topics'].items():
        print(f'  {topic:24} {entry["type"]:38} {entry["count"]:8d} {entry["rate_hz"]:10.1f}')
    gaps = info['telemetry_gaps']
    if gaps['samples']:
        sim = info['sim_time_s']
        print(f'  telemetry: {gaps["samples"]} samples, sim time {sim[0]:.4f}-{sim[1]:.4f} s, '
              f'{gaps["count"]} gaps ({gaps["samples_missing"]} samples missing), '
              f'{gaps["restarts"]} restarts')
    return 0
