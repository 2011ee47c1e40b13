"""Commands a console hands to the session runner (applied between ticks, never in a GUI thread).

Each carries the id of the client that sent it (``client``, "" for the
command line and tests); episode commands are refused unless that client
holds control (:class:`TakeControl`).
"""

from __future__ import annotations

from dataclasses import dataclass

from app.engine.vocabulary import Mode


@dataclass(frozen=True)
class Command:
    client: str = ""


@dataclass(frozen=True)
class StartEpisode(Command):
    """Start a new episode (the running one is aborted first).

    The person is the simulated one of ``profile`` unless the source says otherwise;
    ``user_id`` names a database user (None: the profile's own simulated user).
    """

    profile: str = "tall"
    policy: str = "fewest-requests"
    task: str = "hat"
    user_id: int | None = None
    mode: Mode = "auto"
    """"step" holds the episode before its first line: each Step runs one."""


@dataclass(frozen=True)
class SetMode(Command):
    """Operator mode (``app.engine.vocabulary.Mode``; "aborted" is Stop robot)."""

    mode: Mode = "auto"


@dataclass(frozen=True)
class StepOnce(Command):
    """Switch to step mode and run one more phase."""


@dataclass(frozen=True)
class MovePerson(Command):
    """Move the simulated person (smoothly) to a placement."""

    x: float = 1.0  # [m]
    y: float = 0.0  # [m]
    yaw: float = 0.0  # [rad]


@dataclass(frozen=True)
class TakeControl(Command):
    """This client becomes the one whose episode buttons work."""


@dataclass(frozen=True)
class CreateUser(Command):
    """A real user in the database (display name or code, height, seated, notes)."""

    name: str = ""
    height_m: float = 1.70
    seated: bool = False
    notes: str = ""


@dataclass(frozen=True)
class ChooseSource(Command):
    """The person source: "simulated" (a profile), "udp" / "websocket" (port) or "recording" (path)."""

    kind: str = "simulated"
    port: int = 0
    path: str = ""
    profile: str = "tall"


@dataclass(frozen=True)
class SelectTrackedUser(Command):
    """Follow OpenNI user ``user`` of a ROS tracker (0: the nearest user, the default)."""

    user: int = 0
