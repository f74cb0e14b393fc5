"""The force/torque trace of one elementary operation beside its nominal
envelope, drawn with matplotlib (Agg backend: headless).

Plain data in (the 15 x 6 trace, the band's low and high per channel), a PNG
out; sim knows nothing of where the band came from.
"""
from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from recall.sim.output import write_replacing

CHANNELS = ("Fx (N)", "Fy (N)", "Fz (N)", "Tx (N m)", "Ty (N m)", "Tz (N m)")


def save_ft_plot(trace: Sequence[Sequence[float]], path: str | Path, title: str,
                 band: tuple[Sequence[float], Sequence[float]] | None = None,
                 subtitle: str = "") -> Path:
    """Six panels, one per channel: the trace and the envelope band."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    n = len(trace)
    xs = list(range(1, n + 1))
    fig, axes = plt.subplots(2, 3, figsize=(11, 5.6), sharex=True)
    for c, ax in enumerate(axes.flat):
        ys = [row[c] for row in trace]
        if band is not None:
            lo, hi = band[0][c], band[1][c]
            ax.axhspan(lo, hi, color="#9ecae1", alpha=0.45, label="nominal envelope")
        ax.plot(xs, ys, color="#c0392b", marker="o", markersize=3, linewidth=1.4, label="reading")
        ax.set_title(CHANNELS[c], fontsize=10)
        ax.grid(alpha=0.3)
        if c >= 3:
            ax.set_xlabel("sample (20 ms apart)")
    axes.flat[0].legend(fontsize=8, loc="best")
    fig.suptitle(title + (f"\n{subtitle}" if subtitle else ""), fontsize=11)
    fig.tight_layout()
    try:
        return write_replacing(path, lambda tmp: fig.savefig(tmp, dpi=110))
    finally:
        plt.close(fig)
