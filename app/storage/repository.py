"""Users and their constraints in the database, with every edit audited.

Every function takes a Session (never a global engine) and each write is one
transaction, committed before it returns. Counters are updated in SQL
(``SET ns = ns + :d``), never read-modify-write, so that two writers (threads,
processes, robots on one PostgreSQL server) lose no counts. A change of bound,
op, lock or note goes through an optimistic lock on ``version``: the row is
updated only if its version is still the one the writer read; otherwise
:class:`ConstraintConflictError` says who should reload.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from functools import wraps
from typing import Any, Literal, ParamSpec, TypeVar

from sqlalchemy import CursorResult, Update, update
from sqlalchemy.exc import IntegrityError, SQLAlchemyError
from sqlmodel import Session, SQLModel, col, select

from app.errors import InvalidInputError, StorageError, UnknownNameError, check_name
from app.learning.constraints import OPS, SOURCES, Constraint, ConstraintChange, ConstraintModel
from app.storage.db import error_reason, safe_url
from app.storage.models import AuditEvent, ConstraintEdit, ConstraintRow, User, row_id, utcnow

P = ParamSpec("P")
R = TypeVar("R")
EDITABLE = ("part", "axis", "op", "bound", "source", "locked", "note", "conf0")
LEARNER = "learner"
OnConflict = Literal["raise", "keep_theirs"]
"""What a learner's save does when a bound changed since it was read (:func:`save_constraint_changes`)."""


class ConstraintConflictError(StorageError):
    """Someone else changed the constraint since it was read: reload and try again.

    ``current`` is the constraint as the database now holds it (None if it was removed).
    """

    def __init__(self, message: str, current: Constraint | None = None) -> None:
        super().__init__(message)
        self.current = current


def storage_op(what: str) -> Callable[[Callable[P, R]], Callable[P, R]]:
    """Turn database failures inside a repository function into StorageError naming ``what``."""

    def deco(fn: Callable[P, R]) -> Callable[P, R]:
        @wraps(fn)
        def run(*args: P.args, **kwargs: P.kwargs) -> R:
            session = args[0]
            assert isinstance(session, Session), f"{fn.__name__}: the first argument is the Session"
            try:
                return fn(*args, **kwargs)
            except SQLAlchemyError as e:
                session.rollback()
                url = safe_url(session.get_bind().engine.url)
                raise StorageError(f"{what} failed on {url}: {error_reason(e)}") from None

        return run

    return deco


# ---------------------------------------------------------------------- users
@storage_op("creating a user")
def create_user(
    session: Session, name: str, height_m: float | None = None, seated: bool = False, notes: str = ""
) -> User:
    if not name or not name.strip():
        raise InvalidInputError("a user needs a non-empty name")
    if height_m is not None and not 0.5 <= height_m <= 2.5:
        raise InvalidInputError(f"height_m must be in [0.5, 2.5] m; got {height_m!r}")
    if find_user(session, name) is not None:
        raise InvalidInputError(f"a user named {name!r} already exists")
    user = User(name=name, height_m=height_m, seated=seated, notes=notes)
    session.add(user)
    return commit_unique(session, user, f"a user named {name!r} already exists")  # another writer's


Row = TypeVar("Row", bound=SQLModel)


def find_named(
    session: Session, table: type[Row], column: str, name: str, *, fresh: bool = False
) -> Row | None:
    """The row of ``table`` whose unique ``column`` (``User.name``, say) holds ``name``, or None;
    ``fresh``: as the database holds it now, even if this session has it loaded."""
    q = select(table).where(col(column) == name).execution_options(populate_existing=fresh)
    return session.exec(q).first()


def get_named(
    session: Session, table: type[Row], column: str, name: str | int, kind: str, *, fresh: bool = False
) -> Row:
    """The row as :func:`find_named` (an int: by id); UnknownNameError lists up to 20 names stored."""
    row = (
        session.get(table, name)
        if isinstance(name, int)
        else find_named(session, table, column, name, fresh=fresh)
    )
    if row is None:
        names = col(column)
        raise UnknownNameError(kind, name, list(session.exec(select(names).order_by(names).limit(20))))
    return row


@storage_op("reading users")
def find_user(session: Session, name: str) -> User | None:
    return find_named(session, User, User.name, name)


SAME_HEIGHT_M = 0.005  # [m] heights closer than this are one body (profiles give centimetres)


class UserConflictError(InvalidInputError):
    """A user of that name is stored with a different body: merging would mix two people's records."""


