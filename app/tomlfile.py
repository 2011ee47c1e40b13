"""Reading a TOML file given by a person: any problem is a ConfigError naming the file.

A directory, a missing or unreadable file, bytes that are not UTF-8 and text
that is not TOML all say so in words (exit code 2 on the command line),
never as a traceback. :func:`load_settings` reads one ``[section]`` into a frozen
settings dataclass, naming the file, the key and what is valid for a bad one.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from app.errors import ConfigError, WrongTypeError

if TYPE_CHECKING:
    from _typeshed import DataclassInstance

S = TypeVar("S", bound="DataclassInstance")


def read_toml(path: Path | str, what: str, valid: str | None = None) -> dict[str, Any]:
    """The parsed file; ``what`` names it in messages ("template", "user profile", ...).

    ``valid`` is shown when the file does not exist (e.g. the names that do).
    """
    p, f = Path(path), str(path)
    if p.is_dir():
        raise ConfigError(f, None, f"is a folder, not a {what} file", valid or "a .toml file")
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise ConfigError(f, None, f"{what} file not found", valid) from None
    except OSError as e:
        raise ConfigError(f, None, f"cannot read the {what} file: {e.strerror or e}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ConfigError(f, None, f"not UTF-8 text (byte {e.start}): a {what} is a TOML text file") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f, None, f"not valid TOML: {e}") from None


def check_keys(file: str, section: str, table: dict[str, Any], allowed: Iterable[str]) -> None:
    """A key of ``[section]`` that is not in ``allowed`` raises, naming it and the valid ones."""
    valid = sorted(allowed)
    for key in table:
        if key not in valid:
            raise ConfigError(file, f"{section}.{key}", "unknown field", ", ".join(valid))


def _kind(default: object) -> tuple[str, Callable[[object], bool]]:
    """What a field takes, judged by its default: (words, test)."""
    if isinstance(default, bool):
        return "true or false", lambda v: isinstance(v, bool)
    if isinstance(default, int):
        return "a whole number", lambda v: isinstance(v, int) and not isinstance(v, bool)
    if isinstance(default, float):
        return "a number", lambda v: isinstance(v, int | float) and not isinstance(v, bool)
    if isinstance(default, str):
        return "a string", lambda v: isinstance(v, str)
    raise WrongTypeError(f"a settings field needs a bool, number or string default; got {default!r}")


def load_settings(
    cls: type[S],
    path: Path | str,
    section: str,
    what: str = "settings",
    check: Callable[[str, Any], str | None] | None = None,
) -> S:
    """The frozen dataclass ``cls`` from the table ``[section]`` of a TOML file.

    Each key must name a field of ``cls`` and hold a value of its default's type (a number for a
    float field); a key that is absent keeps the default, and so does a missing section.
    ``check(name, value)`` returns what is wrong with an otherwise valid value, or None. Every
    problem is a ConfigError naming the file, ``section.key`` and what would be valid.
    """
    file = str(path)
    table = read_toml(path, what).get(section, {})
    if not isinstance(table, dict):
        raise ConfigError(file, section, f"must be a table [{section}]; got {table!r}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    check_keys(file, section, table, fields)
    values: dict[str, Any] = {}
    for key, value in table.items():
        words, ok = _kind(fields[key].default)
        problem = None if ok(value) else f"must be {words}; got {value!r}"
        if problem is None and check is not None:
            problem = check(key, value)
        if problem is not None:
            raise ConfigError(file, f"{section}.{key}", problem)
        values[key] = float(value) if isinstance(fields[key].default, float) else value
    return cls(**values)
