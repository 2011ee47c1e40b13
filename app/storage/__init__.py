"""Storage: users, constraints (audited), episodes, events, recorded frames, accounts.

SQLModel tables in :mod:`app.storage.models`; engines and migrations in
:mod:`app.storage.db`; functions taking a Session in :mod:`~app.storage.repository`
(users, constraints), :mod:`~app.storage.episodes` (episodes, events, replay),
:mod:`~app.storage.frames` (compact skeleton frames) and
:mod:`~app.storage.accounts`.
"""

from app.storage.db import check_connection, create_engine_for, init_db, memory_engine, session_scope
from app.storage.episodes import (
    EpisodeRecord,
    EventLog,
    StoredEvent,
    append_events,
    finish_episode,
    get_episode,
    list_episodes,
    load_episode,
    read_events,
    start_episode,
)
from app.storage.frames import FrameRecorder, decode_frames, encode_frames, read_frames
from app.storage.repository import (
    ConstraintConflictError,
    add_constraint,
    constraint_history,
    create_user,
    delete_constraint,
    delete_user,
    edit_constraint,
    find_user,
    get_user,
    increment_counters,
    list_users,
    load_constraint_model,
    save_constraint_changes,
    update_user,
)

__all__ = [
    "ConstraintConflictError",
    "EpisodeRecord",
    "EventLog",
    "FrameRecorder",
    "StoredEvent",
    "add_constraint",
    "append_events",
    "check_connection",
    "constraint_history",
    "create_engine_for",
    "create_user",
    "decode_frames",
    "delete_constraint",
    "delete_user",
    "edit_constraint",
    "encode_frames",
    "find_user",
    "finish_episode",
    "get_episode",
    "get_user",
    "increment_counters",
    "init_db",
    "list_episodes",
    "list_users",
    "load_constraint_model",
    "load_episode",
    "memory_engine",
    "read_events",
    "read_frames",
    "save_constraint_changes",
    "session_scope",
    "start_episode",
    "update_user",
]