@storage_op("finding a user")
def user_for_body(session: Session, name: str, height_m: float, seated: bool, notes: str = "") -> User:
    """The user of that name if stored with this body, else a new one; UserConflictError otherwise.

    Never merges: a profile that reuses a stored name for another body (height,
    wheelchair) would put its episodes and learned limits on someone else.
    """
    for _ in range(2):  # a second writer may create the same user in between
        user = find_user(session, name)
        if user is not None:
            _check_same_body(user, height_m, seated)
            return user
        try:
            return create_user(session, name, height_m, seated, notes)
        except InvalidInputError:
            if find_user(session, name) is None:
                raise
    raise AssertionError("unreachable")  # pragma: no cover


def _check_same_body(user: User, height_m: float, seated: bool) -> None:
    same_height = user.height_m is not None and abs(user.height_m - height_m) < SAME_HEIGHT_M
    if same_height and user.seated == seated:
        return

    def body(h: float | None, s: bool) -> str:
        return f"{'?' if h is None else f'{h:.2f}'} m, {'seated' if s else 'standing'}"

    raise UserConflictError(
        f"user {user.name!r} (id {user.id}) is stored with another body ({body(user.height_m, user.seated)}) "
        f"than this profile ({body(height_m, seated)}); not merging two people's records "
        f"(valid: give the profile its own name, or use that user's own profile)"
    )


@storage_op("reading users")
def get_user(session: Session, name_or_id: str | int) -> User:
    """The user by name or id; UnknownNameError lists some known names."""
    return get_named(session, User, User.name, name_or_id, "user")


@storage_op("reading users")
def list_users(session: Session, include_inactive: bool = True) -> list[User]:
    q = select(User).order_by(User.name)
    if not include_inactive:
        q = q.where(col(User.active).is_(True))
    return list(session.exec(q))


def commit_unique(session: Session, row: Row, taken: str) -> Row:
    """Commit ``row``; a unique name another writer took meanwhile (IntegrityError) rolls the
    transaction back and raises InvalidInputError(``taken``). Returns the row as stored."""
    try:
        session.commit()
    except IntegrityError:
        session.rollback()
        raise InvalidInputError(taken) from None
    session.refresh(row)
    return row


USER_FIELDS = ("name", "height_m", "seated", "notes", "active")


@storage_op("updating a user")
def update_user(session: Session, user: User | int | str, **fields: Any) -> User:
    u = _user(session, user)
    _set_user_fields(session, u, fields)
    session.add(u)
    session.commit()
    session.refresh(u)
    return u


@storage_op("editing a user record")
def edit_user(
    session: Session, user: User | int | str, who: str, why: str, client: str = "", **fields: Any
) -> User:
    """A person's change of a user record (name, height, seated, notes, active), audited in the
    same transaction (AuditEvent "user_edit": who, when, before -> after, why)."""
    u = _user(session, user)
    before = _user_record(u)
    _set_user_fields(session, u, fields)
    after = _user_record(u)
    session.add(u)
    session.add(
        AuditEvent(
            who=who,
            client=client,
            action="user_edit",
            target=f"user:{u.id}",
            detail=why,
            before={k: v for k, v in before.items() if after[k] != v},
            after={k: v for k, v in after.items() if before[k] != v},
        )
    )
    return commit_unique(session, u, f"a user named {fields.get('name')!r} already exists")


def _set_user_fields(session: Session, u: User, fields: dict[str, Any]) -> None:
    for k in fields:
        if k not in USER_FIELDS:
            raise InvalidInputError(f"unknown user field {k!r} (valid: {', '.join(USER_FIELDS)})")
    if "name" in fields:
        name = fields["name"]
        if not isinstance(name, str) or not name.strip():
            raise InvalidInputError("a user needs a non-empty name or code")
        other = find_user(session, name)
        if other is not None and other.id != u.id:
            raise InvalidInputError(f"a user named {name!r} already exists")
    h = fields.get("height_m")
    if h is not None and not 0.5 <= h <= 2.5:
        raise InvalidInputError(f"height_m must be in [0.5, 2.5] m; got {h!r}")
    for k, v in fields.items():
        setattr(u, k, v)


def _user_record(u: User) -> dict[str, Any]:
    return {k: getattr(u, k) for k in USER_FIELDS}


@storage_op("deleting a user")
def delete_user(session: Session, user: User | int | str) -> None:
    """Remove a user with their constraints, edits, episodes, events and frames."""
    session.delete(_user(session, user))
    session.commit()


def _user(session: Session, user: User | int | str) -> User:
    return user if isinstance(user, User) else get_user(session, user)


