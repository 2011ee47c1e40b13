"""``python -m app accounts add|list|passwd|disable``: the accounts people log in with.

Passwords are read from the terminal (getpass, typed twice) or, when standard
input is not a terminal, from its first line (scripts: ``echo pw | python -m
app accounts add ...``). Every change is audited (who ran it: the system user,
client ``cli``).
"""

from __future__ import annotations

import argparse
import getpass
import json
import sys

from app.errors import InvalidInputError


def add_parser(sub: argparse._SubParsersAction) -> None:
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

    from app.storage import accounts as acc
    from app.storage import audit
    from app.storage.db import create_engine_for, init_db

    engine = create_engine_for(args.db)
    init_db(engine)
    who = _system_user()
    with Session(engine) as s:
        cmd = args.accounts_cmd
        if cmd == "list":
            rows = [_row(a) for a in acc.list_accounts(s)]
            if args.json:
                print(json.dumps(rows, indent=1))
            else:
                _print_table(rows)
            return 0
        if cmd == "add":
            if args.role not in acc.ROLES:  # before asking for a password
                from app.errors import UnknownNameError

                raise UnknownNameError("role", args.role, acc.ROLES)
            if acc.find_account(s, args.name) is not None:
                raise InvalidInputError(
                    f"an account named {args.name!r} already exists (change it with passwd)"
                )
            a = acc.create_account(s, args.name, read_password(), args.role)
            audit.record(s, "account_add", who, "cli", f"account:{a.username}", a.role)
            print(f"account {a.username!r} ({a.role}) created")
        elif cmd == "passwd":
            acc.get_account(s, args.name)  # unknown name: before asking for a password
            acc.set_password(s, args.name, read_password())
            audit.record(s, "account_passwd", who, "cli", f"account:{args.name}")
            print(f"password of {args.name!r} changed")
        elif cmd == "disable":
            acc.disable_account(s, args.name)
            audit.record(s, "account_disable", who, "cli", f"account:{args.name}")
            print(f"account {args.name!r} disabled (kept on record; nobody can log in with it)")
    return 0


def _row(a) -> dict:
    return {
        "username": a.username,
        "role": a.role,
        "active": a.active,
        "created": a.created.isoformat(timespec="seconds"),
        "last_login": a.last_login.isoformat(timespec="seconds") if a.last_login else None,
    }


def _print_table(rows: list[dict]) -> None:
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
