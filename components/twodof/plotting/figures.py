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
from dataclasses import dataclass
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


@dataclass(frozen=True)
class _Signals:
    """What a time-response figure draws, in which panels and in which units.

    Attributes
    ----------
    output, reference : str
        Column names of the controlled output and its reference (drawn in ``y_unit``).
    effort : str or None
        Column name of the control effort (drawn in ``u_unit``), None for no effort panel.
    error : bool
        Whether a panel shows the tracking error (in ``y_unit``).
    y_unit, u_unit : str or None
        Units the output and the effort are drawn in.
    y_factor, u_factor : float
        Their conversion factors from the signals' own units (1 without a display unit).
    parts : mapping of str to (str or None, float)
        Each further signal some case recorded → the unit it is drawn in and its factor.
    part_panels : mapping of str to list of str
        Panel key (``parts0``, ``parts1``, ...) → its further signals: one panel per unit.
    """

    output: str
    reference: str
    effort: str | None
    error: bool
    y_unit: str | None
    y_factor: float
    u_unit: str | None
    u_factor: float
    parts: Mapping[str, tuple[str | None, float]]
    part_panels: Mapping[str, list[str]]

    @property
    def panels(self) -> list[str]:
        """The panels from top to bottom: ``y``, then ``e``, ``u`` and the parts if drawn."""
        return ["y", *(["e"] if self.error else []), *(["u"] if self.effort else []),
                *self.part_panels]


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

    Conventions (:mod:`twodof.plotting.style`): every axis names its quantity and unit; a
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
        Signal → unit to draw it in (:data:`twodof.plotting.style.CONVERSIONS`, e.g. ``rpm``);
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
    diverged = dict(diverged or {})
    signals = _signals(frames, output, reference, effort, components, error, quantities,
                       dict(display_units or {}))
    fig, axes, panel = _response_axes(signals.panels)
    first = next(iter(frames.values()))
    panel["y"].ax.plot(first["time"], signals.y_factor * first[reference], "k--", lw=1,
                       label=f"reference {reference}")
    colours, styles = _case_styles(list(frames))
    times = {case: _draw_case(panel, signals, case, frame, colours[case], styles[case],
                              diverged)
             for case, frame in frames.items()}
    if band is not None and band > 0:
        _draw_settling_band(panel["y"].ax, _final(first, signals), band)
    if error and error_band:
        _draw_error_band(panel["e"].ax, _final(first, signals), error_band)
    if settling and band is not None and band > 0:
        _mark_settling(panel["y"].ax, first, reference, signals.y_factor, band,
                       {c: (v, colours[c]) for c, v in settling.items() if c in colours})
    _label_panels(panel, signals, quantities)
    for a in axes[:, 0]:
        a.grid(True, alpha=0.3)
    _set_time_window(axes[:, 0], first, time_min, time_max)
    for p in panel.values():
        p.fit(bool(diverged))
        p.mark_ends()
    _caption_coinciding(fig, panel, signals, times, axes[-1, 0].get_xlim())
    fig.suptitle(textwrap.fill(title, 110), fontsize=10)
    return fig


def _signals(frames: Mapping[str, pd.DataFrame], output: str, reference: str,
             effort: str | None, components: Sequence[str], error: bool,
             quantities: Mapping[str, Quantity] | None, units: Mapping[str, str]) -> _Signals:
    """Choose the panels and the units to draw in (see :func:`step_response_figure`).

    Only the further signals some case recorded are drawn, one panel per unit among them
    (Fig. 13: u_ref, u_fb in A, y_ref in rad/s).
    """
    from twodof.plotting.style import convert

    y_unit, y_factor = convert(_unit(quantities, output), units.get(output))
    u_unit, u_factor = (convert(_unit(quantities, effort), units.get(effort)) if effort
                        else (None, 1.0))
    shown = [c for c in components if any(c in f for f in frames.values())]
    parts = {c: convert(_unit(quantities, c), units.get(c)) for c in shown}
    groups: dict[str | None, list[str]] = {}
    for name in shown:
        groups.setdefault(parts[name][0], []).append(name)
    return _Signals(output, reference, effort, error, y_unit, y_factor, u_unit, u_factor,
                    parts, {f"parts{i}": names for i, names in enumerate(groups.values())})


