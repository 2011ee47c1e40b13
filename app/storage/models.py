"""Database tables (SQLModel): users, their constraints and the audit of every edit,
episodes with their events and recorded skeleton frames, accounts and the audit of
logins and record changes.

Times are UTC. The schema is created by the Alembic migration under
``db/migrations`` (``init_db``), which a test keeps identical to these tables.
"""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any, Protocol

from sqlalchemy import (
    JSON,
    CheckConstraint,
    Column,
    DateTime,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    Table,
    UniqueConstraint,
)
from sqlmodel import Field, SQLModel


def utcnow() -> datetime:
    return datetime.now(UTC)


class HasId(Protocol):
    id: int | None


def row_id(row: HasId) -> int:
    """The id of a stored row: the database gave it one on flush (an unflushed row is a bug)."""
    assert row.id is not None, f"{type(row).__name__} has no id yet: flush it first"
    return row.id


def _when(nullable: bool = False) -> Any:
    if nullable:
        return Field(default=None, sa_type=DateTime(timezone=True), nullable=True)
    return Field(default_factory=utcnow, sa_type=DateTime(timezone=True), nullable=False)


def _fk(target: str, nullable: bool = False, ondelete: str = "CASCADE") -> Any:
    return Field(
        default=None,
        sa_column=Column(Integer, ForeignKey(target, ondelete=ondelete), nullable=nullable, index=True),
    )


class User(SQLModel, table=True):
    """A person the robot dresses."""

    __tablename__ = "users"
    id: int | None = Field(default=None, primary_key=True)
    name: str = Field(unique=True, index=True, min_length=1)
    height_m: float | None = None  # [m], for the feasible set's body size
    seated: bool = False  # uses a wheelchair
    notes: str = ""
    active: bool = True  # False: deactivated by a therapist (kept with their history, never deleted)
    created: datetime = _when()
    stillness_tolerance_m: float | None = None  # [m] the engine's pre-motion stillness tolerance for
    # this person (a therapist raises it for tremor); None: the default. Audited in user_setting_edits.


class UserSettingEdit(SQLModel, table=True):
    """Audit record of a user setting that the engine uses (like a limit): who, when, before, after, why."""

    __tablename__ = "user_setting_edits"
    id: int | None = Field(default=None, primary_key=True)
    user_id: int = _fk("users.id")
    setting: str  # e.g. "stillness_tolerance_m"
    who: str  # an account's username
    when: datetime = _when()
    before: float | None = None
    after: float | None = None
    why: str = ""


class ConstraintRow(SQLModel, table=True):
    """One constraint of one user (app.learning.constraints.Constraint)."""

    __tablename__ = "constraints"
    __table_args__ = (
        CheckConstraint("ns >= 0 AND nf >= 0", name="ck_constraints_counts"),
        CheckConstraint("op IN ('>', '<')", name="ck_constraints_op"),
        CheckConstraint("axis IN ('x', 'y', 'z', 'yaw')", name="ck_constraints_axis"),
        CheckConstraint("source IN ('learned', 'therapist')", name="ck_constraints_source"),
        CheckConstraint("version >= 1", name="ck_constraints_version"),
        CheckConstraint("conf0 IS NULL OR (conf0 >= 0 AND conf0 <= 1)", name="ck_constraints_conf0"),
    )
    id: int | None = Field(default=None, primary_key=True)
    uid: str = Field(unique=True, index=True)
    user_id: int = _fk("users.id")
    part: str
    axis: str
    op: str
    bound: float  # [m] or [rad]
    ns: int = 0
    nf: int = 0
    source: str = "learned"
    locked: bool = False
    version: int = 1
    note: str = ""
    conf0: float | None = None  # the confidence a therapist gave it, while Ns = Nf = 0
    created: datetime = _when()
    updated: datetime = _when()
    deleted: datetime | None = _when(nullable=True)  # set when a therapist removes it


class ConstraintEdit(SQLModel, table=True):
    """Audit record: who changed a constraint, when, from what to what, and why."""

    __tablename__ = "constraint_edits"
    id: int | None = Field(default=None, primary_key=True)
    constraint_id: int = _fk("constraints.id")
    episode_id: int | None = _fk("episodes.id", nullable=True, ondelete="SET NULL")
    who: str  # "learner" or an account's username
    when: datetime = _when()
    before: dict[str, Any] | None = Field(default=None, sa_column=Column(JSON, nullable=True))
    after: dict[str, Any] | None = Field(default=None, sa_column=Column(JSON, nullable=True))
    why: str = ""


