"""The inD reader on small hand-written recordings: the format, each error, the mirror, the lane mapping."""

import numpy as np
import pytest

from v2i2v.learn.data.ind import InDFormatError, read_recording
from v2i2v.learn.data.maneuver import ManeuverConfig, maneuver_of
from v2i2v.learn.data.mapping import MapConfig, map_recording, transform_track
from v2i2v.sites.site import load_site

TRACK_HEADER = ("recordingId,trackId,frame,trackLifetime,xCenter,yCenter,heading,width,length,xVelocity,yVelocity,"
                "xAcceleration,yAcceleration,lonVelocity,latVelocity,lonAcceleration,latAcceleration")


def quarter_turn(n=40, ccw=True):
    """(x, y, heading [deg]) of a car turning 90 deg on a 10 m radius, counter-clockwise or clockwise."""
    a = np.linspace(0, np.pi / 2, n)
    if ccw:  # heading east, turning north (left)
        return 10 * np.sin(a), 10 * (1 - np.cos(a)), np.degrees(a)
    return 10 * np.sin(a), -10 * (1 - np.cos(a)), -np.degrees(a) % 360


def track_rows(tid, frames, xs, ys, hs, speed=5.0):
    rows = []
    for k, (f, x, y, h) in enumerate(zip(frames, xs, ys, hs)):
        vx, vy = speed * np.cos(np.radians(h)), speed * np.sin(np.radians(h))
        rows.append(f"0,{tid},{f},{k},{x:.4f},{y:.4f},{h:.4f},1.8,4.5,{vx:.4f},{vy:.4f},0,0,{speed},0,0,0")
    return rows


def write(folder, tracks_meta=None, tracks=None, meta=None, prefix="07"):
    """A recording of one left-turning car (track 1) and one pedestrian (track 2) unless told otherwise."""
    folder.mkdir(parents=True, exist_ok=True)
    if meta is None:
        meta = ["recordingId,locationId,frameRate,speedLimit", "7,2,25,13.89"]
    x, y, h = quarter_turn()
    if tracks_meta is None:
        tracks_meta = ["recordingId,trackId,initialFrame,finalFrame,numFrames,width,length,class",
                       "7,1,0,39,40,1.8,4.5,car", "7,2,5,14,10,0.0,0.0,pedestrian"]
    if tracks is None:
        tracks = [TRACK_HEADER, *track_rows(1, range(40), x, y, h),
                  *track_rows(2, range(5, 15), np.linspace(0, 1, 10), np.full(10, -5.0), np.full(10, 0.0), 1.2)]
    for name, lines in (("recordingMeta", meta), ("tracksMeta", tracks_meta), ("tracks", tracks)):
        (folder / f"{prefix}_{name}.csv").write_text("\n".join(lines) + "\n")
    return folder


def test_reads_tracks_classes_and_units(tmp_path):
    rec = read_recording(write(tmp_path))
    assert (rec.recording_id, rec.location_id, rec.frame_rate_hz, rec.speed_limit_mps) == (7, 2, 25.0, 13.89)
    car, ped = rec.tracks
    assert (car.track_id, car.cls, len(car), car.first_frame, car.last_frame) == (1, "car", 40, 0, 39)
    assert ped.cls == "pedestrian" and ped.length > 0 and ped.width > 0  # inD gives VRUs no size
    assert car.heading[-1] == pytest.approx(np.pi / 2)
    assert car.is_motor_vehicle and not ped.is_motor_vehicle
    assert rec.n_frames == 40


def test_left_turn_is_counter_clockwise_and_the_threshold_is_configurable(tmp_path):
    car = read_recording(write(tmp_path)).tracks[0]
    assert maneuver_of(car, 25.0) == "left"
    assert maneuver_of(car, 25.0, ManeuverConfig(threshold_deg=100.0)) == "straight"
    x, y, h = quarter_turn(ccw=False)
    right = write(tmp_path / "r", tracks=[TRACK_HEADER, *track_rows(1, range(40), x, y, h),
                                          *track_rows(2, range(5, 15), [0] * 10, [0] * 10, [0] * 10)])
    assert maneuver_of(read_recording(right).tracks[0], 25.0) == "right"


def test_mirror_swaps_left_and_right_and_reflects_positions(tmp_path):
    car = read_recording(write(tmp_path)).tracks[0]
    mirrored = transform_track(car, MapConfig(mirror=True, mirror_axis_x=2.0))
    np.testing.assert_allclose(mirrored.xy[:, 0], 4.0 - car.xy[:, 0])
    np.testing.assert_allclose(mirrored.xy[:, 1], car.xy[:, 1])
    np.testing.assert_allclose(mirrored.velocity[:, 0], -car.velocity[:, 0])
    assert maneuver_of(car, 25.0) == "left" and maneuver_of(mirrored, 25.0) == "right"
    moved = transform_track(car, MapConfig(offset_xy=(1.0, -2.0)))
    np.testing.assert_allclose(moved.xy - car.xy, np.tile([1.0, -2.0], (len(car), 1)))


@pytest.mark.parametrize("part", ["recordingMeta", "tracksMeta", "tracks"])
def test_missing_file_is_named(tmp_path, part):
    folder = write(tmp_path)
    (folder / f"07_{part}.csv").unlink()
    with pytest.raises(InDFormatError, match=rf"07_{part}\.csv: file not found"):
        read_recording(folder, "07")


