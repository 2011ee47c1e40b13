"""``python -m app vision analyze``: segments of a recording, JSON keys, errors."""

from __future__ import annotations

import json

import pytest

from app.cli import main


def _run(capsys, *argv) -> tuple[int, str, str]:
    code = main(["vision", "analyze", *map(str, argv)])
    out, err = capsys.readouterr()
    return code, out, err


def test_json_report_of_a_real_recording(capsys, kinect2_recording):
    code, out, _ = _run(capsys, kinect2_recording("joints"), "--json")
    assert code == 0
    report = json.loads(out)
    assert set(report) >= {"frames", "rejected", "duration_s", "parts"}
    # a Kinect v2 recording, checked with the Kinect v2's depth range: the last 61 frames (the
    # person 0.6-0.8 m from the sensor, a foot inferred below it) are kept
    assert report["frames"] == 371 and report["rejected"] == {}
    assert report["duration_s"] == pytest.approx(12.4, abs=0.05)
    assert set(report["parts"]) == {"head", "torso", "left_arm", "right_arm", "user"}
    for part in report["parts"].values():
        segs = part["segments"]
        assert segs[0]["state"] == "moving" and segs[0]["start_s"] == 0.0
        assert segs[-1]["end_s"] == report["duration_s"]
        for a, b in zip(segs, segs[1:], strict=False):
            assert a["end_s"] == b["start_s"] and a["state"] != b["state"]
        assert all(set(s) == {"state", "start_s", "end_s", "mean_position"} for s in segs)
    torso = report["parts"]["torso"]["segments"]
    standing = max(torso, key=lambda s: s["end_s"] - s["start_s"])
    assert standing["state"] == "stopped" and standing["end_s"] - standing["start_s"] > 6.0
    # in world, a person ~1.3 m in front of Baxter's head camera
    assert 1.0 < standing["mean_position"][0] < 1.6


def test_the_head_kinect_v1_cannot_see_the_close_frames_and_unknown_cameras_are_named(
    capsys, kinect2_recording
):
    code, out, _ = _run(capsys, kinect2_recording("joints"), "--json", "--camera", "kinect_head")
    report = json.loads(out)
    assert code == 0 and report["frames"] == 316 and report["rejected"] == {"out_of_range": 55}
    code, out, _ = _run(
        capsys, kinect2_recording("joints"), "--json", "--camera", "models/camera/kinect_v2.toml"
    )
    assert code == 0 and json.loads(out)["frames"] == 371
    code, _, err = _run(capsys, kinect2_recording("joints"), "--camera", "kinect_v9")
    assert code == 2 and "kinect_v9" in err and "kinect_v2" in err


def test_camera_frame_positions_and_stop_settings(capsys, kinect2_recording):
    code, out, _ = _run(
        capsys, kinect2_recording("Ges06_chickenwing"), "--json", "--frame", "camera", "--gamma", "1.0"
    )
    report = json.loads(out)
    head = report["parts"]["head"]["segments"]
    assert code == 0 and head[1]["state"] == "stopped" and head[1]["start_s"] >= 1.0
    assert 2.5 < head[1]["mean_position"][2] < 2.8  # depth from the sensor [m]

    def stopped_s(*options) -> float:
        _, out, _ = _run(capsys, kinect2_recording("Ges06_chickenwing"), "--json", *options)
        segs = json.loads(out)["parts"]["torso"]["segments"]
        return sum(s["end_s"] - s["start_s"] for s in segs if s["state"] == "stopped")

    assert stopped_s() > 4.0  # the torso stands still through the gesture
    assert stopped_s("--epsilon", "0.005") < 1.0  # a 5 mm threshold sees the Kinect's jitter as motion


def test_text_report(capsys, kinect2_recording):
    code, out, _ = _run(capsys, kinect2_recording("Ges02_balancinghands"))
    assert code == 0 and "frames over" in out and "right_arm:" in out and "stopped" in out


def test_a_file_without_a_valid_frame_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.jsonl"
    path.write_text('{"t": 0}\nnot json\n')
    code, out, err = _run(capsys, path, "--json")
    assert code == 2 and out == ""
    assert err.count("\n") == 1 and "no valid skeleton frame" in err and "not_json: 1" in err
    code, _, err = _run(capsys, tmp_path / "missing.jsonl")
    assert code == 2 and "does not exist" in err
    code, _, err = _run(capsys, path, "--gamma", "-1")
    assert code == 2 and "gamma" in err