def _response_axes(panels: Sequence[str]) -> tuple[Figure, np.ndarray, dict[str, _Panel]]:
    """Create the figure's column of panels sharing the time axis, the first one taller.

    Returns
    -------
    fig : Figure
        The figure, 10 in wide and 3 + 1.6 in per panel high.
    axes : ndarray of Axes, shape (n_panels, 1)
        Its axes from top to bottom.
    panel : dict of str to _Panel
        Panel key (``y``, ``e``, ``u``, ``parts0`` ...) → its panel.
    """
    ratios = [3] + [2] * (len(panels) - 1)
    fig, axes = new_figure(nrows=len(panels), ncols=1, sharex=True,
                           figsize=(10, 3 + 1.6 * len(panels)), layout="constrained",
                           gridspec_kw={"height_ratios": ratios}, squeeze=False)
    return fig, axes, {name: _Panel(axes[i, 0]) for i, name in enumerate(panels)}


def _case_styles(cases: Sequence[str]) -> tuple[dict[str, str], dict[str, str]]:
    """Give each case its family's colour and its variant's line style.

    Returns
    -------
    colours : dict of str to str
        Case → colour (``C0`` ... ``C9``, one per family in order of appearance).
    styles : dict of str to str
        Case → line style: solid for a case without a variant, else one per variant.
    """
    from twodof.plotting.style import LINE_STYLES, families

    kinds = families(list(cases))
    palette: dict[str, str] = {}
    variants: list[str] = []
    for family, variant in kinds.values():
        palette.setdefault(family, f"C{len(palette) % 10}")
        if variant is not None and variant not in variants:
            variants.append(variant)
    colours = {case: palette[family] for case, (family, _) in kinds.items()}
    styles = {case: LINE_STYLES[(variants.index(variant) + 1) % len(LINE_STYLES)]
              if variant else "-" for case, (_, variant) in kinds.items()}
    return colours, styles


def _draw_case(panel: Mapping[str, _Panel], signals: _Signals, case: str,
               frame: pd.DataFrame, color: str, ls: str, diverged: Mapping[str, float]
               ) -> np.ndarray:
    """Draw one case in every panel and note its curves for the limits and the caption.

    A sampled signal recorded at t_k holds over [t_{k-1}, t_k): the effort and the parts
    are drawn as steps. The parts of a run in ``diverged`` (case → time [s] it stopped)
    are not drawn: they tell nothing more.

    Returns
    -------
    ndarray, shape (n,)
        The case's times [s].
    """
    from twodof.plotting.style import LINE_STYLES

    gone = case in diverged
    label = f"{case} (diverged at {diverged[case]:.3g} s)" if gone else case
    t = frame["time"].to_numpy()
    drawn = {"y": signals.y_factor * frame[signals.output].to_numpy()}
    panel["y"].ax.plot(t, drawn["y"], ls=ls, lw=1.4, color=color, label=label)
    if signals.error:
        drawn["e"] = signals.y_factor * (frame[signals.reference]
                                         - frame[signals.output]).to_numpy()
        panel["e"].ax.plot(t, drawn["e"], ls=ls, lw=1.0, color=color)
    if signals.effort:
        drawn["u"] = signals.u_factor * frame[signals.effort].to_numpy()
        panel["u"].ax.step(t, drawn["u"], where="pre", lw=1.0, color=color, ls=ls)
    for key, names in signals.part_panels.items():
        for style, name in zip(LINE_STYLES, names, strict=False):
            if name in frame and not gone:
                values = signals.parts[name][1] * frame[name].to_numpy()
                panel[key].ax.step(t, values, where="pre", ls=style, lw=1.0, color=color)
                panel[key].kept.append(values)
    for name, values in drawn.items():
        panel[name].curves[case] = values
        if gone:
            panel[name].ends.append((float(t[-1]), float(values[-1]), color))
        else:
            panel[name].kept.append(values)
    return t


def _final(frame: pd.DataFrame, signals: _Signals) -> float:
    """Return the reference's last value in ``frame``, in the unit the output is drawn in."""
    return signals.y_factor * float(frame[signals.reference].iloc[-1])


def _draw_settling_band(ax: Axes, final: float, band: float) -> None:
    """Shade ``final ± band·|final|`` (the drawn final reference, ``band`` relative)."""
    half = band * abs(final)
    ax.axhspan(final - half, final + half, color="0.85", zorder=0,
               label=f"±{100 * band:g} % settling band")


