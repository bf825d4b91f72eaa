"""Settings of a real-time run of the twin (the sim node's own parameters), SI units.

Pure module. Declared once here, with units, bounds and meaning; the sim node declares
them as ROS parameters from this dataclass, beside the model's `ValveParams`.
"""

from __future__ import annotations

import dataclasses

from valve_twin.core.model import LPM
from valve_twin.core.params import param_field, replace_checked, validate_fields

CHOICE = 'choice: docs/integrator.md and the design contract'


@dataclasses.dataclass(frozen=True)
class SimConfig:
    """How the simulation node runs: clock lock, chunking, output rates, input guards."""

    real_time_factor: float = param_field(
        1.0, '', 'RTF', CHOICE, 'simulated seconds per wall second; 0 = as fast as possible',
        min=0.0, max=1000.0)
    chunk_period: float = param_field(
        0.02, 's', 'T_chunk', CHOICE, 'wall time between integration chunks (25-100 Hz)',
        min=0.001, max=1.0)
    output_rate: float = param_field(
        20000.0, 'Hz', 'f_out', CHOICE, 'sample rate of /valve/telemetry (sim time)',
        min=100.0, max=1e6)
    scalar_rate: float = param_field(
        1000.0, 'Hz', 'f_scalar', CHOICE, 'rate of the decimated scalar topics (sim time)',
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

    def __post_init__(self) -> None:
        validate_fields(self)

    def replace(self, **changes) -> SimConfig:
        """Validated copy with some fields changed."""
        return replace_checked(self, changes)
