"""Figures of scenario results: output and reference above, control effort below."""

from __future__ import annotations

from collections.abc import Mapping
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

    Returns
    -------
    Path
        ``path``.
    """
    fig, (ax_y, ax_u) = plt.subplots(2, 1, sharex=True, figsize=(8, 6),
                                     gridspec_kw={"height_ratios": [3, 2]})
    first = next(iter(frames.values()))
    ax_y.plot(first["time"], first[reference], "k--", lw=1, label=f"reference {reference}")
    for case, frame in frames.items():
        (line,) = ax_y.plot(frame["time"], frame[output], lw=1.4, label=case)
        # a sampled signal recorded at t_k holds over [t_{k-1}, t_k): draw it as steps
        ax_u.step(frame["time"], frame[effort], where="pre", lw=1.0, color=line.get_color(),
                  label=case)
    ax_y.set_ylabel(output)
    ax_y.legend(loc="lower right", fontsize=8)
    ax_y.grid(True, alpha=0.3)
    ax_u.set_ylabel(effort)
    ax_u.set_xlabel("time [s]")
    ax_u.grid(True, alpha=0.3)
    ax_y.set_title(title, fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
