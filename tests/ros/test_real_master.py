"""The ROS robot port and the OpenNI /tf source against a real rosmaster on 127.0.0.1.

Each test starts its own master on a free port, a Baxter stand-in (its SDK's
topics, in a process of its own) and, where needed, a /tf replay of a shared
Kinect recording; the scenario itself runs in a further process
(tests/support/ros_scenarios.py: rospy can start one node per process). Without ROS
the tests skip, unless DRESSING_REQUIRE_ROS=1 (CI) makes that a failure.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from app.ros.install import missing_modules

ROOT = Path(__file__).resolve().parents[2]
CSV = Path("/work/shared/data/kinect2/joints.csv")

if missing_modules():
    if os.environ.get("DRESSING_REQUIRE_ROS") == "1":
        raise RuntimeError(f"ROS is required here but missing: {missing_modules()} (run `make ros`)")
    pytest.skip(
        f"ROS 1 is not installed ({', '.join(missing_modules())}): `make ros`", allow_module_level=True
    )

from app.bench.ros import stop_process as _stop  # noqa: E402
from app.ros.master import LocalMaster  # noqa: E402


def _spawn(*args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROS_IP": "127.0.0.1"}
    return subprocess.Popen(
        [sys.executable, *args], cwd=ROOT, env=env, stdout=subprocess.PIPE, text=True, start_new_session=True
    )


def _result(p: subprocess.Popen, timeout_s: float) -> dict:
    """The last RESULT line of a scenario process."""
    out, _ = p.communicate(timeout=timeout_s)
    lines = [ln for ln in out.splitlines() if ln.startswith("RESULT ")]
    assert p.returncode == 0 and lines, f"scenario failed (rc {p.returncode}):\n{out[-3000:]}"
    return json.loads(lines[-1][len("RESULT ") :])


@pytest.fixture
def master():
    with LocalMaster() as m:
        yield m


@pytest.fixture
def standin(master):
    p = _spawn("-m", "app.ros.standin", "--master", master.uri)
    yield p
    _stop(p)


def _scenario(name: str, master: LocalMaster, timeout_s: float = 300.0, *extra: str) -> dict:
    p = _spawn("tests/support/ros_scenarios.py", name, "--master", master.uri, *extra)
    try:
        return _result(p, timeout_s)
    finally:
        _stop(p)


def test_a_halt_reaches_the_robot_within_five_of_its_100_hz_ticks(master, standin):
    r = _scenario("halt", master)
    assert r["moving_before"], r
    assert r["ticks_to_stop"] is not None and r["ticks_to_stop"] <= 5, r  # 5 ticks = 50 ms at 100 Hz
    assert r["drift_after_rad"] < 1e-6, r  # and it stays where it stopped
    assert r["short_of_end_rad"] > 0.1, r  # stopped mid-way, not at the trajectory's end
    assert not r["moving_after"], r
    assert r["faults_while_quiet"] == [["joint_states_quiet", True]], r  # joint states paused: transient
    assert r["fault_at_end"] is None, r  # and over once they are back


@pytest.fixture(scope="module")
def episodes():
    """A hat episode, an e-stopped one and one whose master is killed, in one engine process."""
    with LocalMaster() as m:
        standin = _spawn("-m", "app.ros.standin", "--master", m.uri)
        try:
            yield _scenario("episodes", m, 600.0, "--master-pgid", str(m.proc.pid))
        finally:
            _stop(standin)


def test_a_whole_hat_episode_runs_through_ros(episodes):
    r = episodes["success"]
    assert r["outcome"] == "success", r
    assert "execution_started" in r["kinds"] and "goal_reached" in r["kinds"]
    assert r["accepted"] > 30 and r["tf_frames"] >= r["accepted"]  # the person came through /tf
    # One clock here: a "skewed" frame is one delivered > 0.5 s late (the planner holds this process's
    # GIL while it plans, and the machine is shared); a few, not many.
    assert r["skewed"] <= r["tf_frames"] // 10, r
    s = r["standin"]
    assert s["commands"]["right"] > 50 or s["commands"]["left"] > 50  # streamed, not one jump
    assert s["bad_commands"] == 0
    assert s["images"] >= 1 and s["image_size"] == [1024, 600, "bgr8"]  # the prompt on Baxter's screen
    (arm, q_goal), *_ = r["reached"]
    assert max(abs(a - b) for a, b in zip(s["q"][arm], q_goal, strict=True)) < 0.02  # the arm is there


def test_an_estop_on_the_state_topic_ends_the_episode_and_says_why(episodes):
    r = episodes["estop"]
    assert r["outcome"] == "robot_fault", r
    # (on a loaded machine a transient "joint states quiet" may come first: it holds, then clears)
    assert r["faults"] and r["faults"][-1][0] == "estop", r["faults"]
    assert "e-stop" in r["faults"][-1][1]
    assert not r["moving_after"]


def test_killing_the_master_halts_the_arm(episodes):
    r = episodes["master_kill"]
    assert r["outcome"] == "robot_fault", r
    assert r["faults"][-1][0] == "master_lost", r["faults"]
    assert r["speeds_after"] and max(r["speeds_after"]) < 1e-9, r["speeds_after"]  # held still
    s = r["standin"]
    assert s["enabled"] and not s["stopped"]  # the stand-in did not stop by itself: the app held it


@pytest.mark.skipif(not CSV.exists(), reason="the shared Kinect recording is not here")
def test_openni_frames_on_tf_become_skeleton_frames_of_the_nearest_user(master):
    replay = _spawn(
        "-m", "app.ros.tf_replay", "--master", master.uri, str(CSV), "--second-user", "2", "--loop"
    )
    try:
        r = _scenario("tracker", master, 120.0)
    finally:
        _stop(replay)
    assert r["n_first"] >= 30 and r["accepted"] == r["n_first"], r  # every frame valid for the pipeline
    assert r["users_first"] == [1], r  # the nearer copy
    assert r["users_second"] == [2], r  # after select_user(2)
    assert r["users_third"] == [1], r  # back to the nearest after select_user(None)
    assert r["users_seen"] == [1, 2], r  # nearest first
    assert abs(r["torso_z_second"] - r["torso_z_first"] - 1.0) < 0.3, r  # 1 m farther (the person moves)
    assert r["skewed"] == 0
    from app.vision.sources import FileSource

    recorded = [f.raw["joints"] for f in FileSource(CSV) if isinstance(f.raw.get("joints"), dict)]
    assert r["first"][0]["joints"] in recorded  # exactly as recorded, axes and names mapped back


def test_baxters_messages_are_generated_with_the_sdks_checksums(tmp_path):
    """A real Baxter refuses a topic whose message checksum differs from its SDK's."""
    from app.ros import messages

    root = messages.generate(tmp_path)
    assert (root / "baxter_core_msgs" / "msg" / "_JointCommand.py").is_file()
    m = messages.baxter_msgs()
    assert m.JointCommand._md5sum == "19bfec8434dd568ab3c633d187c36f2e"
    assert m.AssemblyState._md5sum == "d7ff2b9fa7d5f688665ce44db4ee2af8"
    assert (m.JointCommand.POSITION_MODE, m.AssemblyState.ESTOP_SOURCE_BRAIN) == (1, 4)


