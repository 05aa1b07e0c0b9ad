"""``v2i2v record`` on short real campus runs: the recording reads back, manoeuvres match the
routes, the same seed gives the same files, the drivers' reaction time can be set, and the
transitions made from it (single- and multi-CAV)."""

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from v2i2v.cli import app
from v2i2v.learn.data.dataset import TRANSITIONS_FILE, build_transitions, transitions_for
from v2i2v.learn.data.ind import read_recording
from v2i2v.learn.data.maneuver import maneuver_of
from v2i2v.learn.data.record import RecordConfig, record, recorded_site, simulate_tracks
from v2i2v.learn.data.replay import ReplayConfig
from v2i2v.learn.data.transitions import MANEUVERS, Transitions
from v2i2v.codec.observation import COLUMN, N_FEATURES
from v2i2v.sites.site import load_site

CLASS_OF_TYPE = {"hdv": "car", "bike": "bicycle", "ped": "pedestrian"}
SHORT = RecordConfig(site="campus", minutes=1.5, seed=3, warmup_s=30.0)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    folder = tmp_path_factory.mktemp("campus")
    files = record(SHORT, folder)
    return folder, files


def test_recording_loads_back_with_the_same_tracks_and_classes(recorded):
    folder, files = recorded
    made, sumo = simulate_tracks(SHORT)  # the same seed: the tracks as the recorder held them
    back = read_recording(folder)
    assert back.frame_rate_hz == 25.0 and back.n_frames == SHORT.n_frames
    assert [t.track_id for t in back.tracks] == [t.track_id for t in made.tracks]
    assert [t.cls for t in back.tracks] == [t.cls for t in made.tracks]
    for a, b in zip(made.tracks, back.tracks):
        np.testing.assert_array_equal(a.frames, b.frames)
        np.testing.assert_allclose(a.xy, b.xy, atol=1e-4)
        np.testing.assert_allclose(np.cos(a.heading - b.heading), 1.0, atol=1e-8)
    # classes as SUMO had them: every HDV a car, cyclists and pedestrians included
    types = dict(zip(sumo.trackId, sumo.type))
    assert all(CLASS_OF_TYPE[types[t.track_id]] == t.cls for t in back.tracks)
    assert {"car", "bicycle", "pedestrian"} <= {t.cls for t in back.tracks}


def test_manoeuvres_agree_with_the_routes(recorded):
    folder, files = recorded
    rec = read_recording(folder)
    sumo = pd.read_csv(files["sumoTracks"]).set_index("trackId")
    complete = [t for t in rec.tracks if t.cls in ("car", "bicycle")
                and t.first_frame > 0 and t.last_frame < rec.n_frames - 1]
    assert len(complete) >= 5
    for t in complete:
        assert maneuver_of(t, rec.frame_rate_hz) == sumo.loc[t.track_id, "maneuver"], (t.track_id, sumo.loc[t.track_id, "route"])
    assert {maneuver_of(t, rec.frame_rate_hz) for t in complete} >= {"left", "straight"}


def test_same_seed_gives_the_same_recording(tmp_path):
    config = RecordConfig(site="campus", minutes=0.3, seed=5, warmup_s=10.0)
    a, b = record(config, tmp_path / "a"), record(config, tmp_path / "b")
    for part in ("recordingMeta", "tracksMeta", "tracks"):
        assert a[part].read_bytes() == b[part].read_bytes(), part
    other = record(RecordConfig(site="campus", minutes=0.3, seed=6, warmup_s=10.0), tmp_path / "c")
    assert other["tracks"].read_bytes() != a["tracks"].read_bytes()


def _accel_change_share(folder) -> float:
    """Share of frame-to-frame steps in which a car's recorded acceleration changes."""
    cars = [t for t in read_recording(folder).tracks if t.cls == "car"]
    return float(np.mean(np.concatenate([np.abs(np.diff(t.accel)) > 1e-9 for t in cars])))


def test_action_step_sets_how_often_the_drivers_change_their_acceleration(tmp_path):
    assert load_site("campus").config.hdv.reaction_time_s == 0.75
    base = RecordConfig(site="campus", minutes=0.3, seed=5, warmup_s=10.0)
    quick = RecordConfig(site="campus", minutes=0.3, seed=5, warmup_s=10.0, action_step_s=0.1)
    assert recorded_site(base).config.hdv.reaction_time_s == 0.75
    assert recorded_site(quick).config.hdv.reaction_time_s == 0.1
    assert recorded_site(quick).config.cav == recorded_site(base).config.cav
    slow_files, quick_files = record(base, tmp_path / "slow"), record(quick, tmp_path / "quick")
    # 0.75 s: one change in 15 SUMO steps; 0.1 s: one in 2 (the frames interpolate the steps)
    assert _accel_change_share(tmp_path / "quick") > 2.0 * _accel_change_share(tmp_path / "slow")
    assert json.loads(quick_files["provenance"].read_text())["hdv_action_step_s"] == 0.1
    assert json.loads(slow_files["provenance"].read_text())["hdv_action_step_s"] == 0.75
    for bad in (0.12, 0.0, 0.025):
        with pytest.raises(ValueError, match="action_step_s must be a whole multiple"):
            RecordConfig(site="campus", action_step_s=bad)


