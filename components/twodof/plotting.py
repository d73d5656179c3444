"""Figures of scenario results: output and reference above, control effort below."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import pandas as pd

__all__ = ["plot_step_responses"]


def plot_step_responses(
    frames: Mapping[str, pd.DataFrame],
    *,
    output: str,
    reference: str,
    effort: str,
    title: str,
    path: Path,
    time_max: float | None = None,
    components: Sequence[str] = (),
) -> Path:
    """Draw every case's output, reference and effort against time and save a PNG.

    Parameters
    ----------
    frames : mapping of str to DataFrame
        Results by case name; each has a ``time`` column [s] and the named signals.
    output, reference, effort : str
        Column names of the controlled output, its reference and the control effort.
    title : str
        Figure title.
    path : Path
        Where to write the PNG.
    time_max : float, optional
        Right end of the time axis [s] (default: the whole run).
    components : sequence of str
        Further signals (e.g. the parts u_x, u_FF, u_N of a control law) drawn in a third
        panel for the cases that recorded them.

    Returns
    -------
    Path
        ``path``.
    """
    shown = [c for c in components if any(c in f for f in frames.values())]
    rows = 3 if shown else 2
    fig, axes = plt.subplots(rows, 1, sharex=True, figsize=(8, 3 + 1.6 * rows),
                             gridspec_kw={"height_ratios": [3, 2, 2][:rows]})
    ax_y, ax_u = axes[0], axes[1]
    first = next(iter(frames.values()))
    ax_y.plot(first["time"], first[reference], "k--", lw=1, label=f"reference {reference}")
    for case, frame in frames.items():
        dashed = "--" if "1khz" in case else "-"
        (line,) = ax_y.plot(frame["time"], frame[output], dashed, lw=1.4, label=case)
        # a sampled signal recorded at t_k holds over [t_{k-1}, t_k): draw it as steps
        ax_u.step(frame["time"], frame[effort], where="pre", lw=1.0, color=line.get_color(),
                  ls=dashed, label=case)
        if shown:
            for style, name in zip(("-", "--", ":", "-."), shown, strict=False):
                if name in frame:
                    axes[2].step(frame["time"], frame[name], where="pre", ls=style, lw=1.0,
                                 color=line.get_color(), label=f"{case}: {name}")
    ax_y.set_ylabel(output)
    ax_y.legend(loc="lower right", fontsize=7, ncol=2)
    ax_u.set_ylabel(effort)
    if shown:
        axes[2].set_ylabel("control parts")
        axes[2].legend(loc="upper right", fontsize=7)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    if time_max is not None:
        axes[-1].set_xlim(first["time"].iloc[0], time_max)
    ax_y.set_title(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
