"""The graph's contract in one place: topic names, the telemetry layout, rates, status names.

The names are those of a twin in the root namespace; `in_namespace` and `status_name` give
them for a twin in another (`relative` is what its nodes create them with).

Pure module (no imports): nodes, io, studies, bench and tests import these names instead
of writing them out. QoS profiles and message classes, which need rclpy, live beside
the names in `valve_twin.nodes.graph_topics`; docs/topics.md is the table for readers.
"""

from __future__ import annotations

# -- topics ---------------------------------------------------------------------------
TELEMETRY = '/valve/telemetry'
ENVELOPE = '/valve/envelope'
DISPLACEMENT = '/valve/displacement'
VELOCITY = '/valve/velocity'
PRESSURE = '/valve/pressure'
JOINT_STATES = '/valve/joint_states'
MODEL = '/valve/model'
CHATTER = '/valve/chatter'
CHATTER_WARNING = '/valve/chatter_warning'
STABILITY_MARGIN = '/valve/stability_margin'
"""The monitor's stability margin of the operating point (MARGIN_COLUMNS), 10 per sim s."""
FLOW_RATE = '/dyno/flow_rate'
FLOW_COMMAND = '/dyno/flow_command'
CLOCK = '/clock'
DIAGNOSTICS = '/diagnostics'
ROSOUT = '/rosout'
RIG_PRESSURE = '/rig/pressure'
"""A rig's measured upstream pressure: sensor_msgs/FluidPressure, Pa, header stamp."""
RIG_LIFT = '/rig/lift'
"""A rig's measured lift: sensor_msgs/JointState, position[0] in m, header stamp."""
TRACKER_RESIDUAL = '/tracker/residual'
TRACKER_MISMATCH = '/tracker/mismatch'
SCALAR_TOPICS = (DISPLACEMENT, VELOCITY, PRESSURE, JOINT_STATES)
"""The sim's low-rate topics, anti-aliased (`core.decimation`), in this order."""
RECOMPUTED_ON_REPLAY = (CHATTER, CHATTER_WARNING, STABILITY_MARGIN, DIAGNOSTICS, ROSOUT)
"""What a live monitor recomputes, so a replay into it leaves these out."""
GLOBAL_TOPICS = (DIAGNOSTICS, ROSOUT)
"""Topics every node shares whatever its namespace (as in ROS); every other topic of the
twin, /clock included, is its own: relative to its nodes' namespace."""


def relative(topic: str) -> str:
    """The name a node of the twin creates `topic` with: relative ('valve/telemetry'),
    so that it lands in the node's namespace; a global topic stays absolute."""
    return topic if topic in GLOBAL_TOPICS else topic.lstrip('/')


def in_namespace(topic: str, namespace: str = '/') -> str:
    """The resolved name of the twin's `topic` for a twin in `namespace` ('/' or '':
    the root, where the names above are the resolved ones)."""
    ns = namespace.strip('/')
    return topic if topic in GLOBAL_TOPICS or not ns else f'/{ns}{topic}'


def status_name(status: str, namespace: str = '/') -> str:
    """A node's diagnostic status name in `namespace`: its node name, qualified by the
    namespace (the diagnostic_updater form 'node: task'), so two twins never share one."""
    ns = namespace.strip('/')
    return status if not ns else f'{ns}/{status}'

def node_names(text: str) -> tuple[str, ...]:
    """Node names from a comma-separated list ('' = none): fully qualified ('/ns/node') or
    relative ('node', 'sub/node': in the namespace of the node that reads them, as ROS
    resolves a relative name); ValueError naming the first that is neither."""
    names = tuple(n.strip() for n in text.split(',') if n.strip())
    for name in names:
        parts = name[1:].split('/') if name.startswith('/') else name.split('/')
        if not all(p and (p[0].isalpha() or p[0] == '_') and p.replace('_', '').isalnum()
                   and p.isascii() for p in parts):
            raise ValueError(f'{name!r}: not a node name (e.g. valve_monitor or '
                             '/damper/valve_monitor)')
    return names


def qualified(namespace: str, name: str) -> str:
    """A node's fully qualified name from a namespace ('/', '' or '/ns') and its name
    (a fully qualified name is returned as it is)."""
    return name if name.startswith('/') else f"{namespace.rstrip('/')}/{name}"

