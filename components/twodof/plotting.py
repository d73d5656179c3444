"""Figures of scenario results: time responses, and frequency responses of designs.

No backend is chosen here: a notebook keeps its inline backend, a script the default one,
and the command line sets ``MPLBACKEND=Agg`` for itself. The figures are built through
pyplot (which lets an inline backend register its display hooks) and then released from
pyplot at once, so pyplot keeps no reference: a returned Figure is the caller's, shown once
as a notebook cell's value, and a long sweep leaks no figures.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from twodof.choices import FIGURE_FORMATS
from twodof.quantities import Quantity

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["FIGURE_FORMATS", "frequency_response_figure", "new_figure", "nyquist_figure",
           "save_figure", "step_response_figure"]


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


def _label(quantities: Mapping[str, Quantity] | None, name: str,
           unit: str | None = None) -> str:
    """Axis label of a signal: quantity and unit when known, else the column name.

    ``unit`` replaces the signal's own unit (a display unit such as rpm).
    """
    if quantities is None or name not in quantities:
        return name if unit is None else f"{name} [{unit}]"
    q = quantities[name]
    return (q if unit is None else Quantity(q.name, unit, q.description)).label()


def _unit(quantities: Mapping[str, Quantity] | None, name: str) -> str | None:
    return quantities[name].unit if quantities and name in quantities else None


def _unit_text(unit: str | None) -> str:
    return "" if not unit else ("[-]" if unit == "1" else f"[{unit}]")


class _Panel:
    """One axes of the time-response figure and what was drawn on it, for the limits."""

    def __init__(self, ax: Axes) -> None:
        self.ax = ax
        self.kept: list[np.ndarray] = []  # values of cases that did not diverge
        self.curves: dict[str, np.ndarray] = {}
        self.ends: list[tuple[float, float, str]] = []  # (t, value, colour) of diverged runs

    def fit(self, diverged: bool) -> None:
        """Clip the y axis to the cases that did not diverge (when some diverged)."""
        if not diverged or not self.kept:
            return
        values = np.concatenate([v[np.isfinite(v)] for v in self.kept])
        if values.size:
            low, high = float(values.min()), float(values.max())
            pad = 0.08 * (high - low) or 0.08 * max(abs(high), 1.0)
            self.ax.set_ylim(low - pad, high + pad)

    def mark_ends(self) -> None:
        """Put an ``×`` where each diverged run stopped, on the panel's edge if beyond it."""
        low, high = self.ax.get_ylim()
        for t, value, color in self.ends:
            shown = min(max(value, low), high) if np.isfinite(value) else high
            self.ax.plot([t], [shown], "x", color=color, ms=8, mew=2, clip_on=False)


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
    diverged: Mapping[str, float] | None = None,
    display_units: Mapping[str, str] | None = None,
    band: float | None = None,
    settling: Mapping[str, tuple[float | None, float | None]] | None = None,
    error_band: float | None = None,
) -> Figure:
    """Draw every case's output and reference, and optionally error, effort and parts.

    Conventions (:mod:`twodof.plot_style`): every axis names its quantity and unit; a
    case's colour is its family's and its line style its variant's; legends stand outside
    the data; a caption line names the curves that coincide; a case that diverged is drawn
    up to where it stopped but the axes are scaled to the others, with an ``×`` where it
    left the panel.

    Parameters
    ----------
    frames : mapping of str to DataFrame
        Results by case name; each has a ``time`` column [s] and the named signals.
    output, reference : str
        Column names of the controlled output and its reference.
    effort : str or None
        Column name of the control effort (no effort panel when None).
    title : str
        Figure title (wrapped to the figure's width).
    time_min, time_max : float, optional
        Ends of the time axis [s] (default: the whole run).
    components : sequence of str
        Further signals (e.g. the parts u_x, u_FF, u_N of a control law, or a disturbance)
        drawn in their own panel for the cases that recorded them.
    error : bool
        Add a panel with the tracking error ``reference − output``.
    quantities : mapping of str to Quantity, optional
        Units and descriptions of the signals, for the axis labels.
    diverged : mapping of str to float, optional
        Cases that diverged → time [s] at which they stopped.
    display_units : mapping of str to str, optional
        Signal → unit to draw it in (:data:`twodof.plot_style.CONVERSIONS`, e.g. ``rpm``);
        the reference and the error follow the output.
    band : float, optional
        Relative settling band (0.02: ±2 %) drawn around the final reference value.
    settling : mapping of str to (float or None, float or None), optional
        Case → (its settling time, the paper's printed one) [s] after the step; each is
        marked on the band's upper edge in the case's colour (▼ ours, ▽ the paper's).
    error_band : float, optional
        A printed tolerance of the tracking error, a fraction of the final reference,
        drawn as ``±error_band·|r_final|`` on the error panel.

    Returns
    -------
    matplotlib.figure.Figure
        The figure (write it with :func:`save_figure`).
    """
    from twodof.plot_style import COINCIDE_FRACTION, LINE_STYLES, coinciding, convert, families

    units = dict(display_units or {})
    diverged = dict(diverged or {})
    y_unit, y_factor = convert(_unit(quantities, output), units.get(output))
    u_unit, u_factor = (convert(_unit(quantities, effort), units.get(effort)) if effort
                        else (None, 1.0))
    shown = [c for c in components if any(c in f for f in frames.values())]
    parts = {c: convert(_unit(quantities, c), units.get(c)) for c in shown}
    # one panel per unit among the extra signals (Fig. 13: u_ref, u_fb in A, y_ref in rad/s)
    groups: dict[str | None, list[str]] = {}
    for name in shown:
        groups.setdefault(parts[name][0], []).append(name)
    part_panels = {f"parts{i}": names for i, names in enumerate(groups.values())}
    panels = ["y", *(["e"] if error else []), *(["u"] if effort else []), *part_panels]
    ratios = [3] + [2] * (len(panels) - 1)
    fig, axes = new_figure(nrows=len(panels), ncols=1, sharex=True,
                           figsize=(10, 3 + 1.6 * len(panels)), layout="constrained",
                           gridspec_kw={"height_ratios": ratios}, squeeze=False)
    panel = {name: _Panel(axes[i, 0]) for i, name in enumerate(panels)}
    ax = {name: p.ax for name, p in panel.items()}
    first = next(iter(frames.values()))
    ax["y"].plot(first["time"], y_factor * first[reference], "k--", lw=1,
                 label=f"reference {reference}")
    kinds = families(list(frames))
    palette: dict[str, str] = {}
    variants: list[str] = []
    times: dict[str, np.ndarray] = {}
    for family, variant in kinds.values():
        palette.setdefault(family, f"C{len(palette) % 10}")
        if variant is not None and variant not in variants:
            variants.append(variant)
    for case, frame in frames.items():
        family, variant = kinds[case]
        color = palette[family]
        ls = LINE_STYLES[(variants.index(variant) + 1) % len(LINE_STYLES)] if variant else "-"
        gone = case in diverged
        label = f"{case} (diverged at {diverged[case]:.3g} s)" if gone else case
        t = times[case] = frame["time"].to_numpy()
        drawn = {"y": y_factor * frame[output].to_numpy()}
        ax["y"].plot(t, drawn["y"], ls=ls, lw=1.4, color=color, label=label)
        if error:
            drawn["e"] = y_factor * (frame[reference] - frame[output]).to_numpy()
            ax["e"].plot(t, drawn["e"], ls=ls, lw=1.0, color=color)
        # a sampled signal recorded at t_k holds over [t_{k-1}, t_k): draw it as steps
        if effort:
            drawn["u"] = u_factor * frame[effort].to_numpy()
            ax["u"].step(t, drawn["u"], where="pre", lw=1.0, color=color, ls=ls)
        for key, names in part_panels.items():
            for style, name in zip(LINE_STYLES, names, strict=False):
                if name in frame and not gone:  # parts of a diverged run tell nothing more
                    values = parts[name][1] * frame[name].to_numpy()
                    ax[key].step(t, values, where="pre", ls=style, lw=1.0, color=color)
                    panel[key].kept.append(values)
        for name, values in drawn.items():
            panel[name].curves[case] = values
            if gone:
                panel[name].ends.append((float(t[-1]), float(values[-1]), color))
            else:
                panel[name].kept.append(values)
    if band is not None and band > 0:
        final = y_factor * float(first[reference].iloc[-1])
        half = band * abs(final)
        ax["y"].axhspan(final - half, final + half, color="0.85", zorder=0,
                        label=f"±{100 * band:g} % settling band")
    if error and error_band:
        final = y_factor * float(first[reference].iloc[-1])
        half = error_band * abs(final)
        ax["e"].axhspan(-half, half, color="0.85", zorder=0)
        ax["e"].plot([], [], lw=6, color="0.85",
                     label=f"±{100 * error_band:g} % of the final reference (paper)")
        ax["e"].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                       borderaxespad=0.0)
    if settling and band is not None and band > 0:
        _mark_settling(ax["y"], first, reference, y_factor, band,
                       {c: (v, palette[kinds[c][0]]) for c, v in settling.items() if c in kinds})
    ax["y"].set_ylabel(_label(quantities, output,
                              y_unit if y_unit != _unit(quantities, output) else None))
    if error:
        ax["e"].set_ylabel(f"tracking error\n{reference} − {output.rpartition('.')[2]} "
                           f"{_unit_text(y_unit)}".strip())
    if effort:
        ax["u"].set_ylabel(_label(quantities, effort,
                                  u_unit if u_unit != _unit(quantities, effort) else None))
    for key, names in part_panels.items():
        if len(names) == 1:
            only = names[0]
            unit = parts[only][0]
            ax[key].set_ylabel(_label(quantities, only,
                                      unit if unit != _unit(quantities, only) else None))
        else:
            ax[key].set_ylabel(f"control parts\n{_unit_text(parts[names[0]][0])}".strip())
        # line style names the part; the colour is the case's, as in the first panel
        for style, name in zip(LINE_STYLES, names, strict=False):
            ax[key].plot([], [], ls=style, color="0.3", lw=1.0, label=name)
        ax[key].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                       borderaxespad=0.0, title="colours: cases above", title_fontsize=7)
    ax["y"].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                   borderaxespad=0.0)
    for a in axes[:, 0]:
        a.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time [s]")
    if time_max is not None or time_min is not None:
        axes[-1, 0].set_xlim(first["time"].iloc[0] if time_min is None else time_min,
                             first["time"].iloc[-1] if time_max is None else time_max)
        if time_min is not None:  # rescale the y axes to the visible window
            for a in axes[:, 0]:
                _fit_y_to_window(a, *axes[-1, 0].get_xlim())
    for p in panel.values():
        p.fit(bool(diverged))
        p.mark_ends()
    notes = []
    lo, hi = axes[-1, 0].get_xlim()  # curves coincide or not where they are seen
    for name, what in (("y", output), ("u", effort)):
        if name in panel:
            seen = {c: v[(times[c] >= lo) & (times[c] <= hi)]
                    for c, v in panel[name].curves.items()}
            for group in coinciding(seen):
                notes.append(f"{what}: {' = '.join(group)}")
    if notes:
        fig.supxlabel(f"curves that coincide (within {100 * COINCIDE_FRACTION:g} % of the "
                      "panel's range): "
                      + "; ".join(notes), fontsize=7, wrap=True)
    fig.suptitle(textwrap.fill(title, 110), fontsize=10)
    return fig


