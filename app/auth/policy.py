"""The role policy: which role may do what, as one table (DESIGN section 5a).

Operators run episodes and read limits; therapists edit limits and user
records; admins do both and manage accounts. Anyone logged in may stop the
robot and see the live session (a browser not logged in is sent nothing of
it). With no account in the database and a loopback bind the app runs open
(:data:`OPEN`): one person at the machine, who may do everything, audited as
``local``.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.errors import PermissionDeniedError, UnknownNameError

ROLES: tuple[str, ...] = ("operator", "therapist", "admin")
OPEN = "open"
"""The pseudo-role of the open app (no accounts, loopback): every action allowed."""

POLICY: dict[str, tuple[str, frozenset[str]]] = {
    # action: (what it is, in words, for messages; roles allowed)
    "stop_robot": ("stop the robot", frozenset({"operator", "therapist", "admin"})),
    "run_episodes": ("run dressing episodes", frozenset({"operator", "admin"})),
    # the live scene (the person's skeleton and body); every clinical role watches the session
    "view_live_session": ("see the live session", frozenset({"operator", "therapist", "admin"})),
    "view_limits": ("see a user's limits", frozenset({"operator", "therapist", "admin"})),
    "view_history": ("see a user's history", frozenset({"operator", "therapist", "admin"})),
    "replay_episodes": ("replay past episodes", frozenset({"operator", "therapist", "admin"})),
    "edit_limits": ("change a user's limits", frozenset({"therapist", "admin"})),
    "edit_users": ("change user records", frozenset({"therapist", "admin"})),
    "export_history": ("export a user's history", frozenset({"therapist", "admin"})),
    "manage_accounts": ("manage accounts", frozenset({"admin"})),
}
ACTIONS: tuple[str, ...] = tuple(POLICY)


@dataclass(frozen=True)
class Principal:
    """Who asks: an account (username and role) or the open app, from one client."""

    username: str
    role: str
    """One of ROLES, or OPEN."""
    client: str = ""
    """The client's address ("127.0.0.1:53122"), for the audit."""

    def __post_init__(self) -> None:
        if self.role not in (*ROLES, OPEN):
            raise UnknownNameError("role", self.role, ROLES)

    def may(self, action: str) -> bool:
        return allowed(self.role, action)


def allowed(role: str, action: str) -> bool:
    """Whether ``role`` may do ``action`` (UnknownNameError for an action not in the table)."""
    if action not in POLICY:
        raise UnknownNameError("action", action, ACTIONS)
    return role == OPEN or role in POLICY[action][1]


def roles_for(action: str) -> tuple[str, ...]:
    allowed(OPEN, action)  # validates the name
    return tuple(r for r in ROLES if r in POLICY[action][1])


def require(principal: Principal, action: str) -> None:
    """PermissionDeniedError naming who, what and which roles may, unless allowed."""
    if not allowed(principal.role, action):
        what = POLICY[action][0]
        raise PermissionDeniedError(
            f"{principal.username} ({principal.role}) may not {what}; "
            f"only {' or '.join(roles_for(action))} accounts may"
        )
