"""The cells of the paper's stability tables (Tab. 1: mass x flow, Tab. 2: pretension x flow).

Pure module. Each cell carries the overrides of the baseline parameters, the flow rate
and the class the paper reports ('stable' or 'unstable').
"""

from __future__ import annotations

import dataclasses
from typing import Any

FLOWS_LPM = (10.0, 50.0, 100.0, 500.0)
TABLE1_MASSES_KG = (0.0005, 0.0105, 0.0205, 0.0305)      # F_0 = 0.35 N (baseline)
TABLE2_PRETENSIONS_N = (0.0, 30.0, 60.0, 90.0)           # m = 6.8768e-4 kg (baseline)


@dataclasses.dataclass(frozen=True)
class Cell:
    """One cell of Tab. 1 or Tab. 2."""

    table: int
    overrides: dict[str, Any]
    q_lpm: float
    paper_class: str

    @property
    def name(self) -> str:
        key, value = next(iter(self.overrides.items()))
        short = {'mass': 'm', 'pretension': 'F0'}[key]
        return f'T{self.table}_{short}{value:g}_Q{self.q_lpm:g}'


def _table1_class(mass: float, q_lpm: float) -> str:
    return 'unstable' if mass > 0.001 and q_lpm >= 50 else 'stable'


def _table2_class(f0: float, q_lpm: float) -> str:
    if f0 == 30.0:
        return 'unstable' if q_lpm in (10.0, 50.0) else 'stable'
    if f0 >= 60.0:
        return 'unstable' if q_lpm in (10.0, 50.0, 100.0) else 'stable'
    return 'stable'


def stability_table_cells() -> list[Cell]:
    """The 32 cells of the paper's Tab. 1 and Tab. 2, with the published classes."""
    cells = [Cell(1, {'mass': m}, q, _table1_class(m, q))
             for m in TABLE1_MASSES_KG for q in FLOWS_LPM]
    cells += [Cell(2, {'pretension': f0}, q, _table2_class(f0, q))
              for f0 in TABLE2_PRETENSIONS_N for q in FLOWS_LPM]
    return cells
