"""Scenarios run in a process of their own against a real rosmaster (rospy: one node per process).

``python tests/support/ros_scenarios.py NAME --master URI [...]`` prints one JSON line
(``RESULT {...}``) that tests/ros/test_real_master.py asserts on. The Baxter stand-in
(:mod:`app.ros.standin`) and the /tf replay run in processes of their own,
started by the tests.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from app.clock import WallClock  # noqa: E402
from app.ros.settings import RosSettings, init_node  # noqa: E402


def _out(result: dict) -> None:
    print("RESULT " + json.dumps(result), flush=True)


class _Stats:
    """The stand-in's /standin/stats, latest first."""

    def __init__(self):
        import rospy
        from std_msgs.msg import String

        self.latest: dict | None = None
        self._sub = rospy.Subscriber("/standin/stats", String, self._on)

    def _on(self, msg) -> None:
        self.latest = json.loads(msg.data)

    def wait(self, timeout_s: float = 5.0) -> dict:
        deadline = time.monotonic() + timeout_s
        while self.latest is None and time.monotonic() < deadline:
            time.sleep(0.02)
        assert self.latest is not None, "no stats from the stand-in"
        return self.latest


def halt(args) -> None:
    """A moving arm halted: how many stand-in ticks until it stands still."""
    from app.planning.trajectory import time_arm_path
    from app.robot.model import default_baxter
    from app.ros.robot_side import RosBaxter

    baxter, clock = default_baxter(), WallClock()
    robot = RosBaxter(baxter, clock, RosSettings(args.master, "127.0.0.1"), display=False)
    speeds: list[tuple[int, float]] = []  # (message count, max |v| of the right arm) per joint state
    names = [f"right_{s}" for s in ("s0", "s1", "e0", "e1", "w0", "w1", "w2")]
    robot.joints.add_listener(
        lambda s: speeds.append((s.seq, max(abs(s.velocities.get(n, 0)) for n in names)))
    )
    q0 = robot.q("right", clock.now())
    q1 = q0 + np.array([0.6, 0, 0, 0, 0, 0, 0.6])
    traj = time_arm_path(baxter.arm("right"), np.array([q0, q1]), 0.25)  # ~2 s: mid-way is clear
    robot.execute("right", traj, clock.now())
    time.sleep(traj.duration / 2)
    moving_before = robot.is_moving(clock.now()) and speeds[-1][1] > 0.1
    robot.halt_all(clock.now())
    seq_halt = robot.halt_seq
    time.sleep(0.5)
    stopped = [seq for seq, v in speeds if seq > seq_halt and v < 1e-9]
    q_a = robot.q("right", clock.now())
    time.sleep(0.3)
    q_b = robot.q("right", clock.now())
    import rospy
    from std_msgs.msg import Float64

    quiet = rospy.Publisher("/standin/quiet", Float64, queue_size=1, latch=True)
    quiet.publish(Float64(1.5))  # the stand-in's joint states pause for 1.5 s
    seen = []
    deadline = time.monotonic() + 4.0
    while time.monotonic() < deadline:
        f = robot.fault()
        seen.append(None if f is None else [f.why, f.transient])
        time.sleep(0.05)
    _out(
        {
            "duration_s": traj.duration,
            "moving_before": bool(moving_before),
            "ticks_to_stop": (stopped[0] - seq_halt) if stopped else None,
            "drift_after_rad": float(np.max(np.abs(q_b - q_a))),
            "short_of_end_rad": float(np.max(np.abs(q1 - q_b))),
            "moving_after": robot.is_moving(clock.now()),
            "faults_while_quiet": [s for s in seen if s is not None][:1],
            "fault_at_end": seen[-1],
        }
    )
    robot.close()