def test_the_ros_benchmark_reports_both_latencies():
    p = subprocess.run(
        [sys.executable, "-m", "app", "bench", "ros", "--quick", "--json"],
        cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["command_echo_ms"]["n"] >= 20 and r["command_echo_ms"]["median"] > 0  # of 30 (a 1 s wait each)
    if CSV.exists():
        tf = r["tf_to_engine_ms"]
        assert tf["n"] >= 20 and tf["p95"] >= tf["median"]


def _acted(kinds: list[str]) -> bool:
    """The person was tracked through /tf (stopped, goals placed) and the engine acted on it."""
    tracked = "user_stopped" in kinds and "goals_instantiated" in kinds
    return tracked and ("request_shown" in kinds or "execution_started" in kinds)


def _kinds(db: Path) -> list[str]:
    import sqlite3

    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=10) as c:
            return [k for (k,) in c.execute("select kind from events order by id")]
    except sqlite3.OperationalError:  # no file or no schema yet
        return []


@pytest.mark.skipif(not CSV.exists(), reason="the shared Kinect recording is not here")
def test_the_app_runs_an_episode_on_ros_hardware(master, standin, tmp_path):
    """`run --robot ros --tracker ros`: the recorded person, seen on /tf, is asked to move or dressed.

    The app runs until the engine has acted (at most ``--headless-seconds``), then gets Ctrl-C."""
    import signal
    import threading
    import time

    # The recording's person never stands still for the engine's settle time (1 s) once they start
    # moving (a 3 cm lean counts as a move): its pose after 0.5 s is held, a person standing still.
    replay = _spawn("-m", "app.ros.tf_replay", "--master", master.uri, str(CSV), "--hold", "0.5")
    db = tmp_path / "episodes.sqlite"
    try:
        p = _spawn(
            *("-m", "app", "run", "--robot", "ros", "--tracker", "ros", "--ros-master-uri", master.uri),
            *("--headless-seconds", "120", "--port", "0", "--coarse", "--db", f"sqlite:///{db}"),
        )
        lines: list[str] = []
        stdout = p.stdout
        assert stdout is not None
        reader = threading.Thread(target=lambda: lines.extend(stdout), daemon=True)
        reader.start()
        while p.poll() is None and not _acted(_kinds(db)):
            time.sleep(0.5)
        if p.poll() is None:
            p.send_signal(signal.SIGINT)  # as Ctrl-C in a terminal
        p.wait(timeout=120)
        reader.join(10)
        out = "".join(lines)
    finally:
        _stop(replay)
    assert p.returncode == 0, out[-2000:]
    assert f"robot: ros, tracker: ros (ROS master {master.uri})" in out
    kinds = _kinds(db)
    assert "user_stopped" in kinds and "goals_instantiated" in kinds, kinds  # tracked through /tf
    assert "request_shown" in kinds or "execution_started" in kinds, kinds  # and the engine acted on it
