"""What every figure module shares: the robots' display names and how a figure is saved.

The plot functions of ``rmin_pin.viz.plots_*`` build their figures with
:mod:`matplotlib.pyplot` and **return the** :class:`~matplotlib.figure.Figure`; given a
``path`` they also save it as PNG. No backend is forced: matplotlib picks one (Agg when
there is no display), a notebook shows the figures inline. A caller that only wants the
file closes the figure (``plt.close(fig)``), as the report and the CLI do.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

__all__ = ["LABELS", "save_figure"]

#: Display names of the built-in robots.
LABELS = {"rmin": "R-Min", "rmin_plus": "R-Min+", "fivebar": "five-bar"}


def save_figure(fig: Figure, path: str | Path | None, dpi: int = 110) -> Figure:
    """Save ``fig`` as PNG at ``path`` (nothing when None) and return it."""
    if path is not None:
        fig.savefig(Path(path), dpi=dpi)
    return fig
