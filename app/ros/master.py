"""A rosmaster of our own on 127.0.0.1 (tests, the benchmark), and a watch on any master.

:class:`LocalMaster` starts Debian's ``rosmaster --core`` on a free port in its
own process group and ends that group on :meth:`close`. :class:`MasterWatch`
asks a master for its pid a few times a second on a thread of its own: ROS's
topic connections are peer to peer and outlive a dead master, so only asking
tells that the ROS graph is gone (DESIGN: a lost master halts the arm).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import threading
import time

from app.loopback import free_port
from app.ros.install import RosUnavailableError
from app.ros.settings import master_reachable


class LocalMaster:
    """``rosmaster --core -p PORT`` on loopback, for as long as this object lives."""

    def __init__(self, port: int | None = None, timeout_s: float = 20.0):
        exe = shutil.which("rosmaster")
        if exe is None:
            raise RosUnavailableError("rosmaster is not installed (Debian package python3-rosmaster)")
        self.port = port or free_port()
        self.uri = f"http://127.0.0.1:{self.port}"
        env = {**os.environ, "ROS_MASTER_URI": self.uri, "ROS_IP": "127.0.0.1"}
        env["ROS_HOME"] = env.get("ROS_HOME", "/tmp/dressing_ros_home")  # its logs, not in $HOME
        self.proc = subprocess.Popen(
            [exe, "--core", "-p", str(self.port), "-w", "3"],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        deadline = time.monotonic() + timeout_s
        while not master_reachable(self.uri, 0.5):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                self.close()
                raise RosUnavailableError(f"rosmaster did not start on {self.uri}")
            time.sleep(0.05)

    def kill(self) -> None:
        """End the master at once (SIGKILL), as a crashed or unplugged master would."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
        self.proc.wait(5)

    def close(self) -> None:
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(5)
            except subprocess.TimeoutExpired:
                self.kill()

    def __enter__(self) -> LocalMaster:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class MasterWatch:
    """``lost`` turns True when the master missed ``misses`` checks in a row (one every ``period_s``).

    A dead master refuses the connection at once (lost in ~0.3 s); a hung or unplugged one is
    lost after ``misses`` x ``timeout_s``. A busy machine can make a live master slow to answer:
    the timeout is generous for that reason.
    """

    def __init__(self, master_uri: str, period_s: float = 0.1, timeout_s: float = 1.5, misses: int = 3):
        self.master_uri, self.period_s, self.timeout_s, self.misses = master_uri, period_s, timeout_s, misses
        self.lost = False
        self._missed = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="ros-master-watch", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            if master_reachable(self.master_uri, self.timeout_s):
                self._missed = 0
                continue
            self._missed += 1
            if self._missed >= self.misses:
                self.lost = True  # stays lost: the node is not re-registered with a new master

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)
