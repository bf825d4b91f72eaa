"""`valve-twin up`: start the ROS graph (sim, dyno, monitor) as processes; a run summary."""

from __future__ import annotations

import argparse
import math

from valve_twin.contract import NODE_DYNO, node_names, RECOMPUTED_ON_REPLAY
from valve_twin.cli._common import add_json_option, emit_json
from valve_twin.cli._node_args import ros_params
from valve_twin.core.params import field_names, parse_assignments, parse_value
from valve_twin.core.run_config import DynoConfig, SimConfig
from valve_twin.errors import ParameterError, ValveTwinError
from valve_twin.io.log_config import RecordConfig, ReplayConfig
from valve_twin.io.mcap_reader import recording_files
from valve_twin.monitor.config import MonitorConfig

REPLAY_EXCLUDES = ','.join(RECOMPUTED_ON_REPLAY)      # what the live monitor recomputes
HELP = 'start the graph (sim, dyno, monitor) as separate processes; Ctrl-C stops it cleanly'


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--duration', type=float, metavar='S',
                        help='stop after this many wall seconds (default: run until Ctrl-C)')
    parser.add_argument('--rtf', type=float, metavar='X',
                        help='real-time factor of the sim (0: as fast as possible)')
    parser.add_argument('--profile', choices=DynoConfig.__dataclass_fields__['profile']
                        .metadata['choices'], help='dyno profile (default: 8 Hz sine)')
    parser.add_argument('--dyno-set', metavar='NAME=VALUE', action='append', default=[],
                        help='a dyno parameter (SI units), repeatable')
    parser.add_argument('--monitor-set', metavar='NAME=VALUE', action='append', default=[],
                        help='a chatter-detector parameter (MonitorConfig); repeatable')
    parser.add_argument('--set', metavar='NAME=VALUE', action='append', default=[],
                        help='a model or sim parameter (SI units), repeatable')
    parser.add_argument('--params', metavar='FILE',
                        help='ROS params file passed to every node (--params-file)')
    parser.add_argument('--record', metavar='PATH',
                        help='record every topic to this rosbag2 bag directory (a PATH '
                        'ending in .mcap: one MCAP file)')
    parser.add_argument('--replay', metavar='PATH',
                        help='play this recording (bag or .mcap) instead of running sim and '
                        'dyno (the monitor recomputes /valve/chatter, /valve/stability_margin '
                        'and /diagnostics)')
    parser.add_argument('--replay-rate', type=float, metavar='X', help='playback speed')
    parser.add_argument('--rerun', default='none', metavar='SINK',
                        help='start the viz node: save:PATH.rrd, spawn, connect[:URL], '
                        'serve[:PORT] (127.0.0.1) or none (default)')
    parser.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID of the graph (0-232)')
    parser.add_argument('--namespace', metavar='NS',
                        help="the twin's namespace (e.g. /damper/compression): its topics, "
                        'its /clock and its status names are its own, so twins in other '
                        'namespaces share the graph without cross-talk'),
    parser.add_argument('--twin', action='append', metavar='NS', default=[],
                        help='run a twin in namespace NS (repeat for several in one graph, '
                        'each with the other options; one summary of all)'),
    parser.add_argument('--network', action='store_true', default=None,
                        help='DDS on every interface, discovery over the subnet (default: '
                        'loopback only; also VALVE_TWIN_NETWORK=1)')
    add_json_option(parser)