# ---------------------------------------------------------------- constraints
def to_constraint(row: ConstraintRow) -> Constraint:
    return Constraint(
        part=row.part,
        axis=row.axis,
        op=check_name("constraint operator", row.op, OPS),  # the table's CHECK holds it to these
        bound=row.bound,
        ns=row.ns,
        nf=row.nf,
        source=check_name("constraint source", row.source, SOURCES),
        locked=row.locked,
        version=row.version,
        note=row.note,
        conf0=row.conf0,
        id=row.id,
        uid=row.uid,
    )


@storage_op("loading constraints")
def load_constraint_model(session: Session, user: User | int | str) -> ConstraintModel:
    """The user's current constraints (removed ones left out), oldest first."""
    uid = _user(session, user).id
    rows = session.exec(
        select(ConstraintRow)
        .where(ConstraintRow.user_id == uid, col(ConstraintRow.deleted).is_(None))
        .order_by(col(ConstraintRow.id))
        .execution_options(populate_existing=True)  # counters may have moved: read what the database holds
    )
    return ConstraintModel(tuple(to_constraint(r) for r in rows))


@storage_op("adding a constraint")
def add_constraint(
    session: Session,
    user: User | int | str,
    c: Constraint,
    who: str,
    why: str = "",
    episode_id: int | None = None,
) -> Constraint:
    """Store a new constraint (a therapist's, or one the learner inferred) with its audit record."""
    row = _insert(session, row_id(_user(session, user)), c)
    stored = to_constraint(row)
    session.add(
        ConstraintEdit(
            constraint_id=row_id(row),
            who=who,
            before=None,
            after=_audit(stored),
            why=why,
            episode_id=episode_id,
        )
    )
    session.commit()
    return stored


def _insert(session: Session, user_id: int, c: Constraint) -> ConstraintRow:
    fields = {k: getattr(c, k) for k in (*EDITABLE, "ns", "nf", "version", "uid")}
    row = ConstraintRow(user_id=user_id, **fields)
    session.add(row)
    session.flush()
    return row


@storage_op("counting a constraint")
def increment_counters(session: Session, uid: str, ns: int = 0, nf: int = 0) -> None:
    """Atomic Ns/Nf increments in SQL: concurrent writers lose no counts."""
    if ns < 0 or nf < 0:
        raise InvalidInputError(f"counter increments must be >= 0; got ns={ns}, nf={nf}")
    _bump(session, uid, ns, nf)
    session.commit()


def _rows_changed(session: Session, stmt: Update) -> int:
    """Rows an UPDATE changed (what a version check or a lookup by id reads)."""
    result = session.execute(stmt)
    assert isinstance(result, CursorResult)  # an UPDATE's result is a cursor's
    return result.rowcount


def _bump(session: Session, uid: str, ns: int, nf: int) -> None:
    stmt = (
        update(ConstraintRow)
        .where(col(ConstraintRow.uid) == uid)
        .values(ns=ConstraintRow.ns + ns, nf=ConstraintRow.nf + nf, updated=utcnow())
    )
    if _rows_changed(session, stmt) == 0:
        raise UnknownNameError("constraint", uid, [])


@storage_op("editing a constraint")
def edit_constraint(
    session: Session, uid: str, expected_version: int, who: str, why: str, **fields: Any
) -> Constraint:
    """A person's edit (bound, op, lock, note, ...), audited; a stale ``expected_version`` conflicts."""
    for k in fields:
        if k not in EDITABLE:
            raise InvalidInputError(f"cannot edit constraint field {k!r} (valid: {', '.join(EDITABLE)})")
    row = _row(session, uid)
    before = to_constraint(row)  # a snapshot: the row object reloads after the update
    probe = before.replace(**fields)  # validates the new values
    _versioned_update(session, row, expected_version, {k: getattr(probe, k) for k in fields}, rollback=True)
    after = _row(session, uid)
    edit = ConstraintEdit(
        constraint_id=row_id(after),
        who=who,
        before=_audit(before),
        after=_audit(to_constraint(after)),
        why=why,
    )
    session.add(edit)
    session.commit()
    return to_constraint(after)


@storage_op("removing a constraint")
def delete_constraint(session: Session, uid: str, expected_version: int, who: str, why: str) -> None:
    """Remove a constraint from the model; the row and its history stay for the audit."""
    row = _row(session, uid)
    before = _audit(to_constraint(row))
    _versioned_update(session, row, expected_version, {"deleted": utcnow()}, rollback=True)
    session.add(ConstraintEdit(constraint_id=row_id(row), who=who, before=before, after=None, why=why))
    session.commit()


