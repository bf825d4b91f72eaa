"""The Rerun view of a calibration: the measured valve and the calibrated twin side by
side (pressure, lift, flow), one panel each, in an .rrd file."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from valve_twin.calibrate.calibration import Calibration
from valve_twin.core.params import LPM


def write_rrd(cal: Calibration, path: Path) -> Path:
    """Write path (.rrd): panels 'pressure [bar]', 'lift [mm]' (when recorded) and
    'flow [L/min]', measured and twin on the time line of the recording."""
    from valve_twin.io.rerun_series import save_series
    f = cal.fit
    tp, pm = cal.rig.series['p']
    p_pred, x_pred, p_mask, x_mask = f.prediction
    p_corr = pm - f.nuisance['p_offset'][0] - f.nuisance['p_drift'][0] * tp
    panels = {'pressure [bar]': {'measured': (tp, p_corr / 1e5),
                                 'twin': (tp, np.where(p_mask, p_pred, np.nan) / 1e5)}}
    if x_pred is not None:
        tx, xm = cal.rig.series['x']
        panels['lift [mm]'] = {'measured': (tx, (xm - f.nuisance['x_offset'][0]) * 1e3),
                               'twin': (tx, np.where(x_mask, x_pred, np.nan) * 1e3)}
    tq, qm = cal.rig.series['q']
    panels['flow [L/min]'] = {'measured': (tq, qm / LPM),
                              'twin input': (cal.layout.flow_t, cal.layout.flow_q / LPM)}
    return save_series(path, panels, y_label='measured and twin',
                       application_id='valve_twin_calibration')