class _PersonOverTf:
    """The simulated person in front of the robot, seen through an OpenNI tracker on /tf.

    A thread publishes the person's frames on /tf as openni_tracker does; the
    engine reads them back through :class:`~app.ros.tracker.OpenNiTfSource`.
    """

    def __init__(self, sim, clock, screens):
        from app.ros.tf_replay import OpenNiTfPublisher
        from app.ros.tracker import OpenNiTfSource
        from app.session.sources import SourceSpec, TrackerSide

        self.sim, self.screens = sim, screens
        self.source = OpenNiTfSource(clock.now)
        self.tracker = TrackerSide(SourceSpec("ros"), clock, self.source)  # the app's own tracker side
        self.pub = OpenNiTfPublisher()
        self.pub.wait_for_subscribers()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._publish, daemon=True)
        self._thread.start()

    def _publish(self) -> None:
        for frame in self.sim.stream():
            if self._stop.is_set():
                return
            if isinstance(frame.get("joints"), dict):
                self.pub.publish(frame["joints"], user=1)

    def show(self, request, text):
        self.sim.show(request, text)
        for s in self.screens:
            s(request, text)

    def frames_until(self, t):
        return self.tracker.frames_until(t)

    def robot_state(self, moving, grippers):
        self.sim.robot_state(moving, grippers)

    def occupancy_grid(self, frame):
        return self.sim.occupancy_grid(frame)

    def close(self):
        self._stop.set()
        self._thread.join(2.0)
        self.source.close()
        self.pub.close()


def _episode(world, robot, clock, on_event=None, max_s: float = 90.0) -> dict:
    from app.body.person import Placement
    from app.engine.episode import Episode, EpisodeSettings
    from app.learning.constraints import ConstraintModel
    from app.simuser.profile import load_profile
    from app.simuser.user import SimulatedUser
    from app.tasks.loader import load_template
    from app.vision.pipeline import VisionPipeline

    profile = load_profile("tall")
    sim = SimulatedUser(profile, world.camera, seed=3, clock=clock, start=Placement(0.75, 0.0, 0.0))
    person = _PersonOverTf(sim, clock, [robot.show_prompt])
    events = []
    halted_at: list[float] = []

    def sink(e):
        events.append(e)
        if on_event is not None:
            on_event(e, halted_at)

    ep = Episode(
        load_template("hat"),
        person,
        robot,
        world.planner,
        VisionPipeline(world.camera),
        world.feasible_sets,
        ConstraintModel(),
        EpisodeSettings(seed=3, max_duration_s=max_s),
        user_name=profile.name,
        sinks=(sink,),
    )
    robot.new_episode()
    due = clock.now()
    while not ep.done:
        ep.tick(clock.now())
        due = max(due + 1 / 30, clock.now())
        clock.sleep_until(due)
    person.close()
    src = person.source
    arms = {e.goal: e.arm for e in events if e.kind == "execution_started"}
    return {
        "outcome": ep.outcome,
        "kinds": [e.kind for e in events],
        "faults": [[e.why, e.message] for e in events if e.kind == "robot_fault"],
        "tf_frames": src.frames,
        "skewed": src.skewed,
        "accepted": ep.vision.accepted,
        "rejected": ep.vision.rejected,
        "frames_published": person.pub.published,
        "t_end": clock.now(),
        "event_t": {e.kind: e.t for e in events},
        "halted_at": halted_at,
        "durations": [e.duration_s for e in events if e.kind == "execution_started"],
        "reached": [[arms.get(e.goal), e.q] for e in events if e.kind == "goal_reached"],
    }


def _go_home(robot, baxter, clock) -> None:
    """Both arms back to their home (the next episode then has a real reach to make)."""
    from app.planning.trajectory import time_arm_path

    for arm in ("left", "right"):
        q = robot.q(arm, clock.now())
        home = baxter.arm(arm).home
        if np.max(np.abs(q - home)) > 1e-3:
            robot.execute(arm, time_arm_path(baxter.arm(arm), np.array([q, home]), 1.0), clock.now())
    while robot.is_moving(clock.now()):
        robot.settle(clock.now())
        time.sleep(0.05)
    robot.settle(clock.now())


