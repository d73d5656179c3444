"""Figures of a sweep table: a metric against one parameter, a histogram, a pass/fail map."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from twodof.plotting.figures import new_figure, save_figure

__all__ = ["plot_sweep"]


def _passed(table: pd.DataFrame, metric: str, pass_below: float | None) -> np.ndarray:
    ok = (table["status"] == "completed").to_numpy().copy()
    if metric in table:
        values = pd.to_numeric(table[metric], errors="coerce").to_numpy(dtype=float)
        ok &= np.isfinite(values)
        if pass_below is not None:
            ok &= values <= pass_below
    return ok


def plot_sweep(table: pd.DataFrame, names: Sequence[str], metric: str, path: Path, *,
               monte_carlo: bool, nominal: dict[str, float] | None = None,
               pass_below: float | None = None, title: str = "",
               units: Mapping[str, str | None] | None = None) -> Path:
    """Draw the figure that fits the sweep and save it as a PNG.

    One grid parameter: ``metric`` against it, failed runs marked, the nominal value as a
    vertical line. Monte Carlo: a histogram of ``metric`` over the completed runs. Two
    grid parameters: a pass/fail map (pass = completed, finite ``metric``, and at most
    ``pass_below`` when given).

    Parameters
    ----------
    table : DataFrame
        The sweep table (:func:`twodof.app.sweep.run_sweep`).
    names : sequence of str
        The varied names, in ``--vary`` order.
    metric : str
        The metric column to show.
    path : Path
        Where to write the PNG.
    monte_carlo : bool
        The runs are random draws (histogram).
    nominal : dict, optional
        Nominal value of each varied name (marked).
    pass_below : float, optional
        Threshold of the pass/fail map.
    title : str
        Figure title.
    units : mapping, optional
        Column → unit, for the axis labels (``settling_time [s]``).

    Returns
    -------
    Path
        ``path``.
    """
    def label(column: str) -> str:
        unit = (units or {}).get(column)
        return column if not unit else f"{column} [{'-' if unit == '1' else unit}]"

    fig, ax = new_figure(figsize=(7, 4.5))
    values = (pd.to_numeric(table[metric], errors="coerce") if metric in table
              else pd.Series(np.nan, index=table.index, dtype=float))
    completed = table["status"] == "completed"
    nominal = nominal or {}
    if monte_carlo:
        data = values[completed].dropna()
        ax.hist(data, bins=max(5, int(math.sqrt(max(len(data), 1)))), color="C0", alpha=0.8)
        ax.set_xlabel(label(metric))
        ax.set_ylabel("runs")
        failed = int((~completed).sum())
        ax.set_title(f"{title}\n{len(data)} completed, {failed} failed or diverged",
                     fontsize=9)
    elif len(names) == 1:
        x = table[names[0]].astype(float)
        ax.plot(x[completed], values[completed], "o-", ms=4, label=metric)
        if (~completed).any():
            low = np.nanmin(values) if values.notna().any() else 0.0
            ax.plot(x[~completed], np.full(int((~completed).sum()), low), "rx",
                    label="failed / diverged")
        if names[0] in nominal:
            ax.axvline(nominal[names[0]], color="k", ls="--", lw=1, label="nominal")
        ax.set_xlabel(label(names[0]))
        ax.set_ylabel(label(metric))
        ax.legend(fontsize=8)
        ax.set_title(title, fontsize=9)
    else:
        x, y = table[names[0]].astype(float), table[names[1]].astype(float)
        ok = _passed(table, metric, pass_below)
        ax.scatter(x[ok], y[ok], marker="s", s=60, color="C2", label="pass")
        ax.scatter(x[~ok], y[~ok], marker="s", s=60, color="C3", label="fail")
        for name, axis in ((names[0], ax.axvline), (names[1], ax.axhline)):
            if name in nominal:
                axis(nominal[name], color="k", ls="--", lw=1)
        ax.set_xlabel(label(names[0]))
        ax.set_ylabel(label(names[1]))
        rule = f"{metric} <= {pass_below:g}" if pass_below is not None else f"{metric} finite"
        ax.set_title(f"{title}\npass: completed and {rule}", fontsize=9)
        ax.legend(fontsize=8)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    return save_figure(fig, path)