@storage_op("reading a constraint")
def get_constraint(session: Session, uid: str) -> Constraint:
    """The constraint as stored (also a removed one)."""
    return to_constraint(_row(session, uid))


def _row(session: Session, uid: str) -> ConstraintRow:
    row = session.exec(select(ConstraintRow).where(ConstraintRow.uid == uid)).first()
    if row is None:
        raise UnknownNameError("constraint", uid, [])
    session.refresh(row)
    return row


def _versioned_update(
    session: Session,
    row: ConstraintRow,
    expected: int,
    values: dict[str, Any],
    rollback: bool,
    unlocked_only: bool = False,
) -> None:
    """UPDATE ... WHERE version = expected (and not locked, for the learner);
    ConstraintConflictError (after a rollback if asked) carrying the current value if stale."""
    what = f"constraint {row.part}.{row.axis} {row.op} {row.bound:.3f}"
    stmt = (
        update(ConstraintRow)
        .where(col(ConstraintRow.uid) == row.uid, col(ConstraintRow.version) == expected)
        .values(**values, version=expected + 1, updated=utcnow())
    )
    if unlocked_only:
        stmt = stmt.where(col(ConstraintRow.locked).is_(False))
    if _rows_changed(session, stmt) == 0:
        session.expire(row)
        current = _row(session, row.uid)
        now = None if current.deleted is not None else to_constraint(current)
        if rollback:
            session.rollback()
        state = "removed" if now is None else f"now {now.text}{' (locked)' if now.locked else ''}"
        raise ConstraintConflictError(
            f"{what} was changed by someone else (version {current.version}, expected {expected}; {state}): "
            "reload the user's constraints and try again",
            now,
        )
    session.expire(row)


@storage_op("reading constraint history")
def constraint_history(session: Session, uid: str) -> list[ConstraintEdit]:
    """Every edit of one constraint, oldest first."""
    row = _row(session, uid)
    q = select(ConstraintEdit).where(ConstraintEdit.constraint_id == row.id).order_by(col(ConstraintEdit.id))
    return list(session.exec(q))


@storage_op("saving learned constraints")
def save_constraint_changes(
    session: Session,
    user: User | int | str,
    changes: Iterable[ConstraintChange],
    who: str = LEARNER,
    episode_id: int | None = None,
    on_conflict: OnConflict = "raise",
) -> ConstraintModel:
    """Store the learner's changes in one transaction and return the model as stored.

    Counter deltas (after - before) are added atomically. A bound change is
    version-checked: on conflict, ``raise`` rolls everything back and raises
    ConstraintConflictError; ``keep_theirs`` keeps the other writer's bound
    (a therapist's edit wins) but still adds the counts.
    """
    u = _user(session, user)
    for ch in changes:
        if ch.before is None:
            row = _insert(session, row_id(u), ch.after)
            before = None
        else:
            row = _row(session, ch.after.uid)
            before = _audit(to_constraint(row))
            _apply(session, row, ch, on_conflict)
        after = _audit(to_constraint(_row(session, ch.after.uid)))
        session.add(
            ConstraintEdit(
                constraint_id=row_id(row),
                who=who,
                before=before,
                after=after,
                why=f"{ch.kind}: {ch.reason}",
                episode_id=episode_id,
            )
        )
    session.commit()
    return load_constraint_model(session, u)


def _apply(session: Session, row: ConstraintRow, ch: ConstraintChange, on_conflict: str) -> None:
    assert ch.before is not None
    dns, dnf = ch.after.ns - ch.before.ns, ch.after.nf - ch.before.nf
    moved = {k: getattr(ch.after, k) for k in EDITABLE if getattr(ch.after, k) != getattr(ch.before, k)}
    if moved and row.locked:
        moved = {}  # a therapist locked it: the learner only counts (DESIGN section 3)
    if moved:
        try:
            _versioned_update(
                session,
                row,
                ch.before.version,
                moved,
                rollback=on_conflict != "keep_theirs",
                unlocked_only=True,
            )
        except ConstraintConflictError:
            if on_conflict != "keep_theirs":
                raise  # the whole batch was rolled back
    if dns or dnf:
        _bump(session, ch.after.uid, max(dns, 0), max(dnf, 0))


def _audit(c: Constraint) -> dict[str, Any]:
    return {k: getattr(c, k) for k in (*EDITABLE, "ns", "nf", "version", "uid")}
