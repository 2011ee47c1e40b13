"""A real Baxter over ROS as the engine's ``RobotSide`` (and its fault report).

:class:`RosBaxter` streams each arm's time-parameterised trajectory as
position commands at ``rate_hz`` (Baxter expects ~100 Hz and leaves position
mode ~0.2 s after the last one), on a thread of its own that samples the
trajectory on the engine's clock. A halt holds each arm where it was last
measured at once (the next command is the hold) and keeps holding.

:meth:`RosBaxter.fault` says why the arm must not move: e-stop, disabled,
robot error, the robot state or the joint states gone quiet, the master lost,
a trajectory refused. The streaming thread halts by itself on a fault, so a
dead master or a stalled engine still stops the arm; the engine ends the
episode and says why (``RobotFault``).
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass

import numpy as np

from app.arms import ARMS, check_arm
from app.clock import Clock
from app.engine.ports import RobotFaultReport
from app.planning.trajectory import JointTrajectory
from app.requests import RepositioningRequest
from app.robot.model import BaxterModel
from app.ros.baxter import JOINT_STATES, HeadDisplay, JointStates, Limb, RobotEnable
from app.ros.master import MasterWatch
from app.ros.settings import RosConnectionError, RosSettings, init_node


@dataclass(frozen=True)
class RosRobotSettings:
    rate_hz: float = 100.0
    """[Hz] position commands per arm while moving or holding."""
    joint_states_timeout_s: float = 0.5
    """[s] joint states quiet this long: a fault (Baxter sends them at 100 Hz: 50 missed)."""
    state_timeout_s: float = 2.0
    """[s] ``/robot/state`` quiet this long: a fault."""
    start_tolerance_rad: float = 0.05
    """[rad] a trajectory must start this close to the measured arm, or it is refused."""
    settle_tolerance_rad: float = 0.02
    """[rad] the arm counts as arrived when every joint is this close to its target."""
    settle_timeout_s: float = 1.0
    """[s] after the trajectory's end, wait at most this long for the arm to arrive."""
    connect_timeout_s: float = 5.0
    """[s] wait this long for the first joint states and robot state."""
    enable: bool = True
    """Enable the robot on start (``/robot/set_super_enable``)."""


@dataclass
class _Arm:
    limb: Limb
    trajectory: JointTrajectory | None = None
    t0: float = 0.0
    hold: np.ndarray | None = None
    """Held position [rad] after an end or a halt (None: never commanded)."""
    t_end: float = -np.inf
    """Engine time [s] at which the commanded motion ends."""


