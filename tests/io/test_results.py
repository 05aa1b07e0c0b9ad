import json

import pandas as pd
import pytest

from v2i2v.io.results import OutputError, RunWriter, git_commit, read_jsonl


def test_refuses_a_folder_holding_another_run(tmp_path):
    w = RunWriter(tmp_path / "run")
    w.write_config({"seed": 0})
    w.close()
    with pytest.raises(OutputError, match="holds another run"):
        RunWriter(tmp_path / "run")
    w2 = RunWriter(tmp_path / "run", overwrite=True)
    w2.close()
    assert not (tmp_path / "run" / "config.yaml").exists()


def test_passages_survive_without_close(tmp_path):
    """A hard kill leaves the journal; a flush every N passages leaves the Parquet file."""
    w = RunWriter(tmp_path / "run", flush_every=2, passage_columns=["passage", "travel_time_s"])
    for k in range(5):
        w.add_passage({"passage": k, "travel_time_s": 10.0 + k, "min_ttc_s": float("inf")})
    # no close(): simulate a crash
    rows = read_jsonl(tmp_path / "run" / "passages.jsonl")
    assert [r["passage"] for r in rows] == [0, 1, 2, 3, 4]
    assert rows[0]["min_ttc_s"] is None  # JSON has no infinity
    frame = pd.read_parquet(tmp_path / "run" / "passages.parquet")
    assert list(frame["passage"]) == [0, 1, 2, 3]
    w.close()
    assert list(pd.read_parquet(tmp_path / "run" / "passages.parquet")["passage"]) == [0, 1, 2, 3, 4]


def test_truncated_journal_line_is_ignored(tmp_path):
    p = tmp_path / "p.jsonl"
    p.write_text(json.dumps({"a": 1}) + "\n" + '{"a": 2')
    assert read_jsonl(p) == [{"a": 1}]


def test_git_commit_is_a_sha():
    sha = git_commit()
    assert sha == "unknown" or len(sha.split("-")[0]) == 40