def test_missing_columns_are_named(tmp_path):
    x, y, h = quarter_turn()
    rows = [",".join(TRACK_HEADER.split(",")[:-2])] + [",".join(r.split(",")[:-2]) for r in
                                                      track_rows(1, range(40), x, y, h)]
    with pytest.raises(InDFormatError, match=r"07_tracks\.csv: missing column\(s\) lonAcceleration, latAcceleration"):
        read_recording(write(tmp_path, tracks=rows))
    with pytest.raises(InDFormatError, match=r"07_recordingMeta\.csv: missing column\(s\) frameRate"):
        read_recording(write(tmp_path / "m", meta=["recordingId,locationId,speedLimit", "7,2,13.89"]))


def test_unknown_class_names_the_row_and_track(tmp_path):
    meta = ["recordingId,trackId,initialFrame,finalFrame,numFrames,width,length,class",
            "7,1,0,39,40,1.8,4.5,car", "7,2,5,14,10,0.0,0.0,tram"]
    with pytest.raises(InDFormatError, match=r"07_tracksMeta\.csv: row 3, track 2: unknown class 'tram'"):
        read_recording(write(tmp_path, tracks_meta=meta))


def test_frames_out_of_order_name_the_row_and_track(tmp_path):
    x, y, h = quarter_turn()
    rows = track_rows(1, range(40), x, y, h)
    rows[10], rows[11] = rows[11], rows[10]  # frames 10 and 11 swapped: file rows 12 and 13
    with pytest.raises(InDFormatError, match=r"07_tracks\.csv: row 13, track 1: frame 10 after frame 11 .*out of order"):
        read_recording(write(tmp_path, tracks=[TRACK_HEADER, *rows, *track_rows(2, range(5, 15), x, y, h)]))


def test_a_gap_in_a_track_names_the_row_and_track(tmp_path):
    x, y, h = quarter_turn()
    ped = track_rows(2, [5, 6, 7, 9, 10, 11, 12, 13, 14, 15], x, y, h)  # frame 8 missing
    with pytest.raises(InDFormatError, match=r"07_tracks\.csv: row 45, track 2: frame 9 follows frame 7 .*gap of 1"):
        read_recording(write(tmp_path, tracks=[TRACK_HEADER, *track_rows(1, range(40), x, y, h), *ped]))


def test_bad_numbers_and_unlisted_tracks_are_errors(tmp_path):
    x, y, h = quarter_turn()
    rows = track_rows(1, range(40), x, y, h)
    rows[3] = rows[3].replace(",4.5,", ",long,", 1)
    with pytest.raises(InDFormatError, match=r"row 5, track 1: length must be a finite number, got 'long'"):
        read_recording(write(tmp_path, tracks=[TRACK_HEADER, *rows]))
    extra = track_rows(3, range(3), x, y, h)
    with pytest.raises(InDFormatError, match=r"track 3: not in 07_tracksMeta\.csv"):
        read_recording(write(tmp_path / "b", tracks=[TRACK_HEADER, *track_rows(1, range(40), x, y, h),
                                                     *track_rows(2, range(5, 15), x, y, h), *extra]))


def test_tracks_map_onto_the_lanes_of_the_site(tmp_path):
    """A car driving east along campus's west arm maps onto the eastbound lane; the pedestrian onto none."""
    site = load_site("campus")
    xs = np.linspace(-60.0, -30.0, 30)
    lane = site.net.getLane("w_in_1")
    y = float(np.mean([p[1] for p in lane.getShape()]))
    rows = [TRACK_HEADER, *track_rows(1, range(30), xs, np.full(30, y), np.zeros(30)),
            *track_rows(2, range(5, 15), np.linspace(0, 1, 10), np.full(10, -5.0), np.zeros(10), 1.2)]
    meta = ["recordingId,trackId,initialFrame,finalFrame,numFrames,width,length,class",
            "7,1,0,29,30,1.8,4.5,car", "7,2,5,14,10,0.0,0.0,pedestrian"]
    rec = map_recording(read_recording(write(tmp_path, tracks_meta=meta, tracks=rows)), site)
    car, ped = rec.tracks
    assert set(car.lane) == {"w_in_1"}
    assert np.all(np.diff(car.lane_pos) > 0)
    assert set(ped.lane) == {""}
    # driving the other way (heading west) it is not on the eastbound lane
    back = [TRACK_HEADER, *track_rows(1, range(30), xs[::-1], np.full(30, y), np.full(30, 180.0)),
            *track_rows(2, range(5, 15), np.zeros(10), np.zeros(10), np.zeros(10))]
    rec = map_recording(read_recording(write(tmp_path / "w", tracks_meta=meta, tracks=back)), site)
    assert "w_in_1" not in set(rec.tracks[0].lane)


def test_a_recording_off_the_net_is_an_error(tmp_path):
    rec = read_recording(write(tmp_path))
    with pytest.raises(InDFormatError, match="no vehicle lies on a lane of site 'campus'"):
        map_recording(rec, load_site("campus"), MapConfig(offset_xy=(5000.0, 5000.0)))
