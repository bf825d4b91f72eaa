"""`valve-twin up`: the graph as separate OS processes, like a launch file, plus an observer.

First compiles (or loads from numba's cache) what the nodes compile, in processes of its
own (`_compile`, a line of progress on stderr each), so that no node compiles while the
graph waits for it; the start-up timeout counts from then. Then starts the sim, dyno and
monitor nodes (and the recorder; or a replay instead of sim and dyno) as child processes,
each in a session of its own (a terminal's Ctrl-C reaches the launcher only, which stops
them in order), all with the DDS settings of `_dds` (loopback only unless asked), watches
/valve/telemetry, /valve/chatter and /diagnostics from this process, and on SIGINT/SIGTERM
stops every child cleanly (sources first, then the monitor, then the recorder and viewer:
SIGINT, then SIGTERM, then SIGKILL); returns a run summary.
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile
from rclpy.signals import SignalHandlerOptions

from diagnostic_msgs.msg import DiagnosticArray
from std_msgs.msg import Bool, Float64MultiArray

from valve_twin.contract import (CLOCK, in_namespace, LOCK_KEYS, NODE_MONITOR, NODE_RECORD,
                                 NODE_VIZ, OUTPUT_RATE_HZ, status_name,
                                 STATUS_MONITOR, STATUS_RECORD, STATUS_SIM, STATUS_VIZ)
from valve_twin.io.telemetry import latencies, TelemetryCounter
from valve_twin.nodes import _dds
from valve_twin.nodes._convert import telemetry_array
from valve_twin.nodes._spin import cleanup_timed_out
from valve_twin.nodes.graph_topics import (ALARM_QOS, CHATTER, DEFAULT_QOS, DIAGNOSTICS,
                                           TELEMETRY, TELEMETRY_QOS)

STOP_GRACE_S = 10.0           # [s] of SIGINTs before SIGTERM
STOP_REPEAT_S = 0.5           # [s] between two SIGINTs to a child that has not stopped
STARTUP_TIMEOUT_S = 120.0     # [s] after compiling: the first telemetry must arrive by then
STOP_ORDER = (('replay', 'dyno', 'sim'), ('monitor',), ('record', 'viz'))   # sinks last
OBSERVER = 'valve_twin_up'    # the launcher's own node: it counts the telemetry it receives
DRAIN_QUIET_S = 0.3           # [s] without a message: the observer has read what was sent
DRAIN_MAX_S = 10.0            # [s] at most spent reading what is still in flight at the end
SINKS = {'monitor': NODE_MONITOR, 'record': NODE_RECORD, 'viz': NODE_VIZ}


@dataclasses.dataclass
class GraphOptions:
    """What `up` starts: run time, node arguments, environment."""

    duration: float | None = None  #: wall s from the first telemetry; None: until a signal
    sim_args: list[str] = dataclasses.field(default_factory=list)    #: after --ros-args
    dyno_args: list[str] = dataclasses.field(default_factory=list)
    monitor_args: list[str] = dataclasses.field(default_factory=list)
    output_rate: float = OUTPUT_RATE_HZ
    domain_id: int | None = None
    record_args: list[str] | None = None    #: start the recorder with these --ros-args
    replay_args: list[str] | None = None    #: replay instead of sim + dyno, these args
    viz_args: list[str] | None = None       #: start the viz node with these --ros-args
    network: bool | None = None             #: DDS beyond loopback; None: VALVE_TWIN_NETWORK
    namespace: str = ''                     #: the twin's namespace ('': the root)
    wait_nodes: tuple[str, ...] = ()        #: more nodes the source holds t = 0 for


def _die_with_parent(sig: int = signal.SIGTERM) -> None:
    """In the child: get sig when the launcher dies, even by SIGKILL (Linux prctl)."""
    try:
        import ctypes
        ctypes.CDLL('libc.so.6', use_errno=True).prctl(1, sig)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass


def _start_node_process() -> None:
    """In the child, before exec: SIGTERM when the launcher dies; SIGINT ignored until
    `_child` installs its handlers (a KeyboardInterrupt while the interpreter imports its
    site module is a fatal error: exit 1 and a stack; `_stop` repeats its SIGINT)."""
    _die_with_parent()
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def namespace_args(namespace: str, module: str) -> list[str]:
    """--ros-args that put a node in the twin's namespace; all but the sim (which
    publishes it) take their sim time from the twin's own clock there."""
    if not namespace.strip('/'):
        return []
    args = ['-r', f'__ns:=/{namespace.strip("/")}']
    if module != 'sim_node':
        args += ['-r', f'{CLOCK}:={in_namespace(CLOCK, namespace)}']
    return args


