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