def _mark_settling(ax: Axes, frame: pd.DataFrame, reference: str, factor: float, band: float,
                   cases: Mapping[str, tuple[tuple[float | None, float | None], str]]) -> None:
    """Mark settling times on the settling band's upper edge: ▼ ours, ▽ the paper's."""
    r = frame[reference].to_numpy()
    t = frame["time"].to_numpy()
    moved = np.flatnonzero(r != r[0])
    step_time = float(t[moved[0]]) if moved.size else float(t[0])
    final = factor * float(r[-1])
    edge = final + band * abs(final)
    drawn = {"ours": False, "paper": False}
    for ours, printed in (v for v, _ in cases.values()):
        drawn["ours"] |= ours is not None and math.isfinite(ours)
        drawn["paper"] |= printed is not None and math.isfinite(printed)
    for (ours, printed), color in cases.values():
        if ours is not None and math.isfinite(ours):
            ax.plot([step_time + ours], [edge], "v", color=color, ms=7, zorder=5)
        if printed is not None and math.isfinite(printed):
            ax.plot([step_time + printed], [edge], "v", mfc="none", mec=color, mew=1.5,
                    ms=9, zorder=5)
    if drawn["ours"]:
        ax.plot([], [], "v", color="0.3", ls="none", label="settling time (twodof)")
    if drawn["paper"]:
        ax.plot([], [], "v", mfc="none", mec="0.3", ls="none",
                label="settling time printed in the paper")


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
    vlines: Mapping[str, Mapping[str, float]] | None = None,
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
    vlines : mapping, optional
        Panel title → {label → frequency [rad/s]} drawn as dotted vertical lines (a bound,
        or the paper's printed value of a frequency).

    Returns
    -------
    matplotlib.figure.Figure
        The figure (write it with :func:`save_figure`).
    """
    fig, axes = new_figure(nrows=len(panels), ncols=1, sharex=True, layout="constrained",
                           figsize=(10, 2.6 * len(panels) + 1), squeeze=False)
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
        for i, (label, where) in enumerate((vlines or {}).get(name, {}).items()):
            if where is not None and np.isfinite(where):
                ax.axvline(where, ls=(0, (1, 1 + i)), lw=1.0, color=f"C{(i + 5) % 10}",
                           label=label)
        ax.set_ylabel(f"{name} [dB]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    axes[-1, 0].set_xlabel("frequency [rad/s]")
    fig.suptitle(textwrap.fill(title, 110), fontsize=10)
    return fig


def nyquist_figure(curves: Mapping[str, Any], *, title: str,
                   margin_circle: float | None = 0.5,
                   window: tuple[float, float, float, float] = (-3.0, 1.0, -2.5, 1.0)
                   ) -> Figure:
    """Nyquist plots: ``L(jω)`` for ω > 0 (solid) and ω < 0 (dotted), −1 and a margin circle.

    Parameters
    ----------
    curves : mapping of str to NyquistData
        Label → :class:`twodof.design.frequency.NyquistData`; each curve's point nearest −1
        is marked and its distance ``min |1 + L|`` given in the legend.
    title : str
        Figure title (wrapped).
    margin_circle : float or None
        Radius [-] of the circle around −1 drawn dashed: ``|1 + L| = r`` is the maximum
        sensitivity ``1/r`` (0.5: M_s = 2, the bound the paper states for every loop).
    window : (float, float, float, float)
        Real and imaginary limits ``(re_min, re_max, im_min, im_max)`` [-]: the curves of
        loops with an integrator leave any finite window at low frequency.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = new_figure(figsize=(8, 6.5), layout="constrained")
    for i, (label, data) in enumerate(curves.items()):
        color = f"C{i % 10}"
        L = np.asarray(data.response)
        ax.plot(L.real, L.imag, "-", color=color, lw=1.4,
                label=f"{label}: min |1 + L| = {data.min_distance:.3g} at "
                      f"{data.w_min_distance:.3g} rad/s")
        ax.plot(L.real, -L.imag, ":", color=color, lw=1.0)
        point = complex(data.point_min_distance)
        ax.plot([point.real], [point.imag], "o", color=color, mfc="none", ms=7)
    if margin_circle:
        phi = np.linspace(0.0, 2 * np.pi, 361)
        ax.plot(-1 + margin_circle * np.cos(phi), margin_circle * np.sin(phi), "k--", lw=0.8,
                label=f"|1 + L| = {margin_circle:g} (max. sensitivity {1 / margin_circle:g})")
    ax.plot([-1.0], [0.0], "k+", ms=12, mew=2, label="critical point −1")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.axvline(0.0, color="0.6", lw=0.6)
    ax.set_xlim(window[0], window[1])
    ax.set_ylim(window[2], window[3])
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("Re L(jω) [-]")
    ax.set_ylabel("Im L(jω) [-]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0)
    fig.suptitle(textwrap.fill(title, 90), fontsize=10)
    return fig