def test_transitions_from_the_recording(recorded):
    folder, _ = recorded
    t = transitions_for(folder)
    n = len(t)
    assert n > 100
    assert t.tokens.shape == t.next_tokens.shape == (n, 32, N_FEATURES) and t.action.shape == (n, 2)
    assert np.all(np.abs(t.action) <= 1.0) and np.isfinite(t.reward).all()
    assert t.mask[:, 0].all() and t.tokens[:, 0, 0].min() == 1.0  # row 0: the controlled CAV
    assert t.tokens[:, 1:, 0].max() == 0.0  # no other controlled CAV
    # one episode per ego: done on its last row only, one manoeuvre per track
    for track in np.unique(t.track):
        rows = np.flatnonzero(t.track == track)
        assert np.all(np.diff(rows) == 1) and t.done[rows].tolist() == [False] * (len(rows) - 1) + [True]
        assert len(set(t.maneuver[rows].tolist())) == 1
    rep = t.meta["replay"]
    assert sum(rep["transitions"].values()) == n and set(rep["transitions"]) == set(MANEUVERS)
    assert rep["route_agreement"]["disagree"] == 0 and rep["route_agreement"]["agree"] > 0
    assert rep["accel_rms_mps2"] < 1e-6  # the mapping reproduces the interval's mean acceleration
    assert rep["position_rms_m"] < 0.3 and rep["lateral_speed_rms_mps"] < 0.3
    # the file is kept and reused; another replay config rebuilds it
    stamp = (folder / TRANSITIONS_FILE).stat().st_mtime_ns
    again = transitions_for(folder)
    assert again.fingerprint == t.fingerprint and (folder / TRANSITIONS_FILE).stat().st_mtime_ns == stamp
    slower = transitions_for(folder, config=ReplayConfig(decision_interval_s=0.2))
    assert len(slower) < n and slower.meta["source_key"] != t.meta["source_key"]


def test_multi_cav_transitions_label_every_controlled_cav(recorded):
    folder, _ = recorded
    site = load_site("campus")
    single = build_transitions(folder, site)
    multi = build_transitions(folder, site, config=ReplayConfig(multi_cav=True))
    # the same egos, decisions, actions and rewards: only the observation's CAVs and their labels differ
    for name in ("action", "reward", "done", "track", "maneuver", "mask"):
        np.testing.assert_array_equal(getattr(multi, name), getattr(single, name), err_msg=name)
    assert not single.multi_cav and multi.multi_cav and multi.fingerprint != single.fingerprint
    counts = multi.label_mask.sum(1)
    assert counts.min() == 1 and counts.max() >= 3 and (counts > 1).mean() > 0.3
    # the labelled rows are exactly the controlled CAVs of the observation, the ego in row 0
    controlled = multi.tokens[..., COLUMN["is_controlled_cav"]] == 1.0
    np.testing.assert_array_equal(controlled, multi.label_mask)
    assert multi.meta["replay"]["labelled_rows_per_transition"] == pytest.approx(counts.mean())
    # each row's label is its vehicle's own action at that decision: that vehicle's own
    # transition of the same scene has the same token, in row 0, and that action
    own = {(int(k), multi.tokens[i, 0].tobytes()): multi.action[i] for i, k in enumerate(multi.track)}
    i, r = np.nonzero(multi.label_mask[:, 1:])
    for i, r in zip(i, r + 1):
        np.testing.assert_array_equal(own[(int(multi.label_track[i, r]), multi.tokens[i, r].tobytes())],
                                      multi.labels[i, r])


def test_record_command_writes_recording_and_transitions(tmp_path):
    runner = CliRunner()
    out = tmp_path / "d"
    args = ["record", "--site", "campus", "--minutes", "0.4", "--warmup", "20", "--seed", "1", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert {"00_recordingMeta.csv", "00_tracksMeta.csv", "00_tracks.csv", TRANSITIONS_FILE} <= {p.name for p in out.iterdir()}
    again = runner.invoke(app, args)
    assert again.exit_code == 2 and "--overwrite" in again.output
    bad = runner.invoke(app, ["record", "--site", "campus", "--minutes", "0", "--out", str(tmp_path / "e")])
    assert bad.exit_code == 2 and "--minutes must be positive" in bad.output
    bad = runner.invoke(app, ["record", "--site", "campus", "--action-step", "0.12", "--out", str(tmp_path / "e")])
    assert bad.exit_code == 2 and "--action-step must be a whole multiple" in bad.output
    rebuilt = runner.invoke(app, ["transitions", "--data", str(out), "--rebuild"])
    assert rebuilt.exit_code == 0, rebuilt.output
    assert "transitions" in rebuilt.output
    single = Transitions.load(out / TRANSITIONS_FILE)
    multi = runner.invoke(app, ["transitions", "--data", str(out), "--multi-cav"])
    assert multi.exit_code == 0, multi.output
    rebuilt_multi = Transitions.load(out / TRANSITIONS_FILE)  # the flag is part of the cache key: rebuilt
    assert single.labels is None and rebuilt_multi.labels is not None
    assert rebuilt_multi.meta["source_key"] != single.meta["source_key"]
