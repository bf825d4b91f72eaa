"""`valve-twin replay PATH`: play a recording (a bag directory or an MCAP file) back into
the graph."""

from __future__ import annotations

import argparse

from valve_twin.cli import _checks
from valve_twin.cli._node_args import node_argv
from valve_twin.io.log_config import ReplayConfig

HELP = 'play a recording (bag or .mcap) back into the graph with its original timing'
NODE = True


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('path', help='the recording: a bag directory, a .mcap file (the '
                        'first of a split: the whole split), or the base name of a split')
    parser.add_argument('--rate', type=float, help='playback speed (default 1)')
    parser.add_argument('--start', type=float, metavar='S',
                        help='skip the first S seconds of the recording')
    parser.add_argument('--loop', action='store_true', help='play again and again')
    parser.add_argument('--topics', help='comma-separated topics to play (default: all)')
    parser.add_argument('--exclude', help='comma-separated topics not to play')
    parser.add_argument('--no-clock', action='store_true', help='do not publish /clock')
    parser.add_argument('--delay', type=float, metavar='S',
                        help='wait before the first message (default 1 s)')
    parser.add_argument('--wait-subscribers', type=int, metavar='N',
                        help='then wait until N subscribers match on /valve/telemetry')


def run(args: argparse.Namespace) -> int:
    items = {'path': args.path, 'rate': args.rate, 'start': args.start,
             'topics': args.topics, 'exclude': args.exclude, 'delay': args.delay,
             'wait_subscribers': (float(args.wait_subscribers)
                                  if args.wait_subscribers is not None else None),
             'loop': 'true' if args.loop else None, 'clock': 'false' if args.no_clock else None}
    items = {k: v for k, v in items.items() if v is not None}
    ReplayConfig().replace(**items)
    _checks.topic_list(args.topics, '--topics')
    _checks.topic_list(args.exclude, '--exclude')
    _checks.recording(args.path, 'recording')
    from valve_twin.nodes.replay_node import main
    return main(node_argv('valve-twin replay', items, args.ros_args))
