"""Choosing the robot and tracker of a run, live trackers on the engine clock, robot faults in the engine.

None of these needs ROS: tests/ros/test_real_master.py runs the ROS parts against a real master.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.body.person import Placement
from app.clock import SimulatedClock
from app.engine import events as ev
from app.engine.episode import Episode, EpisodeSettings
from app.engine.ports import RobotFaultReport
from app.engine.simulated_robot import SimulatedBaxter
from app.errors import InvalidInputError
from app.learning.constraints import ConstraintModel
from app.ros import install
from app.ros.baxter import AssemblyStatus
from app.ros.settings import RosSettings
from app.session.sources import SourceSpec
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.tasks.loader import load_template
from app.vision.pipeline import VisionPipeline

CSV = Path("/work/shared/data/kinect2/joints.csv")


def test_the_tracker_choices_of_run_and_a_bad_one_names_the_valid_forms():
    assert SourceSpec.parse("ros") == SourceSpec("ros")
    assert SourceSpec.parse("ws:8765") == SourceSpec("websocket", port=8765)
    assert SourceSpec.parse("sim") == SourceSpec("simulated")
    assert SourceSpec.parse(f"file:{CSV}").kind == "recording"
    assert SourceSpec("ros").label == "OpenNI tracker on ROS /tf"
    for bad in ("kinect", "ros:1"):
        with pytest.raises(InvalidInputError, match="ros, udp:PORT"):
            SourceSpec.parse(bad)
    for bad in ("udp:", "ws:abc"):
        with pytest.raises(InvalidInputError, match="PORT"):
            SourceSpec.parse(bad)


def test_the_ros_source_without_ros_hardware_says_how_to_get_it(sim_world):
    from app.session.runner import SessionRunner

    runner = SessionRunner(world=sim_world, clock=SimulatedClock())
    with pytest.raises(InvalidInputError, match="--tracker ros"):
        runner.choose_source(SourceSpec("ros"))
    assert runner.source.kind == "simulated"


def test_the_robot_without_ros_says_exactly_what_to_install(monkeypatch):
    from app import cli

    monkeypatch.setattr(install, "MODULES", ("rospy_not_installed_here",))
    with pytest.raises(install.RosUnavailableError) as e:
        install.require_ros()
    assert "make ros" in str(e.value) and "apt-get install -y python3-rospy" in str(e.value)
    assert "rospy_not_installed_here" in str(e.value)
    assert cli.main(["run", "--robot", "ros", "--headless-seconds", "1"]) == 2


def test_ros_settings_come_from_options_then_the_environment_and_bad_ones_say_what_is_valid(monkeypatch):
    monkeypatch.setenv("ROS_MASTER_URI", "http://robot.local:11311")
    monkeypatch.setenv("ROS_IP", "192.168.1.20")
    assert RosSettings.from_env() == RosSettings("http://robot.local:11311", "192.168.1.20")
    assert RosSettings.from_env("http://127.0.0.1:11411", "127.0.0.1").master_uri == "http://127.0.0.1:11411"
    with pytest.raises(InvalidInputError, match="http://HOST:PORT"):
        RosSettings("robot.local:11311")
    with pytest.raises(InvalidInputError, match="not an IP address"):
        RosSettings(ros_ip="my-laptop")


def test_the_robot_state_names_why_the_arm_must_not_move():
    def status(**kw):
        base = dict(enabled=True, stopped=False, error=False, estop_button=0, estop_source=0, t_received=0.0)
        return AssemblyStatus(**{**base, **kw})

    assert status().fault() is None
    assert status(stopped=True, enabled=False, estop_button=1, estop_source=1).fault() == (
        "estop",
        "the e-stop button is pressed",
    )
    assert status(stopped=True, estop_button=2, estop_source=4).fault() == (
        "estop",
        "e-stop asserted by a lapse of the brain heartbeat",
    )
    assert status(enabled=False).fault() == ("disabled", "the robot is disabled")
    assert status(error=True).fault()[0] == "robot_error"


class _EStoppedBaxter(SimulatedBaxter):
    """A simulated Baxter whose e-stop is pressed once its arm has moved for ``after_s``."""

    def __init__(self, baxter, after_s: float):
        super().__init__(baxter)
        self.after_s, self.started = after_s, None

    def execute(self, arm, trajectory, t):
        super().execute(arm, trajectory, t)
        self.started = t if self.started is None else self.started

    def fault(self, t):
        if self.started is not None and t - self.started >= self.after_s:
            return RobotFaultReport("estop", "the e-stop button is pressed")
        return None


class _QuietBaxter(_EStoppedBaxter):
    """Its joint states go quiet for a second, once, half a second into its first motion."""

    def fault(self, t):
        if self.started is not None and self.after_s <= t - self.started < self.after_s + 1.0:
            return RobotFaultReport("joint_states_quiet", "the joint states went quiet", transient=True)
        return None


def _run(robot, world, clock, user) -> tuple[Episode, list]:
    events: list = []
    episode = Episode(
        load_template("hat"),
        user,
        robot,
        world.planner,
        VisionPipeline(world.camera),
        world.feasible_sets,
        ConstraintModel(),
        EpisodeSettings(seed=1),
        sinks=(events.append,),
    )
    k = 0
    while not episode.done and k < 30 * 120:
        k += 1
        clock.advance_to(k / 30)
        episode.tick(clock.now())
    return episode, events


def _hat_user(world, clock):
    profile = load_profile("tall")
    return SimulatedUser(profile, world.camera, seed=1, clock=clock, start=Placement(0.75, 0.0, 0.0))


def test_a_robot_fault_halts_the_arm_ends_the_episode_and_says_why(sim_world):
    world, clock = sim_world, SimulatedClock()
    user = _hat_user(world, clock)
    robot = _EStoppedBaxter(world.baxter, after_s=0.5)
    episode, events = _run(robot, world, clock, user)
    assert episode.outcome == "robot_fault"
    fault = next(e for e in events if isinstance(e, ev.RobotFault))
    assert (fault.why, fault.message) == ("estop", "the e-stop button is pressed")
    halted = [e for e in events if isinstance(e, ev.ExecutionHalted)]
    assert halted and halted[-1].why == "estop"
    assert "e-stop" in events[-1].message  # EpisodeFinished says why
    assert user.ground_truth().screen_text == "Please wait for the staff."
    rest = robot.halt_all(clock.now())
    assert not robot.is_moving(rest + 1e-6)  # the arm came to rest where it halted
    arm = next(e.arm for e in events if isinstance(e, ev.ExecutionStarted))
    assert not np.allclose(robot.q(arm, rest), robot.baxter.arm(arm).home)  # it had started to move
    again = ev.event_from_payload(fault.kind, fault.to_payload())
    assert again == fault


def test_joint_states_gone_quiet_hold_the_episode_until_they_are_back_then_it_replans(sim_world):
    world, clock = sim_world, SimulatedClock()
    robot = _QuietBaxter(world.baxter, after_s=0.5)
    episode, events = _run(robot, world, clock, _hat_user(world, clock))
    kinds = [e.kind for e in events]
    fault = next(e for e in events if isinstance(e, ev.RobotFault))
    assert fault.transient and fault.why == "joint_states_quiet"
    assert kinds.index("robot_fault") < kinds.index("robot_back") < kinds.index("execution_resumed")
    halted = next(e for e in events if isinstance(e, ev.ExecutionHalted))
    assert halted.why == "joint_states_quiet"
    back = next(e for e in events if isinstance(e, ev.RobotBack))
    assert back.t - fault.t == pytest.approx(1.0, abs=0.05)
    assert episode.outcome == "success"


def test_a_transient_fault_that_lasts_ends_the_episode(sim_world):
    world, clock = sim_world, SimulatedClock()
    robot = _QuietBaxter(world.baxter, after_s=0.5)
    robot.fault = lambda t: (
        RobotFaultReport("joint_states_quiet", "quiet", transient=True) if robot.started is not None else None
    )
    episode, events = _run(robot, world, clock, _hat_user(world, clock))
    assert episode.outcome == "robot_fault"
    fault = next(e for e in events if isinstance(e, ev.RobotFault))
    assert events[-1].t - fault.t == pytest.approx(EpisodeSettings().robot_lost_timeout_s, abs=0.05)
