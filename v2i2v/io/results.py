"""Result files of a run: config.yaml, passages.parquet, events.parquet, summary.json.

A run is written into a work folder beside its output folder
(``<out>/../.<name>.partial``) and moved into ``out`` when it closes, so a run
that fails or is killed never leaves a half-written run where the next one
goes. Passages and events are journaled line by line (``*.jsonl``, flushed as
they complete) and the Parquet files are rewritten from the journal every few
passages and when the run ends, so a run stopped with Ctrl-C or SIGTERM keeps
every finished passage, a hard kill leaves the journal in the work folder, and
a run that fails keeps its finished passages there, with its traceback.

An output folder holds a finished run when it has a ``summary.json`` that is not
marked interrupted; only such a run needs ``overwrite`` to be replaced. A run
that never finished (no summary) or was interrupted is replaced by the next.

Every Parquet column has one type in every run: an all-null column is float64,
or string if it is one of ``string_columns``, so the files of many runs read
as one table (``pd.read_parquet([run_a, run_b])``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
from pathlib import Path
from typing import Any, Iterable

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import yaml

RUN_FILES = ("config.yaml", "passages.parquet", "passages.jsonl", "events.parquet", "events.jsonl", "summary.json")


class OutputError(ValueError):
    """An output folder that cannot be used."""


def git_commit() -> str:
    """Commit of the v2i2v checkout (``-dirty`` when it has uncommitted changes), or 'unknown'
    (an installed package is no checkout)."""
    repo = Path(__file__).resolve().parents[2]
    if not (repo / ".git").exists():
        return "unknown"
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


def work_folder(out: Path) -> Path:
    """Where a run for ``out`` is written until it is moved into place."""
    out = Path(out)
    return out.parent / f".{out.name}.partial"


def finished_run(out: Path) -> bool:
    """Whether ``out`` holds a run that finished (a summary not marked interrupted)."""
    path = Path(out) / "summary.json"
    if not path.is_file():
        return False
    try:
        summary = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return True  # an unreadable summary is not ours to throw away
    return not (isinstance(summary, dict) and summary.get("interrupted"))


def check_output(out: Path, overwrite: bool = False) -> None:
    """Raise :class:`OutputError` if a run cannot be written to ``out``."""
    out = Path(out)
    for folder in (out, *out.parents):
        if folder.exists() and not folder.is_dir():
            what = "is a file" if folder == out else f"is below {folder}, which is a file"
            raise OutputError(f"output folder {out} {what}, not a folder")
    if finished_run(out) and not overwrite:
        raise OutputError(f"output folder {out} holds another run (summary.json); "
                          "choose another --out or pass --overwrite")


def table(rows: list[dict[str, Any]], columns: Iterable[str] = (), string_columns: Iterable[str] = ()) -> pa.Table:
    """Rows as an Arrow table: ``columns`` first (present even if no row has them), every
    all-null column typed float64, or string if it is in ``string_columns``."""
    columns, strings = list(columns), set(string_columns)
    frame = pd.DataFrame(rows)
    for c in columns:
        if c not in frame:
            frame[c] = None
    frame = frame[columns + [c for c in frame.columns if c not in columns]]
    data = pa.Table.from_pandas(frame, preserve_index=False)
    for i, name in enumerate(data.column_names):
        col = data.column(i)
        if name in strings and not pa.types.is_string(col.type):
            data = data.set_column(i, name, col.cast(pa.string()))
        elif pa.types.is_null(col.type):
            data = data.set_column(i, name, col.cast(pa.float64()))
    return data.replace_schema_metadata(None)  # no pandas dtypes: the Arrow types decide


class RunWriter:
    """Writes one run's files; they appear in ``out`` when the run is closed (see the module doc).

    Raises :class:`OutputError` if ``out`` is below a file or holds a finished run
    (unless ``overwrite``). Until :meth:`close`, :attr:`folder` is the work folder.
    """

    def __init__(self, out: Path, overwrite: bool = False, flush_every: int = 25,
                 passage_columns: Iterable[str] = (), event_columns: Iterable[str] = (),
                 string_columns: Iterable[str] = ()) -> None:
        self.out = Path(out)
        check_output(self.out, overwrite)
        self.folder = work_folder(self.out)
        try:
            if self.folder.exists():
                shutil.rmtree(self.folder)  # left by a run that was killed
            self.folder.mkdir(parents=True)
        except OSError as exc:
            raise OutputError(f"output folder {self.out}: cannot write beside it ({exc.strerror})") from None
        self.flush_every = flush_every
        self.passage_columns = list(passage_columns)
        self.event_columns = list(event_columns)
        self.string_columns = set(string_columns)
        self.passages: list[dict[str, Any]] = []
        self.events: list[dict[str, Any]] = []
        self._pj = open(self.folder / "passages.jsonl", "a")
        self._ej = open(self.folder / "events.jsonl", "a")
        self._since_flush = 0
        self.closed = False

    def write_config(self, config: dict[str, Any]) -> None:
        (self.folder / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))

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

    def _write_parquet(self, rows: list[dict[str, Any]], columns: list[str], name: str) -> None:
        path = self.folder / name
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(table(rows, columns, self.string_columns), tmp)
        os.replace(tmp, path)

    def flush(self) -> None:
        """Rewrite the Parquet files from what has been recorded so far."""
        self._write_parquet(self.passages, self.passage_columns, "passages.parquet")
        self._write_parquet(self.events, self.event_columns, "events.parquet")
        self._since_flush = 0

    def write_summary(self, summary: dict[str, Any]) -> None:
        """Write summary.json (into ``out`` itself if the run is already closed)."""
        clean = {k: _clean(v) if not isinstance(v, dict) else v for k, v in summary.items()}
        (self.folder / "summary.json").write_text(json.dumps(clean, indent=2) + "\n")

    def close(self) -> None:
        """Write the Parquet files and move the run into ``out`` (replacing the run there)."""
        if self.closed:
            return
        self.flush()
        self._pj.close()
        self._ej.close()
        self.out.mkdir(parents=True, exist_ok=True)
        for name in RUN_FILES:  # files of the replaced run that this one does not have
            if (self.out / name).exists() and not (self.folder / name).exists():
                (self.out / name).unlink()
        for path in self.folder.iterdir():
            os.replace(path, self.out / path.name)
        self.folder.rmdir()
        self.folder = self.out
        self.closed = True

    def abort(self, error: str | None = None) -> bool:
        """End a run that failed. With no finished passage it is thrown away; else its work folder is
        kept, Parquet files written and ``error`` (the traceback) in ``error.txt``, so that nothing
        finished is lost and the failure can be looked into (the next run replaces it, as a killed
        run's). True if the work folder was kept."""
        if self.closed:
            return False
        self._pj.close()
        self._ej.close()
        self.closed = True
        if not self.passages:
            shutil.rmtree(self.folder, ignore_errors=True)
            return False
        self.flush()
        if error:
            (self.folder / "error.txt").write_text(error)
        return True