def _child(module: str, ros_args: list[str], env: dict[str, str],
           namespace: str = '') -> subprocess.Popen:
    """A node process in a session of its own: a signal to the terminal's (the launcher's)
    process group reaches the launcher only, which then stops its children in order."""
    cmd = [sys.executable, '-m', 'valve_twin.nodes._child', module, '--ros-args',
           *namespace_args(namespace, module), *ros_args]
    return subprocess.Popen(cmd, env=env, preexec_fn=_start_node_process,
                            start_new_session=True)


def _compile_first(parts: list[str], env: dict[str, str], stop: dict) -> dict[str, int]:
    """Compile (or load) the nodes' numba code, one process per part, until done or a stop
    signal (then SIGKILL: numba's cache keeps what was finished, `_compile`); exit codes."""
    procs = {part: subprocess.Popen(
        [sys.executable, '-m', 'valve_twin.nodes._compile', part], env=env,
        preexec_fn=lambda: _die_with_parent(signal.SIGKILL), start_new_session=True)
        for part in parts}
    try:
        while stop['signal'] is None and any(p.poll() is None for p in procs.values()):
            time.sleep(0.05)
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                proc.kill()
    return {part: proc.wait() for part, proc in procs.items()}


def _stop_in_order(procs: dict[str, subprocess.Popen]) -> dict[str, int]:
    """Stop the sources, then the monitor, then the sinks (they have everything by then)."""
    codes = {}
    for group in STOP_ORDER:
        codes.update(_stop({n: p for n, p in procs.items() if n in group}))
    codes.update(_stop({n: p for n, p in procs.items() if n not in codes}))
    return codes


