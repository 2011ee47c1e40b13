"""A stand-in for Baxter's SDK topics, run as its own process (tests and the benchmark).

Only for when no Baxter is attached, and only behind Baxter's real protocol:
it is a ROS node speaking the SDK's topics and message types.

- publishes ``/robot/joint_states`` at ``--rate`` (100 Hz, like Baxter) with every
  arm joint plus ``head_pan`` and ``torso_t0``;
- follows position-mode ``JointCommand``s in time: each joint moves towards its
  commanded position at most at Baxter's joint speed limits; a command older
  than 0.2 s is dropped and the arm holds where it is (Baxter leaves position
  mode likewise); a disabled or e-stopped robot does not move;
- publishes ``/robot/state`` (AssemblyState) at 20 Hz and obeys
  ``/robot/set_super_enable``;
- subscribes ``/robot/xdisplay`` and counts the images it gets.

Test controls (not Baxter's): ``/standin/estop`` (std_msgs/Bool: press or
release the e-stop), ``/standin/quiet`` (std_msgs/Float64: stop the joint
states for that many seconds); ``/standin/stats`` (std_msgs/String, JSON, 10 Hz)
reports ticks, commands, images and the state.

``python -m app.ros.standin --master http://127.0.0.1:PORT``
"""

from __future__ import annotations

import argparse
import json
import threading
import time
from typing import Any

import numpy as np

VMAX = np.array([2.0, 2.0, 2.0, 2.0, 4.0, 4.0, 4.0])  # [rad/s] Baxter's joint speed limits, s0..w2
COMMAND_TIMEOUT_S = 0.2  # [s] Baxter leaves position mode this long after the last command