def run(args: argparse.Namespace) -> int:
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ParameterError(f'--duration = {args.duration} s must be positive')
    from valve_twin.cli._up_checks import check_up
    if args.twin:
        from valve_twin.cli._twins import check_twins
        check_twins(args.twin, args)
    from_file = check_up(args, args.twin)            # paths, ids, the params file
    record_args = replay_args = None
    if args.record:
        RecordConfig().replace(path=args.record)
        record_args = ros_params({'path': args.record})
    if args.replay:
        items = {'path': args.replay, 'exclude': REPLAY_EXCLUDES}   # (the launcher adds
        # what the replay waits for: its graph's own subscribers)
        if args.replay_rate is not None:
            items['rate'] = args.replay_rate
        ReplayConfig().replace(**items)
        recording_files(args.replay)                 # refuse a missing file here
        replay_args = ros_params(items)
    viz_args = None
    if args.rerun != 'none':
        from valve_twin.io.log_config import VizConfig
        VizConfig().replace(sink=args.rerun)          # refuse a bad sink here
        viz_args = ros_params({'sink': args.rerun})
    sim_items = _split(args.set, SimConfig)
    _validate(sim_items)
    wait_nodes = node_names(sim_items.pop('wait_nodes', ''))   # besides the graph's own
    if args.rtf is not None:
        sim_items['real_time_factor'] = SimConfig().replace(real_time_factor=args.rtf) \
            .real_time_factor
    dyno_items = _split(args.dyno_set, DynoConfig, model=False)
    if args.profile:
        dyno_items['profile'] = args.profile
    DynoConfig().replace(**{k: v for k, v in dyno_items.items()})      # validate early
    if not args.replay:                              # the profile the dyno will build
        from valve_twin.io.profile_files import profile_from_config
        profile_from_config(DynoConfig().replace(**{**from_file.get(NODE_DYNO, {}),
                                                    **dyno_items}))
    monitor_items = _split(args.monitor_set, MonitorConfig, model=False)
    MonitorConfig().replace(**monitor_items)                           # validate early
    model_items = {k: v for k, v in sim_items.items() if k not in field_names(SimConfig)}
    common = ['--params-file', args.params] if args.params else []
    if args.twin:
        return _run_twins(args)
    from valve_twin.nodes.graph_launcher import GraphOptions, launch_graph
    output_rate = float(sim_items.get('output_rate', SimConfig().output_rate))
    summary = launch_graph(GraphOptions(
        duration=args.duration, sim_args=common + ros_params(sim_items),
        dyno_args=common + ros_params(dyno_items), output_rate=output_rate,
        monitor_args=common + ros_params({**model_items, **monitor_items}),
        domain_id=args.domain_id, record_args=record_args, replay_args=replay_args,
        viz_args=viz_args, network=args.network, namespace=args.namespace or '',
        wait_nodes=wait_nodes))
    if args.record:
        summary['files'] = [str(p) for p in _recorded(args.record)]
    if args.rerun.startswith('save:'):
        summary['files'].append(args.rerun[len('save:'):])
    # a node that stopped when asked and then hung in Fast DDS's teardown (ended by its
    # watchdog, `_spin.run_node`) did its work: reported, not a failure
    failed = bool(summary['crashed']) or any(
        rc != 0 and name not in summary['cleanup_timeouts']
        for name, rc in summary['exit_codes'].items())
    if args.json:
        emit_json(summary)
    else:
        print(f'ran {summary["duration_s"]:.2f} s wall, sim time {summary["sim_time_s"]:.3f} s, '
              f'achieved RTF {summary["rtf_achieved"]:.3f}; telemetry: '
              f'{summary["samples_received"]} samples received, {summary["samples_lost"]} '
              f'lost, {summary["telemetry_gaps"]} gaps; rejected commands '
              f'{summary["rejected_commands"]}; chatter alarms {len(summary["alarms"])}, '
              f'warnings {sum(w["active"] for w in summary["warnings"])}; '
              f'exit codes {summary["exit_codes"]}'
              + (f' (clean-up timed out: {", ".join(summary["cleanup_timeouts"])})'
                 if summary['cleanup_timeouts'] else ''))
        recorder = summary.get('recorder') or {}
        if recorder:
            print(f'recorder: {recorder.get("messages", "?")} messages; telemetry '
                  f'{recorder.get("telemetry_samples_lost", "?")} samples lost in '
                  f'{recorder.get("telemetry_gaps", "?")} gaps')
        print(_stop_reason(summary))
    return 1 if failed else 0


def _run_twins(args: argparse.Namespace) -> int:
    from valve_twin.cli._twins import run_twins
    summary, failed = run_twins(args.twin, args.raw_argv[1:])
    if args.json:
        emit_json(summary)
        return 1 if failed else 0
    for ns, twin in summary['twins'].items():
        if 'samples_received' not in twin:
            print(f'{ns}: {twin.get("stopped_by")}')
            continue
        print(f'{ns}: sim time {twin["sim_time_s"]:.3f} s, achieved RTF '
              f'{twin["rtf_achieved"]:.3f}; telemetry: {twin["samples_received"]} samples, '
              f'{twin["samples_lost"]} lost; chatter alarms {len(twin["alarms"])}; '
              f'{_stop_reason(twin)}')
    return 1 if failed else 0


def _stop_reason(summary: dict) -> str:
    """Why the run stopped, and which process failed with what exit code."""
    reason = {'duration': 'the duration elapsed', 'end of replay': 'the replay ended',
              'crash': 'a process ended', 'startup timeout': 'start-up timed out',
              'compile failed': 'compiling failed'}.get(summary['stopped_by'],
                                                         summary['stopped_by'])
    text = f'stopped: {reason}'
    crashed = summary.get('crashed') or {}
    if crashed:
        text += '; ' + ', '.join(
            f'{name} exited with code {what}' if isinstance(what, int) else f'{name}: {what}'
            for name, what in crashed.items())
    failed = [f'{n} ({rc})' for n, rc in summary['exit_codes'].items()
              if rc != 0 and n not in summary['cleanup_timeouts'] and n not in crashed]
    if failed:
        text += '; not clean at stop: ' + ', '.join(failed)
    return text


def _recorded(path: str) -> list:
    try:
        return recording_files(path)
    except ValveTwinError:
        return []


def _validate(sim_items: dict) -> None:
    """Refuse invalid model or sim parameters before any process starts."""
    from valve_twin.core.params import field_names, ValveParams
    config = {k: v for k, v in sim_items.items() if k in field_names(SimConfig)}
    SimConfig().replace(**config)
    ValveParams().replace(**{k: v for k, v in sim_items.items() if k not in config})


def _split(items: list[str], cls, model: bool = True) -> dict:
    """Parse NAME=VALUE items for a node: model parameters and fields of cls."""
    from valve_twin.core.params import field_names
    out = {}
    config_names = set(field_names(cls))
    for item in items:
        name, sep, value = item.partition('=')
        if not sep:
            raise ParameterError(f'expected name=value, got {item!r}')
        if name in config_names:
            out[name] = parse_value(name, value, cls)
        elif model:
            out.update(parse_assignments([item]))
        else:
            raise ParameterError(f'unknown {cls.__name__} parameter {name!r}')
    return out