def episodes(args) -> None:
    """A hat episode, then one stopped by an e-stop, then one stopped by killing the master."""
    import rospy
    from std_msgs.msg import Bool

    from app.experiments.cli import COARSE
    from app.ros.robot_side import RosBaxter
    from app.session.world import World

    world, clock = World(COARSE), WallClock()
    robot = RosBaxter(world.baxter, clock, RosSettings(args.master, "127.0.0.1"))
    stats = _Stats()
    estop = rospy.Publisher("/standin/estop", Bool, queue_size=1, latch=True)
    result: dict = {}

    ok = _episode(world, robot, clock)
    s = stats.wait()
    time.sleep(0.2)
    s = stats.latest
    ok["standin"] = s
    result["success"] = ok
    _out({"progress": "success"})

    def press(e, marks):
        if e.kind == "execution_started" and not marks:
            marks.append(clock.now())
            estop.publish(Bool(True))

    _go_home(robot, world.baxter, clock)
    stopped = _episode(world, robot, clock, press)
    time.sleep(0.3)
    stopped["moving_after"] = robot.is_moving(clock.now())
    result["estop"] = stopped
    estop.publish(Bool(False))
    robot.enable.wait_for(lambda s: not s.stopped, 5.0)
    robot.enable.enable()

    q_before = {}

    def kill(e, marks):
        if e.kind == "execution_started" and not marks:
            q_before["q"] = robot.q("right", clock.now()).tolist()
            marks.append(clock.now())
            os.killpg(args.master_pgid, signal.SIGKILL)

    _go_home(robot, world.baxter, clock)
    lost = _episode(world, robot, clock, kill)
    speeds = []
    robot.joints.add_listener(lambda smp: speeds.append(max(abs(v) for v in smp.velocities.values())))
    time.sleep(0.5)
    lost["speeds_after"] = speeds[-10:]
    lost["standin"] = stats.latest
    result["master_kill"] = lost
    _out(result)
    os._exit(0)  # the master is gone: rospy's shutdown would wait for it


def tracker(args) -> None:
    """OpenNI frames replayed on /tf, read back; the nearest user, then the other one."""
    from app.ros.tracker import OpenNiTfSource
    from app.vision.pipeline import VisionPipeline

    clock = WallClock()
    init_node(RosSettings(args.master, "127.0.0.1"))
    src = OpenNiTfSource(clock.now)
    deadline = time.monotonic() + 20
    first: list = []
    while len(first) < 30 and time.monotonic() < deadline:
        first += [i.raw for i in src.poll(0.1)]
    src.select_user(2)
    time.sleep(0.2)
    src.poll()
    second: list = []
    while len(second) < 10 and time.monotonic() < deadline:
        second += [i.raw for i in src.poll(0.1)]
    src.select_user(None)  # the nearest again: user 1 takes over from user 2, 1 m nearer
    time.sleep(0.2)
    src.poll()
    third: list = []
    while len(third) < 10 and time.monotonic() < deadline:
        third += [i.raw for i in src.poll(0.1)]
    vision = VisionPipeline()
    bodies = sum(vision.process(f).body is not None for f in first)
    latencies = [clock.now() - f["t"] for f in first]
    _out(
        {
            "users_first": sorted({f["user"] for f in first}),
            "users_second": sorted({f["user"] for f in second}),
            "users_seen": [u.user for u in src.users()],
            "users_third": sorted({f["user"] for f in third}),
            "first": first[:3],
            "torso_z_first": first[-1]["joints"]["torso"][2] if first else None,
            "torso_z_second": second[-1]["joints"]["torso"][2] if second else None,
            "accepted": bodies,
            "n_first": len(first),
            "skewed": src.skewed,
            "latency_median_s": float(np.median(latencies)) if latencies else None,
        }
    )


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("name", choices=["halt", "episodes", "tracker"])
    p.add_argument("--master", required=True)
    p.add_argument("--master-pgid", type=int, default=None)
    args = p.parse_args()
    {"halt": halt, "episodes": episodes, "tracker": tracker}[args.name](args)


if __name__ == "__main__":
    main()
