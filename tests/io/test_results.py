import json

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from v2i2v.io.results import OutputError, RunWriter, git_commit, read_jsonl, work_folder
from v2i2v.sim.cosim import EVENT_COLUMNS, PASSAGE_COLUMNS, STRING_COLUMNS


def finished(out, summary=None):
    w = RunWriter(out)
    w.write_config({"seed": 0})
    w.write_summary(summary if summary is not None else {"passages": 0, "interrupted": False})
    w.close()


def test_refuses_a_folder_holding_another_run(tmp_path):
    finished(tmp_path / "run")
    with pytest.raises(OutputError, match="holds another run"):
        RunWriter(tmp_path / "run")
    w2 = RunWriter(tmp_path / "run", overwrite=True)
    assert (tmp_path / "run" / "summary.json").exists()  # the old run stays until the new one is done
    w2.close()
    assert not (tmp_path / "run" / "config.yaml").exists() and not (tmp_path / "run" / "summary.json").exists()


def test_a_run_is_written_beside_out_and_moved_in_when_closed(tmp_path):
    out = tmp_path / "run"
    w = RunWriter(out, passage_columns=["passage"])
    w.add_passage({"passage": 0})
    assert not out.exists() and (work_folder(out) / "passages.jsonl").is_file()
    w.close()
    assert not work_folder(out).exists()
    assert list(pd.read_parquet(out / "passages.parquet")["passage"]) == [0]


def test_an_aborted_run_leaves_nothing(tmp_path):
    out = tmp_path / "run"
    w = RunWriter(out)
    w.write_config({"seed": 0})
    assert not w.abort("Traceback: it failed at once")
    assert not out.exists() and not work_folder(out).exists()


def test_a_run_that_fails_after_finished_passages_keeps_them_and_its_error(tmp_path):
    """A run that raises after some passages (a TraCI error at 205 of 500) loses none of them: they stay
    in the work folder, journal and Parquet, with the traceback; nothing appears in ``out``, and the next
    run replaces the folder without ``overwrite``, as a killed run's."""
    out = tmp_path / "run"
    w = RunWriter(out, passage_columns=["passage"])
    w.write_config({"seed": 0})
    for k in range(3):
        w.add_passage({"passage": k})
    assert w.abort("Traceback (most recent call last): ... TraCIException: Vehicle 'bike.1' is not known.")
    assert not out.exists()
    assert list(pd.read_parquet(work_folder(out) / "passages.parquet")["passage"]) == [0, 1, 2]
    assert "TraCIException" in (work_folder(out) / "error.txt").read_text()
    RunWriter(out).close()  # the rerun takes its place
    assert (out / "passages.parquet").is_file() and not work_folder(out).exists()


@pytest.mark.parametrize("summary", [None, {"passages": 3, "interrupted": True}])
def test_a_run_that_never_finished_is_replaced_without_overwrite(tmp_path, summary):
    """A killed run (journal, no summary) or an interrupted one does not block the rerun."""
    out = tmp_path / "run"
    out.mkdir()
    (out / "passages.jsonl").write_text('{"passage": 0}\n')
    if summary is not None:
        (out / "summary.json").write_text(json.dumps(summary))
    w = RunWriter(out)
    w.write_summary({"passages": 0, "interrupted": False})
    w.close()
    assert json.loads((out / "summary.json").read_text())["interrupted"] is False
    assert read_jsonl(out / "passages.jsonl") == []


def test_a_killed_run_left_in_the_work_folder_is_cleared(tmp_path):
    out = tmp_path / "run"
    work_folder(out).mkdir()
    (work_folder(out) / "passages.jsonl").write_text('{"passage": 7}\n')
    w = RunWriter(out)
    w.close()
    assert read_jsonl(out / "passages.jsonl") == []


def test_out_below_a_regular_file_is_an_error(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match=r"below .*file, which is a file"):
        RunWriter(tmp_path / "file" / "run")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        RunWriter(tmp_path / "file")


def test_passages_survive_without_close(tmp_path):
    """A hard kill leaves the journal; a flush every N passages leaves the Parquet file."""
    w = RunWriter(tmp_path / "run", flush_every=2, passage_columns=["passage", "travel_time_s"])
    for k in range(5):
        w.add_passage({"passage": k, "travel_time_s": 10.0 + k, "min_ttc_s": float("inf")})
    # no close(): simulate a crash
    rows = read_jsonl(w.folder / "passages.jsonl")
    assert [r["passage"] for r in rows] == [0, 1, 2, 3, 4]
    assert rows[0]["min_ttc_s"] is None  # JSON has no infinity
    frame = pd.read_parquet(w.folder / "passages.parquet")
    assert list(frame["passage"]) == [0, 1, 2, 3]
    w.close()
    assert list(pd.read_parquet(tmp_path / "run" / "passages.parquet")["passage"]) == [0, 1, 2, 3, 4]


def test_parquet_columns_keep_one_type_in_every_run(tmp_path):
    """A column null in every row of one run and filled in another has the same type in both,
    so the runs read as one table."""
    def write(out, events, passages):
        w = RunWriter(out, passage_columns=PASSAGE_COLUMNS, event_columns=EVENT_COLUMNS,
                      string_columns=STRING_COLUMNS)
        w.add_events(events)
        for row in passages:
            w.add_passage(row)
        w.close()

    write(tmp_path / "a", [{"time_s": 1.0, "kind": "takeover", "vehicle_id": "cav.0", "other_id": None,
                            "x": 0.0, "y": 0.0, "detail": None}],
          [{"passage": 0, "vehicle_id": "cav.0", "min_pet_s": None, "ended_by": "arrived"}])
    write(tmp_path / "b", [{"time_s": 2.0, "kind": "conflict", "vehicle_id": "cav.1", "other_id": "hdv.3",
                            "x": 1.0, "y": 2.0, "detail": "ttc_s=1.2"}],
          [{"passage": 0, "vehicle_id": "cav.1", "min_pet_s": 0.8, "ended_by": "arrived"}])
    write(tmp_path / "c", [], [])  # nothing at all: every column null
    schema = pq.read_schema(tmp_path / "a" / "events.parquet")
    assert schema.field("other_id").type == pa.string() and schema.field("detail").type == pa.string()
    assert pq.read_schema(tmp_path / "a" / "passages.parquet").field("min_pet_s").type == pa.float64()
    assert pq.read_schema(tmp_path / "c" / "passages.parquet").field("route").type == pa.string()
    runs = [tmp_path / r for r in "abc"]
    events = pd.read_parquet([r / "events.parquet" for r in runs])
    assert list(events["other_id"].fillna("-")) == ["-", "hdv.3"]
    passages = pd.read_parquet([r / "passages.parquet" for r in runs])
    assert passages["min_pet_s"].isna().tolist() == [True, False]


def test_truncated_journal_line_is_ignored(tmp_path):
    p = tmp_path / "p.jsonl"
    p.write_text(json.dumps({"a": 1}) + "\n" + '{"a": 2')
    assert read_jsonl(p) == [{"a": 1}]


def test_git_commit_is_a_sha():
    sha = git_commit()
    assert sha == "unknown" or len(sha.split("-")[0]) == 40
