"""Skeleton frames published as an OpenNI tracker does: one ``/tf`` message per joint.

:class:`OpenNiTfPublisher` turns a DESIGN section 4 frame in camera space into
``openni_depth_frame`` -> ``<joint>_<user>`` transforms (the inverse of
:mod:`app.ros.tracker`'s mapping). ``python -m app.ros.tf_replay`` replays a
recorded file (Kinect v2 CSV or JSON Lines) at its recorded rate, as a
stand-in for ``openni_tracker`` in tests and the benchmark; ``--second-user``
adds a farther copy of the person as another user.
"""

from __future__ import annotations

import argparse
import time

from app.ros.tracker import PARENT_FRAME
from app.skeleton import JOINT_NAMES


class OpenNiTfPublisher:
    """Publishes camera-space frames on ``/tf`` as ``openni_tracker`` would."""

    def __init__(self, parent_frame: str = PARENT_FRAME, topic: str = "/tf"):
        import rospy
        from geometry_msgs.msg import TransformStamped
        from tf2_msgs.msg import TFMessage

        self.parent_frame = parent_frame
        self._TFMessage, self._TransformStamped = TFMessage, TransformStamped
        self._pub = rospy.Publisher(topic, TFMessage, queue_size=200, tcp_nodelay=True)
        self.published = 0

    def publish(self, joints: dict[str, list[float]], user: int = 1, stamp: float | None = None) -> None:
        """``joints``: name -> [x, y, z] camera space [m]; one message per joint, like the tracker."""
        import rospy

        for name in JOINT_NAMES:
            x, y, z = joints[name]
            tf = self._TransformStamped()
            tf.header.frame_id = self.parent_frame
            tf.header.stamp = rospy.Time.from_sec(time.time() if stamp is None else stamp)
            tf.child_frame_id = f"{name}_{user}"
            tf.transform.translation.x, tf.transform.translation.y, tf.transform.translation.z = z, x, y
            tf.transform.rotation.w = 1.0
            self._pub.publish(self._TFMessage(transforms=[tf]))
        self.published += 1

    def wait_for_subscribers(self, n: int = 1, timeout_s: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout_s
        while self._pub.get_num_connections() < n:
            if time.monotonic() > deadline:
                return False
            time.sleep(0.02)
        return True

    def close(self) -> None:
        self._pub.unregister()


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m app.ros.tf_replay", description=__doc__.split("\n")[0])
    p.add_argument("--master", required=True, help="ROS master URI")
    p.add_argument("file", help="Kinect v2 CSV or JSON Lines skeleton recording (camera frame, metres)")
    p.add_argument("--user", type=int, default=1, help="OpenNI user number of the person")
    p.add_argument(
        "--second-user", type=int, default=None, help="also publish a copy 1 m farther as this user"
    )
    p.add_argument("--loop", action="store_true", help="start over at the end")
    p.add_argument(
        "--hold",
        type=float,
        default=None,
        metavar="S",
        help="after S seconds of the recording, keep publishing that pose at 30 Hz (a person standing still)",
    )
    args = p.parse_args(argv)
    if args.hold is not None and not args.hold >= 0:
        p.error(f"--hold must be a number of seconds >= 0, not {args.hold}")
    from app.ros.settings import RosSettings, init_node
    from app.vision.sources import FileSource

    init_node(RosSettings(master_uri=args.master, ros_ip="127.0.0.1", node_name="openni_tracker_replay"))
    pub = OpenNiTfPublisher()

    def publish(joints: dict[str, list[float]]) -> None:
        pub.publish(joints, args.user)
        if args.second_user is not None:
            far = {n: [x, y, z + 1.0] for n, (x, y, z) in joints.items()}
            pub.publish(far, args.second_user)

    while True:
        t0: float | None = None
        for item in FileSource(args.file, realtime=True):
            raw = item.raw
            if not isinstance(raw, dict) or not isinstance(raw.get("joints"), dict):
                continue  # a malformed row: the real tracker would not send it either
            publish(raw["joints"])
            t = raw.get("t")
            if isinstance(t, int | float):
                t0 = float(t) if t0 is None else t0
            if (
                args.hold is not None
                and isinstance(t, int | float)
                and t0 is not None
                and t - t0 >= args.hold
            ):
                while True:  # the pose held: a person standing still in front of the tracker
                    time.sleep(1 / 30)
                    publish(raw["joints"])
        if not args.loop:
            return 0


if __name__ == "__main__":
    raise SystemExit(main())