class StandIn:
    def __init__(self, rate_hz: float = 100.0, q0: dict[str, list[float]] | None = None) -> None:
        import rospy
        from sensor_msgs.msg import Image, JointState
        from std_msgs.msg import Bool, Float64, String

        from app.arms import ARMS
        from app.robot.model import RobotConfig
        from app.ros.baxter import (
            JOINT_STATES,
            ROBOT_STATE,
            SUPER_ENABLE,
            XDISPLAY,
            arm_joint_names,
            command_topic,
        )
        from app.ros.messages import baxter_msgs

        m = baxter_msgs()
        self.rate_hz = rate_hz
        home = q0 or {a: v.tolist() for a, v in RobotConfig.load().home.items()}
        self.names: dict[str, list[str]] = {a: list(arm_joint_names(a)) for a in ARMS}
        self.q: dict[str, np.ndarray] = {a: np.array(home[a], dtype=float) for a in ARMS}
        self.v: dict[str, np.ndarray] = {a: np.zeros(7) for a in ARMS}
        self.target: dict[str, np.ndarray | None] = {a: None for a in ARMS}
        self.t_cmd: dict[str, float] = {a: -np.inf for a in ARMS}
        self.commands: dict[str, int] = {a: 0 for a in ARMS}
        self.bad_commands = 0
        self.enabled, self.stopped = False, False
        self.images = 0
        self.image_size: list[Any] | None = None
        self.quiet_until = 0.0
        self.ticks = 0
        self._lock = threading.Lock()
        self._JointState, self._State, self._String = JointState, m.AssemblyState, String
        self.pub_js = rospy.Publisher(JOINT_STATES, JointState, queue_size=10, tcp_nodelay=True)
        self.pub_state = rospy.Publisher(ROBOT_STATE, m.AssemblyState, queue_size=10)
        self.pub_stats = rospy.Publisher("/standin/stats", String, queue_size=10)
        self.subs = [
            rospy.Subscriber(command_topic(a), m.JointCommand, self._on_command, a, tcp_nodelay=True)
            for a in ARMS
        ]
        self.subs += [
            rospy.Subscriber(SUPER_ENABLE, Bool, self._on_enable),
            rospy.Subscriber(XDISPLAY, Image, self._on_image),
            rospy.Subscriber("/standin/estop", Bool, self._on_estop),
            rospy.Subscriber("/standin/quiet", Float64, self._on_quiet),
        ]

    def _on_command(self, msg: Any, arm: str) -> None:
        m = dict(zip(msg.names, msg.command, strict=False))
        if msg.mode != 1 or any(n not in m for n in self.names[arm]):
            self.bad_commands += 1
            return
        with self._lock:
            self.target[arm] = np.array([m[n] for n in self.names[arm]])
            self.t_cmd[arm] = time.monotonic()
            self.commands[arm] += 1

    def _on_enable(self, msg: Any) -> None:
        with self._lock:
            self.enabled = bool(msg.data) and not self.stopped

    def _on_estop(self, msg: Any) -> None:
        with self._lock:
            self.stopped = bool(msg.data)
            if self.stopped:
                self.enabled = False

    def _on_quiet(self, msg: Any) -> None:
        self.quiet_until = time.monotonic() + float(msg.data)

    def _on_image(self, msg: Any) -> None:
        self.images += 1
        self.image_size = [msg.width, msg.height, msg.encoding]

    def step(self, dt: float) -> None:
        """Move each arm towards its live command at most at VMAX."""
        now = time.monotonic()
        with self._lock:
            for a in self.q:
                live = self.target[a] is not None and now - self.t_cmd[a] <= COMMAND_TIMEOUT_S
                if not (live and self.enabled and not self.stopped):
                    self.v[a] = np.zeros(7)
                    continue
                step = np.clip(self.target[a] - self.q[a], -VMAX * dt, VMAX * dt)
                self.q[a] = self.q[a] + step
                self.v[a] = step / dt
            self.ticks += 1

    def publish(self) -> None:
        import rospy

        if time.monotonic() < self.quiet_until:
            return
        with self._lock:
            names = ["head_pan", *self.names["left"], *self.names["right"], "torso_t0"]
            pos = [0.0, *self.q["left"], *self.q["right"], 0.0]
            vel = [0.0, *self.v["left"], *self.v["right"], 0.0]
        msg = self._JointState(name=names, position=pos, velocity=vel, effort=[0.0] * len(names))
        msg.header.stamp = rospy.Time.now()
        self.pub_js.publish(msg)

    def publish_state(self) -> None:
        with self._lock:
            s = self._State(
                enabled=self.enabled,
                stopped=self.stopped,
                error=False,
                estop_button=1 if self.stopped else 0,
                estop_source=1 if self.stopped else 0,
            )
        self.pub_state.publish(s)

    def stats(self) -> dict[str, Any]:
        with self._lock:
            return {
                "ticks": self.ticks,
                "commands": dict(self.commands),
                "bad_commands": self.bad_commands,
                "images": self.images,
                "image_size": self.image_size,
                "enabled": self.enabled,
                "stopped": self.stopped,
                "q": {a: q.tolist() for a, q in self.q.items()},
            }

    def run(self) -> None:
        import rospy

        dt = 1.0 / self.rate_hz
        due = time.monotonic()
        while not rospy.is_shutdown():
            self.step(dt)
            self.publish()
            if self.ticks % max(1, round(self.rate_hz / 20)) == 0:
                self.publish_state()
            if self.ticks % max(1, round(self.rate_hz / 10)) == 0:
                self.pub_stats.publish(self._String(json.dumps(self.stats())))
            due = max(due + dt, time.monotonic())
            time.sleep(max(0.0, due - time.monotonic()))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m app.ros.standin", description=__doc__.split("\n")[0])
    p.add_argument("--master", required=True, help="ROS master URI")
    p.add_argument("--rate", type=float, default=100.0, help="joint state rate [Hz]")
    p.add_argument("--q0", default=None, help='JSON {"left": [7], "right": [7]} start positions [rad]')
    args = p.parse_args(argv)
    from app.ros.settings import RosSettings, init_node

    init_node(RosSettings(master_uri=args.master, ros_ip="127.0.0.1", node_name="baxter_standin"))
    StandIn(args.rate, json.loads(args.q0) if args.q0 else None).run()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