# -- services of the sim (private names: /valve_sim/pause for the default node name) ---
SIM_PAUSE = '~/pause'
"""std_srvs/Trigger: freeze the sim (no telemetry, /clock stays)."""
SIM_RESUME = '~/resume'
"""std_srvs/Trigger: run on from the frozen state, clock lock re-anchored at now."""
SIM_STEP = '~/step'
"""std_srvs/Trigger, while paused: advance by the sim's `step_duration` [s], then stay paused."""
SIM_RESET = '~/reset'
"""std_srvs/Trigger: the valve at rest (x = v = p = 0) from the next sample on."""
SIM_RESET_TO_STATE = '~/reset_to_state'
"""std_srvs/Trigger: the valve in the sim's reset_x, reset_v, reset_p from the next sample."""
SIM_SERVICES = (SIM_PAUSE, SIM_RESUME, SIM_STEP, SIM_RESET, SIM_RESET_TO_STATE)

# -- the telemetry block ----------------------------------------------------------------
TELEMETRY_COLUMNS = ('t', 'x', 'v', 'p', 'q')
"""/valve/telemetry rows: t [s], x [m], v [m/s], p [Pa], q [m^3/s]."""
T, X, V, P, Q = range(5)
"""Column indexes of a telemetry row."""
N_TELEMETRY = len(TELEMETRY_COLUMNS)
COMMAND_COLUMNS = ('t', 'q')
"""/dyno/flow_command rows: t [s], q [m^3/s]."""
TRACKER_COLUMNS = ('t0', 't1', 'r_mean', 'r_rms', 'r_freq', 'r_lift', 'z_mean', 'z_rms',
                   'z_freq', 'z_lift', 'cusum', 'bias', 'alarm')
"""/tracker/residual rows, one per window: t0, t1 [s] (first and last sample, from the
tracker's first pressure stamp), residuals r_mean [Pa], r_rms [Pa], r_freq [-], r_lift
[m], their normalised z [-] (nan where not compared), the largest CUSUM [-], the sensor
offset [Pa], the alarm after the window (0 or 1)."""
MARGIN_COLUMNS = ('t', 'q', 'growth_rate', 'frequency_hz', 'damping_ratio', 'distance',
                  'nearest_lo', 'nearest_hi', 'multiple', 'bistable')
"""/valve/stability_margin rows: sim time t [s], the flow q [m^3/s] (the block's mean), the
least-damped eigenvalue of the equilibrium at q (growth rate [1/s], frequency [Hz],
damping ratio [-]), the distance [m^3/s] to the nearest flow without a stable
equilibrium (0: none at q; inf: none in 0.5-600 L/min), that range's edges [m^3/s] (nan
when none), more than one equilibrium (0 or 1), q where a stable equilibrium and a chatter
cycle coexist (0 or 1; `analysis.margin`)."""
ENVELOPE_COLUMNS = ('t', 'x_min', 'x_max', 'v_min', 'v_max', 'p_min', 'p_max')
"""/valve/envelope rows: end t [s] of the interval, then min and max of x [m], v [m/s] and
p [Pa] over the full-rate samples of the interval."""

# -- rates ------------------------------------------------------------------------------
OUTPUT_RATE_HZ = 20000.0
"""[Hz] default sample rate of the telemetry (sim time): the sim's `output_rate`."""
SCALAR_RATE_HZ = 1000.0
"""[Hz] default rate of the low-rate topics (sim time): the sim's `scalar_rate`."""

# -- node names (a launch file may remap them) -------------------------------------------
NODE_SIM = 'valve_sim'
NODE_DYNO = 'valve_dyno'
NODE_MONITOR = 'valve_monitor'
NODE_RECORD = 'valve_record'
NODE_REPLAY = 'valve_replay'
NODE_VIZ = 'valve_viz'
NODE_TRACKER = 'valve_tracker'

# -- diagnostics ------------------------------------------------------------------------
STATUS_SIM = f'{NODE_SIM}: timing'
STATUS_MONITOR = f'{NODE_MONITOR}: chatter'
STATUS_RECORD = f'{NODE_RECORD}: status'
STATUS_VIZ = f'{NODE_VIZ}: status'
STATUS_TRACKER = f'{NODE_TRACKER}: mismatch'
LOCK_KEYS = ('lock_wall0', 'lock_sim0', 'real_time_factor')
"""Keys of the sim's status that give its wall-clock lock: sample t is due at
lock_wall0 + (t - lock_sim0) / real_time_factor (time.monotonic, every process)."""
