"""Figures of scenario results: time responses, and frequency responses of designs."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

__all__ = ["plot_frequency_responses", "plot_step_responses"]


def plot_step_responses(
    frames: Mapping[str, pd.DataFrame],
    *,
    output: str,
    reference: str,
    effort: str | None,
    title: str,
    path: Path,
    time_max: float | None = None,
    time_min: float | None = None,
    components: Sequence[str] = (),
    error: bool = False,
) -> Path:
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
    path : Path
        Where to write the PNG.
    time_min, time_max : float, optional
        Ends of the time axis [s] (default: the whole run).
    components : sequence of str
        Further signals (e.g. the parts u_x, u_FF, u_N of a control law, or a disturbance)
        drawn in their own panel for the cases that recorded them.
    error : bool
        Add a panel with the tracking error ``reference − output``.

    Returns
    -------
    Path
        ``path``.
    """
    shown = [c for c in components if any(c in f for f in frames.values())]
    panels = ["y", *(["e"] if error else []), *(["u"] if effort else []),
              *(["parts"] if shown else [])]
    ratios = [3] + [2] * (len(panels) - 1)
    fig, axes = plt.subplots(len(panels), 1, sharex=True,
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
    ax["y"].set_ylabel(output)
    ax["y"].legend(loc="lower right", fontsize=7, ncol=2)
    if error:
        ax["e"].set_ylabel(f"{reference} − {output}")
    if effort:
        ax["u"].set_ylabel(effort)
    if shown:
        ax["parts"].set_ylabel(", ".join(shown) if len(shown) == 1 else "control parts")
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
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _fit_y_to_window(ax: plt.Axes, t0: float, t1: float) -> None:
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


def plot_frequency_responses(
    frequency: np.ndarray,
    panels: Mapping[str, Mapping[str, np.ndarray]],
    *,
    title: str,
    path: Path,
    bounds: Mapping[str, tuple[str, np.ndarray]] | None = None,
    markers: Mapping[str, Mapping[str, tuple[np.ndarray, np.ndarray]]] | None = None,
) -> Path:
    """Magnitude plots in dB, one panel per quantity, one line per structure.

    Parameters
    ----------
    frequency : ndarray, shape (F,)
        [rad/s] Frequency grid.
    panels : mapping
        Panel title → {line label → complex or magnitude response, shape (F,)}.
    title : str
        Figure title.
    path : Path
        Where to write the PNG.
    bounds : mapping, optional
        Panel title → (label, magnitude shape (F,)) of a bound drawn dashed black.
    markers : mapping, optional
        Panel title → {label → (frequencies, magnitudes)} drawn as markers (e.g. gains
        measured by co-simulation).

    Returns
    -------
    Path
        ``path``.
    """
    fig, axes = plt.subplots(len(panels), 1, sharex=True, figsize=(8, 2.6 * len(panels) + 1),
                             squeeze=False)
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
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
