"""Whether the app may listen on an address (DESIGN section 5a).

On loopback it may always (with no account it then runs open). On any other
address the robot's controls reach the network, so the database must hold an
active admin account: then every client logs in. The decision is taken before
anything binds (``python -m app run`` asks it first).
"""

from __future__ import annotations

import ipaddress

from sqlalchemy import Engine
from sqlmodel import Session

from app.errors import BindingRefusedError
from app.storage.accounts import count_accounts
from app.storage.db import safe_url


def is_loopback(host: str) -> bool:
    """127.0.0.0/8, ::1 or "localhost"; "" and 0.0.0.0 (every interface) are not."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False  # a host name: it may resolve to anything


def check_binding(host: str, engine: Engine, db_arg: str | None = None) -> None:
    """Return if the app may listen on ``host``; BindingRefusedError naming the fix if not."""
    if is_loopback(host):
        return
    with Session(engine) as s:
        admins = count_accounts(s, role="admin")
    if admins > 0:
        return
    db = f" --db {db_arg}" if db_arg else ""
    raise BindingRefusedError(
        f"refusing to listen on {host or 'every interface'}: the robot's controls would be reachable "
        f"from the network and the database {safe_url(engine.url)} has no admin account. "
        f"Create one first with `python -m app accounts add NAME --role admin{db}` "
        "(then every client logs in), or listen on 127.0.0.1"
    )