class EpisodeRow(SQLModel, table=True):
    """One dressing episode (Algorithm 1 run) of one user."""

    __tablename__ = "episodes"
    __table_args__ = (
        CheckConstraint("source IN ('simulated', 'live', 'recording')", name="ck_episodes_source"),
        Index("ix_episodes_started", "started"),
    )
    id: int | None = Field(default=None, primary_key=True)
    user_id: int = _fk("users.id")
    task: str
    policy: str
    seed: int = 0
    simulated: bool = True  # episode time is simulated time
    source: str = Field(default="simulated", sa_column_kwargs={"server_default": "simulated"})
    """Where the person's frames came from: "simulated", "live" (a tracker) or "recording" (a file)."""
    started: datetime = _when()  # wall clock
    finished: datetime | None = _when(nullable=True)
    outcome: str | None = None
    n_requests: int = 0
    duration_s: float | None = None  # [s] episode time
    info: dict[str, Any] = Field(
        default_factory=dict, sa_column=Column(JSON, nullable=False)
    )  # robot, models, settings


class EventRow(SQLModel, table=True):
    """One engine event: its kind and its payload, in episode order."""

    __tablename__ = "events"
    __table_args__ = (UniqueConstraint("episode_id", "seq", name="uq_events_episode_seq"),)
    id: int | None = Field(default=None, primary_key=True)
    episode_id: int = _fk("episodes.id")
    seq: int
    t: float  # [s] episode time
    kind: str
    payload: dict[str, Any] = Field(default_factory=dict, sa_column=Column(JSON, nullable=False))


EVENTS: Table = SQLModel.metadata.tables[EventRow.__tablename__]
"""The events' table itself, for Core's executemany inserts (no ORM bookkeeping per row)."""


class FrameChunk(SQLModel, table=True):
    """A run of recorded skeleton frames, compressed (app.storage.frames)."""

    __tablename__ = "frame_chunks"
    __table_args__ = (UniqueConstraint("episode_id", "seq", name="uq_frame_chunks_episode_seq"),)
    id: int | None = Field(default=None, primary_key=True)
    episode_id: int = _fk("episodes.id")
    seq: int
    t0: float  # [s] first frame's time
    t1: float  # [s] last frame's time
    n_frames: int
    frame: str = "world"  # "world" or "camera"
    encoding: str = "frm1"
    data: bytes = Field(sa_column=Column(LargeBinary, nullable=False))


class Account(SQLModel, table=True):
    """Someone who logs in to the app."""

    __tablename__ = "accounts"
    __table_args__ = (CheckConstraint("role IN ('operator', 'therapist', 'admin')", name="ck_accounts_role"),)
    id: int | None = Field(default=None, primary_key=True)
    username: str = Field(unique=True, index=True)
    password_hash: str  # "scrypt$n$r$p$salt$hash" (app.storage.accounts)
    role: str = "operator"
    active: bool = True
    created: datetime = _when()
    failed_logins: int = 0  # consecutive wrong passwords since the last login or lock-out
    locked_until: datetime | None = _when(nullable=True)  # no login before then (too many failures)
    last_login: datetime | None = _when(nullable=True)


class AuditEvent(SQLModel, table=True):
    """Audit of who did what outside the constraints: logins, failures, lock-outs, refused
    actions, account and user-record changes (constraint edits are in ConstraintEdit)."""

    __tablename__ = "audit_events"
    id: int | None = Field(default=None, primary_key=True)
    when: datetime = _when()
    who: str  # an account's username, or what was typed at a failed login
    client: str = ""  # the client's address ("127.0.0.1:53122") or "cli"
    action: str = Field(index=True)  # "login", "login_failed", "locked_out", "refused", "user_edit", ...
    target: str = Field(default="", index=True)  # "user:3", "account:dr_lee", ...
    detail: str = ""  # why, or what was refused
    before: dict[str, Any] | None = Field(default=None, sa_column=Column(JSON, nullable=True))
    after: dict[str, Any] | None = Field(default=None, sa_column=Column(JSON, nullable=True))
