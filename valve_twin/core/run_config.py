"""Settings of a real-time run of the twin (the sim node's own parameters), SI units.

Pure module. Declared once here, with units, bounds and meaning; the sim node declares
them as ROS parameters from this dataclass, beside the model's `ValveParams`.
"""

from __future__ import annotations

import dataclasses

from valve_twin.contract import OUTPUT_RATE_HZ, SCALAR_RATE_HZ
from valve_twin.core.params import CheckedFields, checked_node_names, LPM, param_field

CHOICE = 'choice: docs/integrator.md and the design contract'


@dataclasses.dataclass(frozen=True)
class SimConfig(CheckedFields):
    """How the simulation node runs: clock lock, chunking, output rates, input guards."""

    real_time_factor: float = param_field(
        1.0, '', 'RTF', CHOICE, 'simulated seconds per wall second; 0 = as fast as possible',
        min=0.0, max=1000.0)
    chunk_period: float = param_field(
        0.02, 's', 'T_chunk', CHOICE, 'wall time between integration chunks (25-100 Hz)',
        min=0.001, max=1.0)
    output_rate: float = param_field(
        OUTPUT_RATE_HZ, 'Hz', 'f_out', CHOICE, 'sample rate of /valve/telemetry (sim time)',
        min=100.0, max=1e6)
    scalar_rate: float = param_field(
        SCALAR_RATE_HZ, 'Hz', 'f_scalar', CHOICE, 'rate of the decimated scalar topics (sim time)',
        min=1.0, max=1e5)
    diagnostics_rate: float = param_field(
        2.0, 'Hz', 'f_diag', CHOICE, 'rate of /diagnostics (wall time)', min=0.1, max=100.0)
    flow_limit: float = param_field(
        2000.0 * LPM, 'm^3/s', '|Q|_max', CHOICE,
        'flow commands beyond +-flow_limit are rejected or clamped', min=0.0, max=1.0,
        min_open=True)
    bad_command: str = param_field(
        'reject', '', '', CHOICE, "'reject' or 'clamp' an out-of-limit flow command "
        '(NaN and inf are always rejected)', choices=('reject', 'clamp'))
    initial_flow: float = param_field(
        0.0, 'm^3/s', 'Q_0', CHOICE, 'flow until the first command arrives',
        min=-1.0, max=1.0)
    on_failure: str = param_field(
        'reset', '', '', CHOICE, "after an integrator failure: 'reset' the valve to rest "
        "or 'hold' the last state (and stop integrating until a parameter change)",
        choices=('reset', 'hold'))
    rtol: float = param_field(
        1e-6, '', 'rtol', CHOICE, 'relative tolerance of the integrator',
        min=1e-13, max=1e-2)
    wait_subscribers: float = param_field(
        0.0, '', '', CHOICE, 'hold sim time at its start until this many subscribers of '
        '/valve/telemetry are matched (so a monitor or recorder sees the run from t = 0)',
        min=0.0, max=1000.0)
    wait_commands: float = param_field(
        0.0, '', '', CHOICE, 'hold sim time at its start until this many /dyno/flow_command '
        'blocks arrived (1: the profile drives the valve from t = 0; or the timeout)',
        min=0.0, max=1.0)
    wait_nodes: str = param_field(
        '', '', '', CHOICE, 'hold sim time at its start until these nodes subscribe to '
        "/valve/telemetry (comma-separated; a relative name is in the sim's namespace): a "
        'count alone is met early by a subscriber from outside the graph', text=True)
    wait_timeout: float = param_field(
        30.0, 's', '', CHOICE, 'start anyway after this long (wall) waiting for subscribers',
        min=0.0, max=3600.0)

    def __post_init__(self) -> None:
        super().__post_init__()
        checked_node_names(self.wait_nodes, 'wait_nodes')


DYNO = 'choice: the damper dyno of the paper (Sec. 2C: 8 Hz ground excitation)'


@dataclasses.dataclass(frozen=True)
class DynoConfig(CheckedFields):
    """The dynamometer profile node: which flow profile, its parameters, publish rate.

    Flows in m^3/s (1 L/min = 1/60000 m^3/s), times in s of sim time. The default is the
    dyno's 8 Hz sine between 0 and 100 L/min (compression only); set offset = 0 for
    rebound half-waves.
    """

    profile: str = param_field('sine', '', '', DYNO, 'flow profile',
                               choices=('constant', 'step', 'ramp', 'sine', 'chirp',
                                        'sequence', 'csv'))
    rate: float = param_field(1000.0, 'Hz', '', DYNO, 'sample rate of the profile in sim '
                              'time (/dyno/flow_rate and the rows of /dyno/flow_command)',
                              min=1.0, max=1e5)
    lookahead: float = param_field(1.0, 's', '', DYNO, 'sim time ahead of the clock that '
                                   'each /dyno/flow_command block covers (more than the '
                                   "sim's chunk times its real-time factor)",
                                   min=0.0, max=10.0, min_open=True)
    q: float = param_field(50.0 * LPM, 'm^3/s', 'Q', DYNO, 'constant: flow',
                           min=-1.0, max=1.0)
    q0: float = param_field(0.0, 'm^3/s', 'Q_0', DYNO, 'step, ramp: initial flow',
                            min=-1.0, max=1.0)
    q1: float = param_field(50.0 * LPM, 'm^3/s', 'Q_1', DYNO, 'step, ramp: final flow',
                            min=-1.0, max=1.0)
    t_step: float = param_field(0.01, 's', '', DYNO, 'step: time of the step',
                                min=0.0, max=1e6)
    t_start: float = param_field(0.0, 's', '', DYNO, 'ramp: start', min=0.0, max=1e6)
    t_end: float = param_field(1.0, 's', '', DYNO, 'ramp: end', min=0.0, max=1e6)
    amplitude: float = param_field(50.0 * LPM, 'm^3/s', 'A', DYNO, 'sine, chirp: amplitude',
                                   min=0.0, max=1.0)
    frequency: float = param_field(8.0, 'Hz', 'f', DYNO, 'sine: frequency',
                                   min=0.0, max=1e4, min_open=True)
    offset: float = param_field(50.0 * LPM, 'm^3/s', '', DYNO, 'sine, chirp: mean flow',
                                min=-1.0, max=1.0)
    phase: float = param_field(0.0, 'rad', '', DYNO, 'sine: phase', min=-1e3, max=1e3)
    f0: float = param_field(1.0, 'Hz', '', DYNO, 'chirp: start frequency',
                            min=0.0, max=1e4, min_open=True)
    f1: float = param_field(20.0, 'Hz', '', DYNO, 'chirp: end frequency',
                            min=0.0, max=1e4, min_open=True)
    duration: float = param_field(2.0, 's', '', DYNO, 'chirp: sweep duration',
                                  min=0.0, max=1e6, min_open=True)
    levels: str = param_field('0.0, 0.000833, 0.001667', 'm^3/s', '', DYNO,
                              'sequence: comma-separated flow levels', text=True)
    dwell: float = param_field(0.05, 's', '', DYNO, 'sequence: time on each level',
                               min=0.0, max=1e6, min_open=True)
    loop: str = param_field('false', '', '', DYNO, 'sequence, csv: repeat the profile',
                            choices=('false', 'true'))
    csv_path: str = param_field('', '', '', DYNO,
                                'csv: file of rows "time [s], flow [L/min]"', text=True)
