"""Figures of scenario results: time responses, and frequency responses of designs.

No backend is chosen here: a notebook keeps its inline backend, a script the default one,
and the command line sets ``MPLBACKEND=Agg`` for itself. The figures are built through
pyplot (which lets an inline backend register its display hooks) and then released from
pyplot at once, so pyplot keeps no reference: a returned Figure is the caller's, shown once
as a notebook cell's value, and a long sweep leaks no figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from twodof.quantities import Quantity

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FIGURE_FORMATS", "frequency_response_figure", "new_figure", "save_figure",
           "step_response_figure"]

#: File formats a figure can be written in (``twodof run --format``).
FIGURE_FORMATS = ("png", "svg", "pdf")


def new_figure(**subplots: Any) -> tuple[Figure, Any]:
    """Create a figure and its axes (``pyplot.subplots`` options) that pyplot forgets."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(**subplots)
    plt.close(fig)
    return fig, axes


def save_figure(fig: Figure, path: Path) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix, 120 dpi for raster formats)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def _label(quantities: Mapping[str, Quantity] | None, name: str) -> str:
    """Axis label of a signal: quantity and unit when known, else the column name."""
    if quantities is None or name not in quantities:
        return name
    return quantities[name].label()


def step_response_figure(
    frames: Mapping[str, pd.DataFrame],
    *,
    output: str,
    reference: str,
    effort: str | None,
    title: str,
    time_max: float | None = None,
    time_min: float | None = None,
    components: Sequence[str] = (),
    error: bool = False,
    quantities: Mapping[str, Quantity] | None = None,
) -> Figure:
    """Draw every case's output and reference, and optionally error, effort and parts.

    Parameters
    ----------
    frames : mapping of str to DataFrame
        Results by case name; each has a ``time`` column [s] and the named signals.
    output, reference : str
        Column names of the controlled output and its reference.
    effort : str or None
        Column name of the control effort (no effort panel when None).
    title : str
        Figure title.
    time_min, time_max : float, optional
        Ends of the time axis [s] (default: the whole run).
    components : sequence of str
        Further signals (e.g. the parts u_x, u_FF, u_N of a control law, or a disturbance)
        drawn in their own panel for the cases that recorded them.
    error : bool
        Add a panel with the tracking error ``reference − output``.
    quantities : mapping of str to Quantity, optional
        Units and descriptions of the signals, for the axis labels.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (write it with :func:`save_figure`).
    """
    shown = [c for c in components if any(c in f for f in frames.values())]
    panels = ["y", *(["e"] if error else []), *(["u"] if effort else []),
              *(["parts"] if shown else [])]
    ratios = [3] + [2] * (len(panels) - 1)
    fig, axes = new_figure(nrows=len(panels), ncols=1, sharex=True,
                           figsize=(8, 3 + 1.6 * len(panels)),
                           gridspec_kw={"height_ratios": ratios}, squeeze=False)
    ax = {name: axes[i, 0] for i, name in enumerate(panels)}
    first = next(iter(frames.values()))
    ax["y"].plot(first["time"], first[reference], "k--", lw=1, label=f"reference {reference}")
    for case, frame in frames.items():
        dashed = "--" if "1khz" in case else "-"
        (line,) = ax["y"].plot(frame["time"], frame[output], dashed, lw=1.4, label=case)
        color = line.get_color()
        if error:
            ax["e"].plot(frame["time"], frame[reference] - frame[output], dashed, lw=1.0,
                         color=color, label=case)
        # a sampled signal recorded at t_k holds over [t_{k-1}, t_k): draw it as steps
        if effort:
            ax["u"].step(frame["time"], frame[effort], where="pre", lw=1.0, color=color,
                         ls=dashed, label=case)
        for style, name in zip(("-", "--", ":", "-."), shown, strict=False):
            if name in frame:
                ax["parts"].step(frame["time"], frame[name], where="pre", ls=style, lw=1.0,
                                 color=color, label=f"{case}: {name}")
    ax["y"].set_ylabel(_label(quantities, output))
    ax["y"].legend(loc="lower right", fontsize=7, ncol=2)
    if error:
        unit = quantities[output].unit_text if quantities and output in quantities else ""
        ax["e"].set_ylabel(f"tracking error\n{reference} − {output.rpartition('.')[2]} {unit}"
                           .strip())
    if effort:
        ax["u"].set_ylabel(_label(quantities, effort))
    if shown:
        ax["parts"].set_ylabel(_label(quantities, shown[0]) if len(shown) == 1
                               else "control parts")
        ax["parts"].legend(loc="upper right", fontsize=7)
    for a in axes[:, 0]:
        a.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    if time_max is not None or time_min is not None:
        axes[-1, 0].set_xlim(first["time"].iloc[0] if time_min is None else time_min,
                             first["time"].iloc[-1] if time_max is None else time_max)
        if time_min is not None:  # rescale the y axes to the visible window
            for a in axes[:, 0]:
                _fit_y_to_window(a, *axes[-1, 0].get_xlim())
    ax["y"].set_title(title, fontsize=10)
    fig.tight_layout()
    return fig


