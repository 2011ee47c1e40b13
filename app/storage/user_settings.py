"""Per-user settings the engine uses, stored with the user and audited like a limit.

The one setting so far is the **stillness tolerance**: how far a
person may move, beyond the tracker's measured noise, and still count as
still before the arm starts (``EpisodeSettings.still_m``; default 25 mm). A
therapist raises it for a person with tremor. Every change writes the new
value and its audit record (who, when, before, after, why) in one
transaction: a crash keeps both or neither.
"""

from __future__ import annotations

import math

from sqlalchemy import update
from sqlmodel import Session, col, select

from app.errors import InvalidInputError
from app.storage.models import User, UserSettingEdit, row_id
from app.storage.repository import _user, storage_op

STILLNESS_TOLERANCE = "stillness_tolerance_m"
TOLERANCE_RANGE_M = (0.010, 0.100)  # [m] below 1 cm no tracker shows anyone still; above 10 cm is no test


def check_tolerance(value_m: float | None) -> float | None:
    """The tolerance as stored (None = the default), or InvalidInputError saying what is valid."""
    if value_m is None:
        return None
    lo, hi = TOLERANCE_RANGE_M
    if isinstance(value_m, bool) or not isinstance(value_m, int | float) or not math.isfinite(value_m):
        raise InvalidInputError(f"stillness tolerance must be a number of metres; got {value_m!r}")
    if not lo <= value_m <= hi:
        raise InvalidInputError(
            f"stillness tolerance must be {lo * 1000:.0f}-{hi * 1000:.0f} mm; got {value_m * 1000:.1f} mm"
        )
    return float(value_m)


@storage_op("setting the stillness tolerance")
def set_stillness_tolerance(
    session: Session, user: User | int | str, value_m: float | None, who: str, why: str
) -> User:
    """Set (or with None clear) the user's stillness tolerance [m], audited."""
    value = check_tolerance(value_m)
    if not who or not who.strip():
        raise InvalidInputError("a stillness tolerance change needs who made it")
    u = _user(session, user)
    session.refresh(u)
    before = u.stillness_tolerance_m
    session.execute(update(User).where(col(User.id) == u.id).values(stillness_tolerance_m=value))
    session.add(
        UserSettingEdit(
            user_id=row_id(u), setting=STILLNESS_TOLERANCE, who=who, before=before, after=value, why=why
        )
    )
    session.commit()
    session.refresh(u)
    return u


@storage_op("reading the stillness tolerance")
def stillness_tolerance(session: Session, user: User | int | str) -> float | None:
    """The user's stillness tolerance [m], or None for the engine's default."""
    u = _user(session, user)
    session.refresh(u)
    return u.stillness_tolerance_m


@storage_op("reading user setting history")
def setting_history(session: Session, user: User | int | str) -> list[UserSettingEdit]:
    """Every audited setting change of the user, oldest first."""
    uid = _user(session, user).id
    q = select(UserSettingEdit).where(UserSettingEdit.user_id == uid).order_by(col(UserSettingEdit.id))
    return list(session.exec(q))
