"""Training logs on disk: the rows as CSV and pyplot for a picture of them (both trainers)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence


def write_log(rows: Sequence[dict[str, Any]], csv_path: Path, png_path: Path | None):
    """Write ``rows`` to ``csv_path``; return (the rows as a DataFrame, pyplot on the Agg backend), or
    (frame, None) when no picture is asked for or there is nothing to draw."""
    import pandas as pd

    frame = pd.DataFrame(list(rows))
    csv_path.parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(csv_path, index=False)
    if png_path is None or frame.empty:
        return frame, None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return frame, plt


def save_figure(fig, axes, png_path: Path, xlabel: str) -> None:
    """Label, grid and legend every axis, then write ``fig`` to ``png_path`` and close it."""
    import matplotlib.pyplot as plt

    for ax in axes:
        ax.set_xlabel(xlabel)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    png_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
