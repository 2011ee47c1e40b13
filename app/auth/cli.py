"""``python -m app accounts add|list|passwd|disable``: the accounts people log in with.

Passwords are read from the terminal (getpass, typed twice) or, when standard
input is not a terminal, from its first line (scripts: ``echo pw | python -m
app accounts add ...``). Every change is audited (who ran it: the system user,
client ``cli``).
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from app.auth.admin import AccountRow
import getpass
import json
import sys

from app.errors import InvalidInputError


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("accounts", help="accounts that log in to the web app (operator, therapist, admin)")
    asub = p.add_subparsers(dest="accounts_cmd", required=True)
    db_help = "database URL (default: db/dressing.sqlite)"
    a = asub.add_parser("add", help="create an account (password from the terminal or standard input)")
    a.add_argument("name")
    a.add_argument("--role", default="operator", help="operator, therapist or admin (default: operator)")
    ls = asub.add_parser("list", help="the accounts, their roles and whether they may log in")
    ls.add_argument("--json", action="store_true", help="print one JSON list")
    pw = asub.add_parser("passwd", help="set a new password (also lifts a lock-out)")
    pw.add_argument("name")
    d = asub.add_parser("disable", help="nobody can log in with the account any more (it is kept)")
    d.add_argument("name")
    for q in (a, ls, pw, d):
        q.add_argument("--db", default=None, help=db_help)
    p.set_defaults(_impl="app.auth.cli:main")


def read_password(confirm: bool = True) -> str:
    """From the terminal (asked twice) or the first line of standard input."""
    if not sys.stdin.isatty():
        line = sys.stdin.readline()
        if not line:
            raise InvalidInputError("no password on standard input (give it as the first line)")
        return line.rstrip("\r\n")
    first = getpass.getpass("Password: ")
    if confirm and getpass.getpass("Password again: ") != first:
        raise InvalidInputError("the two passwords differ; nothing was changed")
    return first


def main(args: argparse.Namespace) -> int:
    from sqlmodel import Session

    from app.auth import admin
    from app.storage.db import create_engine_for, init_db

    engine = create_engine_for(args.db)
    init_db(engine)
    who = _system_user()
    cmd = args.accounts_cmd
    if cmd == "list":
        rows = [_row(a) for a in admin.list_rows(engine)]
        if args.json:
            print(json.dumps(rows, indent=1))
        else:
            _print_table(rows)
        return 0
    if cmd == "add":
        with Session(engine) as s:
            admin.check_new(s, args.name, args.role)  # before asking for a password
        a = admin.add_account(engine, args.name, args.role, read_password(), who, "cli")
        print(f"account {a.username!r} ({a.role}) created")
    elif cmd == "passwd":
        from app.storage import accounts as acc

        with Session(engine) as s:
            acc.get_account(s, args.name)  # unknown name: before asking for a password
        admin.reset_password(engine, args.name, read_password(), who, "cli")
        print(f"password of {args.name!r} changed")
    elif cmd == "disable":
        admin.disable(engine, args.name, who, "cli")
        print(f"account {args.name!r} disabled (kept on record; nobody can log in with it)")
    return 0


def _row(a: AccountRow) -> dict[str, Any]:
    return {
        "username": a.username,
        "role": a.role,
        "active": a.active,
        "created": a.created.isoformat(timespec="seconds"),
        "last_login": a.last_login.isoformat(timespec="seconds") if a.last_login else None,
    }


def _print_table(rows: list[dict[str, Any]]) -> None:
    if not rows:
        print("no accounts (the app runs open on 127.0.0.1 until one exists)")
        return
    w = max(8, *(len(r["username"]) for r in rows))
    print(f"{'username':<{w}}  {'role':<9}  {'active':<6}  last login")
    for r in rows:
        active = "yes" if r["active"] else "no"
        print(f"{r['username']:<{w}}  {r['role']:<9}  {active:<6}  {r['last_login'] or '-'}")


def _system_user() -> str:
    try:
        return f"{getpass.getuser()} (cli)"
    except (KeyError, OSError):
        return "cli"
