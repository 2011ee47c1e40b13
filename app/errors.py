"""The project's own errors: each message says what was wrong, where, and what is valid."""

from __future__ import annotations

from typing import TypeVar

N = TypeVar("N", bound=str)


class DressingError(Exception):
    """Base class of every error this project raises on purpose."""


class InvalidInputError(DressingError, ValueError):
    """Input from a user, a file or a stream is malformed or out of range."""


class ConfigError(InvalidInputError):
    """A settings, template, profile or model file is invalid.

    Carries the file, the field and what would be valid, so the message can
    name all three.
    """

    def __init__(self, file: str | None, field: str | None, problem: str, valid: str | None = None):
        self.file = file
        self.field = field
        self.problem = problem
        self.valid = valid
        where = ", ".join(p for p in (file, f"field '{field}'" if field else None) if p)
        msg = f"{where}: {problem}" if where else problem
        if valid:
            msg += f" (valid: {valid})"
        super().__init__(msg)


class UnknownNameError(InvalidInputError, KeyError):
    """A name (frame, joint, body part, arm, ...) that does not exist."""

    def __init__(self, kind: str, name: object, valid: list[str] | tuple[str, ...]):
        self.kind = kind
        self.name = name
        self.valid = tuple(valid)
        listed = ", ".join(map(str, valid)) or "none yet"  # an empty database: say so, not "(valid: )"
        super().__init__(f"unknown {kind} {name!r} (valid: {listed})")

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])


def check_name(kind: str, name: object, valid: tuple[N, ...]) -> N:
    """``name`` if it is one of ``valid`` (typed as the ``Literal`` they are), else UnknownNameError
    naming the valid ones: the one check behind ``check_part``, ``check_axis``, ``check_arm``, ..."""
    for v in valid:
        if v == name:
            return v
    raise UnknownNameError(kind, name, valid)


class PlanningError(DressingError):
    """The planner or its worker failed (crash, overrun, internal error)."""


class StorageError(DressingError):
    """The database cannot be reached or refused an operation."""


class WrongTypeError(InvalidInputError, TypeError):
    """A value of the wrong kind (a camera-frame skeleton where a world one is needed, say)."""


class InfeasibleTaskError(DressingError, RuntimeError):
    """A task that no placement of a body can serve at all (its feasible set is empty)."""


class ModelError(DressingError):
    """A robot model, kernel or cached table that does not fit what the code needs (a code or cache fault)."""


class AccessError(DressingError):
    """A login failed, a session ended, or a role may not do what was asked."""


class LoginError(AccessError):
    """Wrong username or password, an inactive account, or an account locked out for a while."""


class PermissionDeniedError(AccessError):
    """The account's role may not do this (the message names the roles that may)."""


class BindingRefusedError(AccessError):
    """The app may not listen on this address (no admin account for a non-loopback bind)."""
