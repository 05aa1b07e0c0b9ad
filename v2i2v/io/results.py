"""Result files of a run: config.yaml, passages.parquet, events.parquet, summary.json.

Passages and events are journaled line by line (``*.jsonl``, flushed as they
complete) and the Parquet files are rewritten from the journal every few
passages and when the run ends, so a run stopped with Ctrl-C (or killed)
keeps every finished passage.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
from pathlib import Path
from typing import Any, Iterable

import pandas as pd
import yaml

RUN_FILES = ("config.yaml", "passages.parquet", "passages.jsonl", "events.parquet", "events.jsonl", "summary.json")


class OutputError(ValueError):
    """An output folder that cannot be used."""


def git_commit() -> str:
    """Commit of the v2i2v checkout (``-dirty`` when it has uncommitted changes), or 'unknown'."""
    repo = Path(__file__).resolve().parents[2]
    try:
        sha = subprocess.run(["git", "rev-parse", "HEAD"], cwd=repo, capture_output=True, text=True,
                             timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=repo,
                               capture_output=True, text=True, timeout=5).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return f"{sha}-dirty" if dirty else sha


def _clean(value: Any) -> Any:
    """JSON-safe scalars: NaN and infinities become None."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if hasattr(value, "item"):
        return _clean(value.item())
    return value


def read_jsonl(path: Path) -> list[dict[str, Any]]:
    """Rows of a journal; a last line cut short by a hard kill is ignored."""
    rows = []
    if not path.is_file():
        return rows
    for line in path.read_text().splitlines():
        try:
            rows.append(json.loads(line))
        except json.JSONDecodeError:
            break
    return rows


def _atomic_parquet(frame: pd.DataFrame, path: Path) -> None:
    tmp = path.with_suffix(".parquet.tmp")
    frame.to_parquet(tmp, index=False)
    os.replace(tmp, path)


class RunWriter:
    """Writes one run's files into ``out``; refuses a folder that holds another run."""

    def __init__(self, out: Path, overwrite: bool = False, flush_every: int = 25,
                 passage_columns: Iterable[str] = (), event_columns: Iterable[str] = ()) -> None:
        self.out = Path(out)
        if self.out.exists() and not self.out.is_dir():
            raise OutputError(f"output {self.out} exists and is not a folder")
        existing = [f for f in RUN_FILES if (self.out / f).exists()]
        if existing and not overwrite:
            raise OutputError(f"output folder {self.out} holds another run ({existing[0]}); "
                              "choose another --out or pass --overwrite")
        self.out.mkdir(parents=True, exist_ok=True)
        for f in existing:
            (self.out / f).unlink()
        self.flush_every = flush_every
        self.passage_columns = list(passage_columns)
        self.event_columns = list(event_columns)
        self.passages: list[dict[str, Any]] = []
        self.events: list[dict[str, Any]] = []
        self._pj = open(self.out / "passages.jsonl", "a")
        self._ej = open(self.out / "events.jsonl", "a")
        self._since_flush = 0

    def write_config(self, config: dict[str, Any]) -> None:
        (self.out / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))

    def add_passage(self, row: dict[str, Any]) -> None:
        row = {k: _clean(v) for k, v in row.items()}
        self.passages.append(row)
        self._pj.write(json.dumps(row) + "\n")
        self._pj.flush()
        self._since_flush += 1
        if self._since_flush >= self.flush_every:
            self.flush()

    def add_events(self, rows: Iterable[dict[str, Any]]) -> None:
        for row in rows:
            row = {k: _clean(v) for k, v in row.items()}
            self.events.append(row)
            self._ej.write(json.dumps(row) + "\n")
        self._ej.flush()

    def _frame(self, rows: list[dict[str, Any]], columns: list[str]) -> pd.DataFrame:
        frame = pd.DataFrame(rows)
        for c in columns:
            if c not in frame:
                frame[c] = pd.Series(dtype="float64")
        if columns:
            frame = frame[columns + [c for c in frame.columns if c not in columns]]
        return frame

    def flush(self) -> None:
        """Rewrite the Parquet files from what has been recorded so far."""
        _atomic_parquet(self._frame(self.passages, self.passage_columns), self.out / "passages.parquet")
        _atomic_parquet(self._frame(self.events, self.event_columns), self.out / "events.parquet")
        self._since_flush = 0

    def write_summary(self, summary: dict[str, Any]) -> None:
        clean = {k: _clean(v) if not isinstance(v, dict) else v for k, v in summary.items()}
        (self.out / "summary.json").write_text(json.dumps(clean, indent=2) + "\n")

    def close(self) -> None:
        self.flush()
        self._pj.close()
        self._ej.close()