def _draw_error_band(ax: Axes, final: float, error_band: float) -> None:
    """Shade the paper's error tolerance ``±error_band·|final|`` and give it a legend."""
    half = error_band * abs(final)
    ax.axhspan(-half, half, color="0.85", zorder=0)
    ax.plot([], [], lw=6, color="0.85",
            label=f"±{100 * error_band:g} % of the final reference (paper)")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, borderaxespad=0.0)


def _label_panels(panel: Mapping[str, _Panel], signals: _Signals,
                  quantities: Mapping[str, Quantity] | None) -> None:
    """Name each panel's quantity and unit, and give the parts and the output legends.

    A display unit is named where it differs from the signal's own; a parts panel of
    several signals is labelled "control parts" and its legend tells them by line style.
    """
    output, effort = signals.output, signals.effort
    panel["y"].ax.set_ylabel(_label(quantities, output, signals.y_unit
                                    if signals.y_unit != _unit(quantities, output) else None))
    if signals.error:
        panel["e"].ax.set_ylabel(f"tracking error\n{signals.reference} − "
                                 f"{output.rpartition('.')[2]} "
                                 f"{_unit_text(signals.y_unit)}".strip())
    if effort:
        panel["u"].ax.set_ylabel(_label(quantities, effort, signals.u_unit
                                        if signals.u_unit != _unit(quantities, effort)
                                        else None))
    for key, names in signals.part_panels.items():
        _label_parts(panel[key].ax, names, signals.parts, quantities)
    panel["y"].ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
                         borderaxespad=0.0)


def _label_parts(ax: Axes, names: Sequence[str],
                 parts: Mapping[str, tuple[str | None, float]],
                 quantities: Mapping[str, Quantity] | None) -> None:
    """Label a parts panel and give it a legend: line style names the part, colour the case."""
    from twodof.plotting.style import LINE_STYLES

    if len(names) == 1:
        only = names[0]
        unit = parts[only][0]
        ax.set_ylabel(_label(quantities, only, unit if unit != _unit(quantities, only)
                             else None))
    else:
        ax.set_ylabel(f"control parts\n{_unit_text(parts[names[0]][0])}".strip())
    for style, name in zip(LINE_STYLES, names, strict=False):
        ax.plot([], [], ls=style, color="0.3", lw=1.0, label=name)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7,
              borderaxespad=0.0, title="colours: cases above", title_fontsize=7)


def _set_time_window(axes: np.ndarray, frame: pd.DataFrame, time_min: float | None,
                     time_max: float | None) -> None:
    """Label the time axis and limit it to ``[time_min, time_max]`` [s] where given.

    ``axes`` (shape (n_panels,)) share the time axis, labelled on the last one. The first
    or last time of ``frame`` stands for an end not given; with a ``time_min`` the y axes
    are rescaled to what the window shows.
    """
    bottom = axes[-1]
    bottom.set_xlabel("time [s]")
    if time_max is None and time_min is None:
        return
    bottom.set_xlim(frame["time"].iloc[0] if time_min is None else time_min,
                    frame["time"].iloc[-1] if time_max is None else time_max)
    if time_min is not None:
        for a in axes:
            _fit_y_to_window(a, *bottom.get_xlim())


def _caption_coinciding(fig: Figure, panel: Mapping[str, _Panel], signals: _Signals,
                        times: Mapping[str, np.ndarray], window: tuple[float, float]) -> None:
    """Name the output and effort curves that coincide within the visible time ``window``.

    Curves coincide or not where they are seen: each is compared between the window's
    ends [s] only. No caption when none coincide.
    """
    from twodof.plotting.style import COINCIDE_FRACTION, coinciding

    lo, hi = window
    notes = []
    for name, what in (("y", signals.output), ("u", signals.effort)):
        if name in panel:
            seen = {c: v[(times[c] >= lo) & (times[c] <= hi)]
                    for c, v in panel[name].curves.items()}
            for group in coinciding(seen):
                notes.append(f"{what}: {' = '.join(group)}")
    if notes:
        fig.supxlabel(f"curves that coincide (within {100 * COINCIDE_FRACTION:g} % of the "
                      "panel's range): "
                      + "; ".join(notes), fontsize=7, wrap=True)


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
