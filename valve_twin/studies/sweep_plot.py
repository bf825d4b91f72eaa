"""The class map of a two-axis sweep (pure: numpy, matplotlib with Agg).

Two axes: a grid parameter with several values against the flows, or two grid
parameters at one flow. Each cell is coloured by its class (stable, transient chatter,
unstable, failed); an axis whose values are geometrically spaced is drawn on a log scale.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from valve_twin.errors import ParameterError

CLASSES = ('stable', 'transient_chatter', 'unstable', 'error')
COLOURS = ('#7fbf7f', '#f2c46d', '#e07060', '#999999')


def map_axes(spec) -> tuple[str, tuple[float, ...], str, tuple[float, ...]]:
    """(x name, x values, y name, y values) of a two-axis sweep ('q_lpm' for the flows);
    ParameterError if the sweep does not have exactly two axes with several values."""
    axes = [(name, values) for name, values in spec.grid.items() if len(values) > 1]
    if len(spec.flows_lpm) > 1:
        axes = [('q_lpm', spec.flows_lpm), *axes]
    if len(axes) != 2:
        raise ParameterError(f'--plot: a class map needs two axes with several values; this '
                             f'sweep has {len(axes)} ({", ".join(n for n, _ in axes) or "none"})')
    (xn, xv), (yn, yv) = axes
    return xn, tuple(xv), yn, tuple(yv)


def _edges(values: np.ndarray) -> tuple[np.ndarray, bool]:
    """Cell edges around sorted values, and whether the axis is geometric (log drawn)."""
    if values.size == 1:
        return np.array([values[0] * 0.9, values[0] * 1.1]), False
    ratios = values[1:] / values[:-1] if np.all(values > 0) else np.array([0.0])
    geometric = values.size > 2 and np.allclose(ratios, ratios[0], rtol=1e-6) and \
        not np.allclose(np.diff(values), values[1] - values[0], rtol=1e-6)
    v = np.log(values) if geometric else values
    mid = 0.5 * (v[1:] + v[:-1])
    edges = np.concatenate([[2 * v[0] - mid[0]], mid, [2 * v[-1] - mid[-1]]])
    return (np.exp(edges) if geometric else edges), geometric


def plot_class_map(spec, cases, rows: list[dict[str, Any]], path: Path) -> Path:
    """The class of every case over the sweep's two axes, as a PNG at path."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    xn, xv, yn, yv = map_axes(spec)
    xs, ys = np.array(sorted(set(xv))), np.array(sorted(set(yv)))
    grid = np.full((ys.size, xs.size), CLASSES.index('error'))

    def coord(case, name):
        return case.q_lpm if name == 'q_lpm' else case.overrides[name]

    for case, row in zip(cases, rows, strict=True):
        cls = row.get('class', 'error') if row.get('status', 'ok') == 'ok' else 'error'
        i = int(np.searchsorted(ys, coord(case, yn)))
        j = int(np.searchsorted(xs, coord(case, xn)))
        grid[i, j] = CLASSES.index(cls) if cls in CLASSES else CLASSES.index('error')
    (x_edges, x_log), (y_edges, y_log) = _edges(xs), _edges(ys)
    cmap = matplotlib.colors.ListedColormap(COLOURS)
    fig, ax = plt.subplots(figsize=(8, 5.5), constrained_layout=True)
    ax.pcolormesh(x_edges, y_edges, grid, cmap=cmap, vmin=-0.5, vmax=len(CLASSES) - 0.5)
    if x_log:
        ax.set_xscale('log')
    if y_log:
        ax.set_yscale('log')
    from valve_twin.core.params import field_specs
    label = {'q_lpm': 'flow Q [L/min]',
             **{f.name: f'{f.name} [{f.unit or "-"}]' for f in field_specs()}}
    ax.set_xlabel(label[xn])
    ax.set_ylabel(label[yn])
    counts = {c: int(np.count_nonzero(grid == k)) for k, c in enumerate(CLASSES)}
    ax.set_title(f'{len(rows)} cases, {spec.duration:g} s each from rest\n' + ', '.join(
        f'{n} {c.replace("_", " ")}' for c, n in counts.items() if n), fontsize=10)
    handles = [matplotlib.patches.Patch(color=COLOURS[k], label=c.replace('_', ' '))
               for k, c in enumerate(CLASSES)]
    ax.legend(handles=handles, loc='upper left', bbox_to_anchor=(1.01, 1.0))
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