def _fit_y_to_window(ax: Axes, t0: float, t1: float) -> None:
    """Set the y limits of ``ax`` to the data its lines show between ``t0`` and ``t1``."""
    low, high = np.inf, -np.inf
    for line in ax.get_lines():
        x = np.asarray(line.get_xdata(), dtype=float)
        y = np.asarray(line.get_ydata(), dtype=float)
        inside = (x >= t0) & (x <= t1) & np.isfinite(y)
        if inside.any():
            low, high = min(low, y[inside].min()), max(high, y[inside].max())
    if np.isfinite(low) and np.isfinite(high):
        pad = 0.05 * (high - low) or 0.05 * max(abs(high), 1.0)
        ax.set_ylim(low - pad, high + pad)


def frequency_response_figure(
    frequency: np.ndarray,
    panels: Mapping[str, Mapping[str, np.ndarray]],
    *,
    title: str,
    bounds: Mapping[str, tuple[str, np.ndarray]] | None = None,
    markers: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]] | None = None,
) -> Figure:
    """Magnitude plots in dB, one panel per quantity, one line per structure.

    Parameters
    ----------
    frequency : ndarray, shape (F,)
        [rad/s] Frequency grid.
    panels : mapping
        Panel title → {line label → complex or magnitude response, shape (F,)}.
    title : str
        Figure title.
    bounds : mapping, optional
        Panel title → (label, magnitude shape (F,)) of a bound drawn dashed black.
    markers : mapping, optional
        Panel title → {label → (frequencies, magnitudes)} drawn as markers (e.g. gains
        measured by co-simulation).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (write it with :func:`save_figure`).
    """
    fig, axes = new_figure(nrows=len(panels), ncols=1, sharex=True,
                           figsize=(8, 2.6 * len(panels) + 1), squeeze=False)
    for ax, (name, lines) in zip(axes[:, 0], panels.items(), strict=True):
        colors = {}
        for label, response in lines.items():
            (line,) = ax.semilogx(frequency, 20 * np.log10(np.abs(response)), lw=1.3,
                                  label=label)
            colors[label] = line.get_color()
        if bounds and name in bounds:
            label, magnitude = bounds[name]
            ax.semilogx(frequency, 20 * np.log10(magnitude), "k--", lw=1, label=label)
        for label, (w, mag) in (markers or {}).get(name, {}).items():
            ax.semilogx(w, 20 * np.log10(mag), "o", mfc="none",
                        color=colors.get(label.split(" ")[0], "k"), label=label)
        ax.set_ylabel(f"{name} [dB]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="lower left")
    axes[-1, 0].set_xlabel("frequency [rad/s]")
    axes[0, 0].set_title(title, fontsize=10)
    fig.tight_layout()
    return fig
