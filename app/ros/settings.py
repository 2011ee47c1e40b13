"""Where the ROS master is and how this node is reached: from options, else the environment.

rospy reads ``ROS_MASTER_URI`` and ``ROS_IP`` from the environment when its
node starts, and a process can start one node only (:func:`init_node`).
"""

from __future__ import annotations

import ipaddress
import os
import threading
import urllib.parse
from dataclasses import dataclass
from typing import Any

from app.errors import InvalidInputError
from app.ros.install import require_ros

DEFAULT_MASTER = "http://localhost:11311"


@dataclass(frozen=True)
class RosSettings:
    master_uri: str = DEFAULT_MASTER
    """The master's XML-RPC URI, ``http://HOST:PORT`` (Baxter's: ``http://<robot>.local:11311``)."""
    ros_ip: str | None = None
    """This machine's address as the robot must reach it (ROS_IP); None: rospy's default (hostname)."""
    node_name: str = "dressing_assistant"

    def __post_init__(self) -> None:
        u = urllib.parse.urlparse(self.master_uri)
        try:
            port = u.port
        except ValueError:
            port = None
        if u.scheme != "http" or not u.hostname or port is None:
            raise InvalidInputError(
                f"ROS master URI {self.master_uri!r} is not valid (valid: http://HOST:PORT, "
                f"e.g. {DEFAULT_MASTER} or http://011502P0001.local:11311)"
            )
        if self.ros_ip is not None:
            try:
                ipaddress.ip_address(self.ros_ip)
            except ValueError:
                raise InvalidInputError(
                    f"ROS_IP {self.ros_ip!r} is not an IP address (valid: this machine's address on "
                    "the robot's network, e.g. 192.168.1.20; 127.0.0.1 for a master on this machine)"
                ) from None

    @classmethod
    def from_env(cls, master_uri: str | None = None, ros_ip: str | None = None, **kw: Any) -> RosSettings:
        """Options first, then ``ROS_MASTER_URI`` / ``ROS_IP`` of the environment, then defaults."""
        return cls(
            master_uri=master_uri or os.environ.get("ROS_MASTER_URI") or DEFAULT_MASTER,
            ros_ip=ros_ip or os.environ.get("ROS_IP") or None,
            **kw,
        )


_node: RosSettings | None = None
_node_lock = threading.Lock()


def init_node(settings: RosSettings, anonymous: bool = True) -> None:
    """Start this process's node once (later calls must name the same master)."""
    global _node
    require_ros()
    with _node_lock:
        if _node is not None:
            if _node.master_uri != settings.master_uri:
                raise InvalidInputError(
                    f"this process's ROS node already talks to {_node.master_uri}; "
                    f"cannot also use {settings.master_uri} (one node per process)"
                )
            return
        os.environ["ROS_MASTER_URI"] = settings.master_uri
        if settings.ros_ip:
            os.environ["ROS_IP"] = settings.ros_ip
        import rospy

        if not master_reachable(settings.master_uri):
            raise RosConnectionError(
                f"no ROS master answers at {settings.master_uri} (is the robot on, ROS_MASTER_URI "
                "right, and this machine on its network?)"
            )
        # The app owns SIGINT (disable_signals); no rosout log node is needed.
        rospy.init_node(settings.node_name, anonymous=anonymous, disable_signals=True, disable_rosout=True)
        _node = settings


class RosConnectionError(InvalidInputError):
    """The ROS master cannot be reached."""


def master_reachable(master_uri: str, timeout_s: float = 1.0) -> bool:
    """True when the master answers ``getPid`` within ``timeout_s`` [s]."""
    import http.client
    import xmlrpc.client

    class _Transport(xmlrpc.client.Transport):
        def make_connection(self, host: Any) -> http.client.HTTPConnection:
            conn = http.client.HTTPConnection(host, timeout=timeout_s)
            self._connection = host, conn
            return conn

    try:
        answer: Any = xmlrpc.client.ServerProxy(master_uri, transport=_Transport()).getPid("/dressing_probe")
        return bool(answer[0] == 1)  # (code, status message, pid)
    except (OSError, xmlrpc.client.Error):
        return False
