"""Reading a TOML file given by a person: any problem is a ConfigError naming the file.

A directory, a missing or unreadable file, bytes that are not UTF-8 and text
that is not TOML all say so in words (exit code 2 on the command line),
never as a traceback.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from app.errors import ConfigError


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