class RosBaxter:
    """Both arms of a real Baxter (or anything speaking its SDK topics)."""

    def __init__(
        self,
        baxter: BaxterModel,
        clock: Clock,
        ros: RosSettings,
        settings: RosRobotSettings = RosRobotSettings(),
        display: bool = True,
    ):
        init_node(ros)
        self.baxter, self.clock, self.settings = baxter, clock, settings
        self.joints = JointStates(settings.joint_states_timeout_s)
        self.enable = RobotEnable(settings.state_timeout_s)
        self.display = HeadDisplay() if display else None
        self._arms = {a: _Arm(Limb(a)) for a in ARMS}
        self.watch = MasterWatch(ros.master_uri)
        self._lock = threading.RLock()
        self._refused: tuple[str, str] | None = None
        self._halted_by_fault: RobotFaultReport | None = None
        self.halt_seq: int | None = None
        """Joint-state count when the last halt was sent (to count the robot's ticks until it stopped)."""
        self._stop = threading.Event()
        self._wait_for_robot(ros)
        if settings.enable:
            self.enable.enable(settings.connect_timeout_s)
        self._thread = threading.Thread(target=self._stream, name="baxter-commands", daemon=True)
        self._thread.start()

    def _wait_for_robot(self, ros: RosSettings) -> None:
        deadline = time.monotonic() + self.settings.connect_timeout_s
        while any(self.joints.arm(a) is None for a in ARMS):
            if time.monotonic() > deadline:
                self.close()
                raise RosConnectionError(
                    f"no joint states of both arms on {JOINT_STATES} from {ros.master_uri} within "
                    f"{self.settings.connect_timeout_s:.0f} s (is the robot on and its SDK running?)"
                )
            time.sleep(0.02)

    # --- the port ------------------------------------------------------------------------

    def q(self, arm: str, t: float) -> np.ndarray:
        """(7,) measured joint positions [rad] of an arm (the last heard)."""
        q = self.joints.arm(check_arm(arm))
        assert q is not None, "joint states are heard before the robot side is built"
        return q

    def execute(self, arm: str, trajectory: JointTrajectory, t: float) -> None:
        """Start streaming ``trajectory`` from time t; refused (a fault) unless it starts at the arm."""
        m = self._arms[check_arm(arm)]
        gap = float(np.max(np.abs(trajectory.start_q - self.q(arm, t))))
        with self._lock:
            if self.fault(t) is not None:
                return  # the engine ends the episode on its next tick; nothing reaches the robot
            if gap > self.settings.start_tolerance_rad:
                self._refused = (
                    "bad_trajectory",
                    f"a {arm} arm trajectory starting {gap:.3f} rad away from the arm was refused "
                    f"(at most {self.settings.start_tolerance_rad} rad)",
                )
                return
            m.trajectory, m.t0, m.t_end = trajectory, t, t + trajectory.duration

    def halt_all(self, t: float) -> float:
        """Hold both arms where they are, at once; returns t (the hold is commanded now)."""
        with self._lock:
            self.halt_seq = None if self.joints.latest is None else self.joints.latest.seq
            for a, m in self._arms.items():
                if m.trajectory is None and m.hold is None:
                    continue  # never commanded: Baxter holds by itself
                fresh = self.joints.fault() is None
                m.hold = self.q(a, t) if fresh or m.limb.last_command is None else m.limb.last_command
                m.trajectory, m.t_end = None, min(m.t_end, t)
                m.limb.command_positions(m.hold)  # now, not at the next tick
        return t

    def is_moving(self, t: float, arm: str | None = None) -> bool:
        """Commanded motion under way, or the arm not yet at its target (up to ``settle_timeout_s``)."""
        arms = ARMS if arm is None else (check_arm(arm),)
        for a in arms:
            m = self._arms[a]
            if t < m.t_end:
                return True
            target = m.hold if m.trajectory is None else m.trajectory.end_q
            settling = target is not None and t < m.t_end + self.settings.settle_timeout_s
            if settling and np.max(np.abs(self.q(a, t) - target)) > self.settings.settle_tolerance_rad:
                return True
        return False

    def settle(self, t: float) -> None:
        """Finished trajectories become holds at their end."""
        with self._lock:
            for m in self._arms.values():
                if m.trajectory is not None and t >= m.t_end:
                    m.hold, m.trajectory = m.trajectory.end_q.copy(), None

    def gripper_positions(self, t: float) -> np.ndarray:
        """(2, 3) world positions [m] of both grippers, from the measured joints."""
        return np.array([self.baxter.arm(a).gripper_se3(self.q(a, t)).translation for a in ARMS])

    def new_episode(self) -> None:
        """Forget a refused trajectory of an earlier episode (the robot's own faults stay)."""
        self._refused = None

    def fault(self, t: float | None = None) -> RobotFaultReport | None:
        """Why the arm must not move now, or None. Quiet streams are transient: they may come back."""
        if self.watch.lost:
            return RobotFaultReport("master_lost", "the ROS master stopped answering")
        quiet = self.joints.fault()
        if quiet is not None:
            return RobotFaultReport(*quiet, transient=True)
        state = self.enable.fault()
        if state is not None:
            return RobotFaultReport(*state, transient=state[0] in ("state_quiet", "no_state"))
        return None if self._refused is None else RobotFaultReport(*self._refused)

    # --- the screen ----------------------------------------------------------------------

    def show_prompt(self, request: RepositioningRequest | None, text: str) -> None:
        """The prompt (words, direction icon) as an image on Baxter's head screen."""
        if self.display is not None:
            from app.screen.render import render_prompt
            from app.screen.state import ScreenState

            self.display.show_rgb(render_prompt(ScreenState.for_request(request, text)))

    # --- streaming -----------------------------------------------------------------------

    def _stream(self) -> None:
        period = 1.0 / self.settings.rate_hz
        due = time.monotonic()
        while not self._stop.is_set():
            f = self.fault()
            if f is not None and self._halted_by_fault is None:
                self.halt_all(self.clock.now())
            self._halted_by_fault = f
            with self._lock:
                now = self.clock.now()
                for m in self._arms.values():
                    if m.trajectory is not None:
                        m.limb.command_positions(
                            m.trajectory.sample(min(now - m.t0, m.trajectory.duration))[0]
                        )
                    elif m.hold is not None:
                        m.limb.command_positions(m.hold)
            due = max(due + period, time.monotonic())
            self._stop.wait(max(0.0, due - time.monotonic()))

    def close(self) -> None:
        """Hold the arms, stop streaming and leave the topics (the robot stays enabled and holds)."""
        if getattr(self, "_thread", None) is not None:
            self.halt_all(self.clock.now())
            self._stop.set()
            self._thread.join(2.0)
        self.watch.close()
        for m in self._arms.values():
            m.limb.close()
        self.joints.close()
        self.enable.close()
        if self.display is not None:
            self.display.close()
