"""Which parameters `valve-twin calibrate` can fit, checked before anything heavy loads
(pure: the standard library and core.params)."""

from __future__ import annotations

from valve_twin.core.params import field_names
from valve_twin.errors import ParameterError

FITTABLE = ('flow_area_factor', 'damping', 'pretension', 'spring_stiffness', 'bleed_area',
            'compressibility', 'mass', 'momentum_coefficient', 'cd_valve_max',
            'cd_bleed_max', 'control_volume', 'critical_flow_number')
"""Parameters `calibrate` can fit (positive reals: fitted as logarithms)."""
LAW = 'discharge_law'
LAW_MARGIN = 10.0
"""A discharge law is chosen when its chi-square is lower by more than this."""


def check_names(names: list[str]) -> tuple[str, ...]:
    """The fitted names, checked: each a fittable parameter, none twice (ParameterError)."""
    known = set(field_names())
    out = []
    for name in names:
        if name not in known:
            raise ParameterError(f'--fit {name}: not a parameter; see valve-twin params')
        if name != LAW and name not in FITTABLE:
            raise ParameterError(f'--fit {name}: cannot be fitted; fittable: '
                                 f'{", ".join(FITTABLE)}, {LAW}')
        if name in out:
            raise ParameterError(f'--fit {name} is given twice')
        out.append(name)
    if not out:
        raise ParameterError('--fit names no parameter')
    return tuple(out)
