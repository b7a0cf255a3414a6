"""Every shared recording replays to HandFrames that agree with the README and the derived CSV tables."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import pytest

try:  # tests/ is a package when it has __init__.py, a plain folder otherwise
    from tests.hand_fixtures import FRAME_COUNTS, data_file, is_recording, need_data, recordings, stem
except ImportError:
    from hand_fixtures import FRAME_COUNTS, data_file, is_recording, need_data, recordings, stem

from palmpick.hand.sources.formats import RecordingError, iter_messages
from palmpick.hand.sources.lz import LZError, decompress_from_base64
from palmpick.hand.sources.replay import FrameStats, paced, read_recording

FILES = recordings()


def test_the_shared_folder_has_every_recording():
    folder = need_data()
    # 15 recordings as JSON; the 12 leapjs ones also as raw .lz: the manifest, the README and the folder agree
    assert sorted({stem(p) for p in FILES}) == sorted(FRAME_COUNTS)
    assert sum(p.endswith(".lz") for p in FILES) == 12
    on_disk = sorted(
        str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file() and is_recording(str(p))
    )
    assert on_disk == FILES


@pytest.mark.parametrize("rel", [p for p in FILES if p.endswith(".json")], ids=lambda p: Path(p).name)
def test_recording_replays_with_readme_frame_count_and_csv_palms(rel):
    path = data_file(rel)
    stats = FrameStats()
    frames = list(read_recording(path, stats))
    assert len(frames) == FRAME_COUNTS[stem(path)]
    assert stats.dropped == 0 and stats.frames == len(frames)
    ts = [f.timestamp_us for f in frames]
    assert all(b > a for a, b in zip(ts, ts[1:], strict=False))
    # The derived CSV (made independently by the data's curator) lists each (frame, hand)
    table = path.parent.parent / "derived" if path.parent.name == "decoded" else path.parent / "derived"
    rows = list(csv.DictReader((table / f"{stem(path)}.palm.csv").open()))
    by_key = {(f.frame_id, h.id): (f, h) for f in frames for h in f.hands}
    n = 0
    for row in rows:
        if not row["hand_id"]:
            continue
        f, h = by_key[(int(row["frame_id"]), int(row["hand_id"]))]
        assert f.timestamp_us == int(row["timestamp_us"])
        assert h.palm_position == pytest.approx([float(row[f"palm_{a}"]) for a in "xyz"], abs=1e-3)
        assert h.side == (row["hand_type"] or None)
        if row["grab"]:
            assert h.grab_strength == pytest.approx(float(row["grab"]))
        if row["index_tip_x"] and h.fingers and h.fingers[1].type == 1 and row["hand_type"]:
            assert h.fingers[1].tip_position == pytest.approx([float(row[f"index_tip_{a}"]) for a in "xyz"])
        n += 1
    assert n == sum(len(f.hands) for f in frames)


@pytest.mark.parametrize("rel", [p for p in FILES if p.endswith(".lz")], ids=lambda p: Path(p).name)
def test_lz_decoder_is_byte_identical_to_the_decoded_file(rel):
    path = data_file(rel)
    decoded = data_file(rel.replace("/raw/", "/decoded/").removesuffix(".lz"))
    assert decompress_from_base64(path.read_text()) == decoded.read_text(encoding="utf-8")


def test_lz_decoder_agrees_with_the_lzstring_package():
    import lzstring  # a dependency of palmpick (pyproject), so never skipped

    text = data_file("leapjs-playback/raw/wave.json.lz").read_text()
    assert decompress_from_base64(text) == lzstring.LZString().decompressFromBase64(text)
    short = lzstring.LZString().compressToBase64('{"a": [1, 2, 3], "\u00e9": "\u4e2d"}')
    assert decompress_from_base64(short) == '{"a": [1, 2, 3], "\u00e9": "\u4e2d"}'


def test_lz_decoder_rejects_garbage():
    with pytest.raises(LZError):
        decompress_from_base64("not*base64")
    with pytest.raises(LZError):
        decompress_from_base64("N4Ig")  # a truncated stream


def test_raw_lz_and_decoded_replay_to_the_same_frames():
    a = list(read_recording(data_file("leapjs-plugins/raw/finger-tap-54fps.json.lz")))
    b = list(read_recording(data_file("leapjs-plugins/decoded/finger-tap-54fps.json")))
    assert a == b and len(a) == 89


def test_packed_format_2_unpacks_into_full_hands_and_fingers():
    frames = list(read_recording(data_file("leapjs-playback/decoded/pinch-57fps.json")))
    ids = [f.frame_id for f in frames]
    assert {b - a for a, b in zip(ids, ids[1:], strict=False)} == {2}  # README: "Frame ids go up by 2"
    h = frames[0].hands[0]
    assert h.side == "right" and h.confidence == 1 and len(h.fingers) == 5
    assert [f.type for f in h.fingers] == [0, 1, 2, 3, 4]  # v6 pointable.id == handId*10 + type
    assert all(f.id == h.id * 10 + f.type for f in h.fingers)
    assert frames[0].interaction_box.size == (235.247, 235.247, 147.751)
    # README: "Pinch>0.8 from 0.62 to 1.67 s"
    t0 = frames[0].timestamp_us
    pinched = [(f.timestamp_us - t0) / 1e6 for f in frames if f.hands and f.hands[0].pinch_strength > 0.8]
    assert pinched[0] == pytest.approx(0.62, abs=0.03) and pinched[-1] == pytest.approx(1.67, abs=0.03)


def test_v1_data_has_no_side_but_typed_fingers():
    frames = list(read_recording(data_file("jaanga-gestification/leapmotion-01.json")))
    assert all(h.side is None and h.confidence is None for f in frames for h in f.hands)
    five = [h for f in frames for h in f.hands if len(h.fingers) == 5]
    assert five and all(sorted(x.type for x in h.fingers) == [0, 1, 2, 3, 4] for h in five)


def test_gestures_are_kept_for_old_services():
    frames = list(read_recording(data_file("leapjs-playback/decoded/flapping.json")))
    taps = [g for f in frames for g in f.gestures if g["type"] == "keyTap"]
    assert len({g["id"] for g in taps}) == 18  # README: 18 KT


def test_jsonl_of_websocket_messages_counts_bad_lines(tmp_path):
    src = json.loads(data_file("leapjs-playback/decoded/wave.json").read_text())["frames"][:10]
    bad_nan = dict(src[3], hands=[dict(src[3]["hands"][0], palmPosition=[math.nan, 1, 2])])
    lines = [json.dumps({"version": 6, "serviceVersion": "2.3.1"})]
    lines += [json.dumps(f) for f in src[:3]]
    lines += ["{not json", json.dumps(bad_nan), "[1, 2]", json.dumps(src[2])]  # src[2] again: out of order
    lines += [json.dumps({"event": {"type": "deviceEvent", "state": {"attached": True}}})]
    lines += [json.dumps(f) for f in src[4:]]
    p = tmp_path / "s.jsonl"
    p.write_text("\n".join(lines) + "\n")
    stats = FrameStats()
    frames = list(read_recording(p, stats))
    assert [f.frame_id for f in frames] == [src[i]["id"] for i in (0, 1, 2, 4, 5, 6, 7, 8, 9)]
    assert stats.dropped == 4 and stats.other == 2
    assert stats.reasons == {"json": 1, "non_finite": 1, "not_object": 1, "out_of_order": 1}


def test_unreadable_files_raise_recording_error(tmp_path):
    with pytest.raises(RecordingError, match="no such"):
        list(iter_messages(tmp_path / "missing.json"))
    (tmp_path / "x.json").write_text("hello")
    with pytest.raises(RecordingError, match="not JSON"):
        list(iter_messages(tmp_path / "x.json"))
    (tmp_path / "y.json").write_text('{"metadata": {}}')
    with pytest.raises(RecordingError):
        list(iter_messages(tmp_path / "y.json"))
    (tmp_path / "z.json.lz").write_text("@@@@")
    with pytest.raises(RecordingError, match="LZ-string"):
        list(iter_messages(tmp_path / "z.json.lz"))


def test_paced_replay_waits_the_recorded_intervals():
    frames = list(read_recording(data_file("leapjs-playback/decoded/wave.json")))[:20]
    now = [100.0]
    waits: list[float] = []

    def sleep(s: float) -> None:
        waits.append(s)
        now[0] += s

    out = list(paced(frames, speed=2.0, clock=lambda: now[0], sleep=sleep))
    assert out == frames
    span = (frames[-1].timestamp_us - frames[0].timestamp_us) / 1e6
    assert sum(waits) == pytest.approx(span / 2.0)
    assert now[0] - 100.0 == pytest.approx(span / 2.0)
    assert list(paced(frames, speed=0, clock=lambda: now[0], sleep=sleep)) == frames
    assert sum(waits) == pytest.approx(span / 2.0)  # speed 0: no more waiting


def test_leap_data_dir_resolves_outside_the_repo():
    folder = need_data()
    assert (folder / "README.md").is_file()
    assert not folder.is_relative_to(Path(__file__).parents[1].resolve())  # never copied into the repo


def test_the_quirks_of_real_recordings_are_not_errors():
    # README "Data-quality observations": none of these may drop a frame.
    entry = list(read_recording(data_file("leapjs-playback/decoded/rollAndPitchWithEntry.json")))
    speeds = [math.dist(h.palm_velocity, (0, 0, 0)) for f in entry for h in f.hands]
    assert len(entry) == 808 and 900 < max(speeds) < 1000  # the entry spike (~950 mm/s) is data, kept

    path = data_file("jaanga-gestification/leapmotion-03.json")
    msgs = [m for m in iter_messages(path) if isinstance(m, dict)]
    frames = list(read_recording(path))
    attached = [sum(p["handId"] != -1 for p in m["pointables"]) for m in msgs]
    assert sum(len(m["pointables"]) for m in msgs) - sum(attached) == 5  # handId -1 pointables exist...
    assert [sum(len(h.fingers) for h in f.hands) for f in frames] == attached  # ...and are not fingers
    gaps = [b.frame_id - a.frame_id for a, b in zip(frames, frames[1:], strict=False)]
    assert max(gaps) == 106 and len(frames) == 490  # the 0.92 s gap: kept, not an error

    path = data_file("leapjs-playback/decoded/confidence-demo.json")
    raw = [m["hands"][0]["timeVisible"] for m in iter_messages(path) if isinstance(m, dict) and m["hands"]]
    assert max(raw) > 1000 > min(raw)  # timeVisible is corrupt in alternate frames; palmpick does not use it
    assert len(list(read_recording(path))) == 1080

    path = data_file("leapjs-playback/decoded/confidence2.json")
    cfr = [m["currentFrameRate"] for m in iter_messages(path) if isinstance(m, dict)]
    frames = list(read_recording(path))
    delivered = (len(frames) - 1) / ((frames[-1].timestamp_us - frames[0].timestamp_us) / 1e6)
    assert sorted(cfr)[len(cfr) // 2] == pytest.approx(115, abs=2) and delivered == pytest.approx(94, abs=2)