def _stop(procs: dict[str, subprocess.Popen]) -> dict[str, int]:
    """SIGINT, repeated every STOP_REPEAT_S for STOP_GRACE_S (a child still starting its
    interpreter ignores it, `_child`: the next one finds its handlers), then SIGTERM and,
    2 s later, SIGKILL."""
    deadline = time.monotonic() + STOP_GRACE_S
    while time.monotonic() < deadline:
        running = [p for p in procs.values() if p.poll() is None]
        if not running:
            break
        for proc in running:
            proc.send_signal(signal.SIGINT)
        until = min(deadline, time.monotonic() + STOP_REPEAT_S)
        while time.monotonic() < until and any(p.poll() is None for p in running):
            time.sleep(0.02)
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for proc in procs.values():
            try:
                proc.wait(timeout=max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                proc.send_signal(sig)
        deadline = time.monotonic() + 2.0
    return {name: proc.wait() for name, proc in procs.items()}


def _cpu_seconds(procs: dict[str, subprocess.Popen]) -> dict[str, float]:
    """User + system CPU seconds of each running child (psutil)."""
    import psutil
    out = {}
    for name, proc in procs.items():
        try:
            times = psutil.Process(proc.pid).cpu_times()
            out[name] = times.user + times.system
        except psutil.Error:
            out[name] = float('nan')
    return out


def launch_graph(options: GraphOptions) -> dict:
    """Run the graph until options.duration elapses or a signal arrives; the summary."""
    _dds.apply(options.network)                  # the children's and the observer's
    env = dict(os.environ)
    if options.domain_id is not None:
        env['ROS_DOMAIN_ID'] = str(options.domain_id)
    stop = {'signal': None}

    def on_signal(signum, _frame):
        stop['signal'] = signum

    old = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    t_compile = time.monotonic()
    try:
        compile_codes = _compile_first(['sim', 'monitor'], env, stop)   # (the monitor's
        # forecast runs the sim's integrator too)
    except BaseException:
        for s, handler in old.items():
            signal.signal(s, handler)
        raise
    compile_s = time.monotonic() - t_compile
    compiled = stop['signal'] is None and not any(compile_codes.values())
    crashed = None if compiled or stop['signal'] is not None else \
        {f'compile {part}': rc for part, rc in compile_codes.items() if rc}
    counter = TelemetryCounter(options.output_rate)
    ns = options.namespace
    names = {n: status_name(st, ns) for n, st in (('sim', STATUS_SIM), ('monitor', STATUS_MONITOR),
                                                  ('record', STATUS_RECORD), ('viz', STATUS_VIZ))}
    last_diag: dict[str, dict[str, str]] = {}
    ctx = rclpy.context.Context()
    rclpy.init(context=ctx, domain_id=options.domain_id,
               signal_handler_options=SignalHandlerOptions.NO)
    observer = rclpy.create_node(OBSERVER, namespace=ns or '/', context=ctx)
    heard = {'last': time.monotonic()}         # when the observer last got telemetry

    def on_telemetry(msg: Float64MultiArray) -> None:
        heard['last'] = time.monotonic()
        counter.add(telemetry_array(msg), heard['last'])

    observer.create_subscription(Float64MultiArray, in_namespace(TELEMETRY, ns), on_telemetry,
                                 TELEMETRY_QOS)

    exact: list[dict] = []                      # alarm changes at the monitor's sim times
    warnings: list[dict] = []                   # its predictive warning's changes

    def on_diag(msg: DiagnosticArray) -> None:
        for status in msg.status:
            values = {kv.key: kv.value for kv in status.values}
            last_diag[status.name] = values
            t = values.get('last_alarm_change_sim_time')
            if status.name == names['monitor'] and t is not None and \
                    (not exact or float(t) != exact[-1]['sim_time_s']):
                exact.append({'active': values.get('alarm') == 'true', 'sim_time_s': float(t),
                              'wall_s': time.monotonic() - started})
            t = values.get('last_warning_change_sim_time')
            if status.name == names['monitor'] and t is not None and \
                    (not warnings or float(t) != warnings[-1]['sim_time_s']):
                onset = float(values.get('warning_onset_sim_time', 'nan'))
                warnings.append({'active': values.get('warning') == 'true',
                                 'sim_time_s': float(t),
                                 'onset_sim_time_s': onset if math.isfinite(onset) else None,
                                 'wall_s': time.monotonic() - started})

    observer.create_subscription(DiagnosticArray, DIAGNOSTICS, on_diag, DEFAULT_QOS)
    alarms: list[dict] = []

    alarm_ready = {'seen': False}               # the monitor is up (its latched state)

    def on_alarm(msg: Bool) -> None:
        alarm_ready['seen'] = True
        if alarms or msg.data:                    # the latched initial False is no event
            alarms.append({'active': bool(msg.data), 'sim_time_s': counter.t_last,
                           'wall_s': time.monotonic() - started})

    observer.create_subscription(Bool, in_namespace(CHATTER, ns), on_alarm,
                                 QoSProfile(depth=100, durability=ALARM_QOS.durability,
                                            reliability=ALARM_QOS.reliability))
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(observer)
    procs = {}
    if compiled:
        procs['monitor'] = _child('monitor_node', options.monitor_args, env, ns)
        if options.record_args is not None:
            procs['record'] = _child('record_node', options.record_args, env, ns)
        if options.viz_args is not None:
            procs['viz'] = _child('viz_node', options.viz_args, env, ns)
    # the source holds t = 0 until the graph's own subscribers listen, by name (a count
    # is met early by a subscriber from outside, a recorder started before the graph)
    listeners = [OBSERVER] + [SINKS[part] for part in SINKS if part in procs] + \
        list(options.wait_nodes)          # (relative ones: in the source's, the twin's, namespace)
    wait = ['-p', f'wait_subscribers:={float(len(listeners))}',
            '-p', f'wait_nodes:={",".join(listeners)}']
    if compiled and options.replay_args is None:
        procs['sim'] = _child('sim_node', options.sim_args + wait +
                              ['-p', 'wait_commands:=1.0'], env, ns)
        procs['dyno'] = _child('dyno_node', options.dyno_args, env, ns)
    started = time.monotonic()
    replay_pending = compiled and options.replay_args is not None
    finished_replay = False
    wall0 = None
    timed_out = False
    cpu_at_start: dict[str, float] = {}       # CPU s of each child when the graph ran
    try:
        while compiled and stop['signal'] is None:
            now = time.monotonic()
            if replay_pending and (alarm_ready['seen'] or now - started > STARTUP_TIMEOUT_S):
                procs['replay'] = _child('replay_node', options.replay_args + wait, env, ns)
                replay_pending = False
            if wall0 is None and counter.received:
                wall0 = now                       # the graph runs: the duration starts
                cpu_at_start = _cpu_seconds(procs)
            if wall0 is None and now - started > STARTUP_TIMEOUT_S:
                crashed = {'sim': f'no telemetry within {STARTUP_TIMEOUT_S:.0f} s of the start'}
                timed_out = True
                break
            if options.duration is not None and wall0 is not None and \
                    now - wall0 >= options.duration:
                break
            finished = {n: p.poll() for n, p in procs.items() if p.poll() is not None}
            if finished == {'replay': 0}:
                finished_replay = True
                break
            if finished:
                crashed = finished
                break
            executor.spin_once(timeout_sec=0.05)
        wall = time.monotonic() - (wall0 if wall0 is not None else started) if compiled \
            else 0.0
        cpu = _cpu_seconds(procs)
        cpu_running = {n: c - cpu_at_start.get(n, 0.0) for n, c in cpu.items()} \
            if cpu_at_start else {}
        codes = _stop_in_order(procs)
        drain0 = time.monotonic()                  # read what is still queued or in flight
        while compiled and time.monotonic() - drain0 < DRAIN_MAX_S and \
                time.monotonic() - max(heard['last'], drain0) < DRAIN_QUIET_S:
            executor.spin_once(timeout_sec=0.05)
    finally:
        _stop(procs)                              # never leave a child behind
        observer.destroy_node()
        rclpy.try_shutdown(context=ctx)
        for s, handler in old.items():
            signal.signal(s, handler)
    timing = last_diag.get(names['sim'], {})
    chatter = last_diag.get(names['monitor'], {})
    if exact:                 # the monitor publishes its figures at once on every change
        alarms = exact        # (the Bool topic only has the observer's sim time)
    lock = [float(timing.get(k, 'nan')) for k in LOCK_KEYS]
    lat = latencies(counter.arrivals, *lock) if all(np.isfinite(lock)) else np.zeros(0)
    sim_span = (counter.t_last - counter.t_first) if counter.t_first is not None else 0.0
    return {
        'duration_s': wall,
        'rtf_achieved': float(timing.get('achieved_rtf', 'nan')),
        'sim_time_s': counter.t_last or 0.0,
        'observed_rtf': sim_span / wall if wall > 0 else 0.0,
        'samples_published': max(int(float(timing.get('samples_published', '0'))),
                                 counter.received),
        'samples_received': counter.received,
        'samples_lost': counter.lost,
        'telemetry_gaps': counter.gaps,
        'rejected_commands': int(float(timing.get('rejected_commands', '0'))),
        'overruns': int(float(timing.get('overruns', '0'))),
        'latency_ms': ({'p50': float(np.percentile(lat, 50)) * 1e3,
                        'p99': float(np.percentile(lat, 99)) * 1e3,
                        'max': float(lat.max()) * 1e3} if lat.size else None),
        'cpu_s': cpu,
        'cpu_percent_running': {n: 100.0 * c / wall for n, c in cpu_running.items()}
        if wall > 0 else {},
        'alarms': alarms,
        'warnings': warnings,
        'monitor': chatter,
        'recorder': last_diag.get(names['record'], {}),
        'viz': last_diag.get(names['viz'], {}),
        'files': [],
        'exit_codes': codes,
        'cleanup_timeouts': sorted(n for n, rc in codes.items() if cleanup_timed_out(rc)),
        'crashed': crashed,
        'compile_s': compile_s,
        'compile_exit_codes': compile_codes,
        'stopped_by': (signal.Signals(stop['signal']).name if stop['signal'] else
                       'end of replay' if finished_replay else
                       'compile failed' if not compiled else
                       'startup timeout' if timed_out else
                       'crash' if crashed else 'duration'),
    }
