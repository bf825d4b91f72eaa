"""`valve-twin record PATH`: run the record node until Ctrl-C/SIGTERM; PATH is a rosbag2 bag
directory (PATH/PATH_0.mcap, ..., metadata.yaml), or one bare file if it ends in .mcap."""

from __future__ import annotations

import argparse

from valve_twin.cli import _checks
from valve_twin.cli._node_args import node_argv
from valve_twin.io.log_config import RecordConfig

HELP = "record the graph's topics to a rosbag2 bag of MCAP files until Ctrl-C"
NODE = True           # accepts a trailing --ros-args ... for the node


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('path', help='the bag directory to create, as ros2 bag record -o '
                        'makes it (PATH/NAME_0.mcap, NAME_1.mcap when split, metadata.yaml); '
                        'a PATH ending in .mcap is one bare MCAP file instead; never '
                        'overwritten')
    parser.add_argument('--topics', help='comma-separated topics (default: the whole graph)')
    parser.add_argument('--split-size', type=float, metavar='BYTES',
                        help='start the next file NAME_<n>.mcap after this many bytes')
    parser.add_argument('--split-duration', type=float, metavar='S',
                        help='start the next file after this much recorded time')
    parser.add_argument('--chunk-size', type=float, metavar='BYTES',
                        help=f'chunk size (default {RecordConfig().chunk_size:.0f})')
    parser.add_argument('--compression', choices=('zstd', 'lz4', 'none'))
    parser.add_argument('--sim-time', action='store_true',
                        help="log times on the sim's /clock instead of wall time, as ros2 bag "
                        'record --use-sim-time does')


def run(args: argparse.Namespace) -> int:
    items = {'path': args.path, 'topics': args.topics, 'split_size': args.split_size,
             'split_duration': args.split_duration, 'chunk_size': args.chunk_size,
             'compression': args.compression}
    items = {k: v for k, v in items.items() if v is not None}
    config = RecordConfig().replace(**items)              # refuse bad values here
    _checks.topic_list(args.topics, '--topics')
    _checks.new_recording(args.path, 'recording',        # the node would refuse it later
                          split=config.split_size > 0 or config.split_duration > 0)
    from valve_twin.nodes.record_node import main
    if args.sim_time:
        items['use_sim_time'] = True
    return main(node_argv('valve-twin record', items, args.ros_args))
