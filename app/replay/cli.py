"""``python -m app episodes list|show|export|import``: past episodes on the command line."""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.errors import InvalidInputError

if TYPE_CHECKING:
    from sqlmodel import Session


def add_parser(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("episodes", help="list, show, export (JSON, MCAP) and import stored episodes")
    esub = p.add_subparsers(dest="episodes_cmd", required=True)

    def db(q: argparse.ArgumentParser) -> None:
        q.add_argument("--db", default=None, help="database URL (default: db/dressing.sqlite)")

    ls = esub.add_parser("list", help="episodes, newest first")
    ls.add_argument("--user", default=None, help="only this user's (name or id)")
    ls.add_argument("--task", default=None, help="only this task's")
    ls.add_argument("--outcome", default=None, help="only this outcome's (e.g. success, interrupted)")
    ls.add_argument("--since", default=None, metavar="YYYY-MM-DD", help="started on or after this day (UTC)")
    ls.add_argument("--until", default=None, metavar="YYYY-MM-DD", help="started on or before this day (UTC)")
    ls.add_argument("--limit", type=int, default=None, help="at most this many")
    ls.add_argument("--json", action="store_true", help="print one JSON list")
    db(ls)
    sh = esub.add_parser("show", help="one episode: summary, constraints at start and end, events")
    sh.add_argument("id", type=int)
    sh.add_argument("--json", action="store_true", help="print one JSON object")
    db(sh)
    ex = esub.add_parser("export", help="write one episode to a JSON or MCAP file")
    ex.add_argument("id", type=int)
    ex.add_argument("--format", choices=["json", "mcap"], default="json")
    ex.add_argument("-o", "--output", required=True, help="file to write")
    db(ex)
    im = esub.add_parser("import", help="store an episode from a JSON export")
    im.add_argument("file")
    db(im)
    p.set_defaults(_impl="app.replay.cli:main")
    r = sub.add_parser("replay", help="the episode browser and replay in the browser (its own server)")
    r.add_argument("--host", default="127.0.0.1", help="address the replay pages listen on")
    r.add_argument("--port", type=int, default=8081, help="port of the replay pages (the console has 8080)")
    db(r)
    r.add_argument("--headless-seconds", type=float, default=None, metavar="N", help="run N seconds (tests)")
    r.set_defaults(_impl="app.ui.replay.page:main")


def main(args: argparse.Namespace) -> int:
    from sqlmodel import Session

    from app.storage.db import create_engine_for, init_db

    engine = create_engine_for(args.db)
    init_db(engine)
    with Session(engine, expire_on_commit=False) as s:
        return {"list": _list, "show": _show, "export": _export, "import": _import}[args.episodes_cmd](
            s, args
        )


def _list(s: Session, args: argparse.Namespace) -> int:
    from app.storage.episode_list import list_summaries

    if args.limit is not None and args.limit < 1:
        raise InvalidInputError(f"--limit must be at least 1; got {args.limit}")
    user = int(args.user) if args.user is not None and args.user.isdigit() else args.user
    rows = list_summaries(s, user, args.task, args.outcome, args.since, args.until, args.limit)
    if args.json:
        print(json.dumps([r.to_json() for r in rows]))
        return 0
    if not rows:
        print("no episodes")
        return 0
    head = (
        f"{'id':>5}  {'started (UTC)':<16}  {'user':<28} {'task':<10} {'outcome':<13} "
        f"{'req':>3} {'dur s':>7}  source"
    )
    print(head)
    for r in rows:
        print(
            f"{r.id:>5}  {r.started:%Y-%m-%d %H:%M}  {r.user[:28]:<28} {r.task[:10]:<10} {r.outcome:<13} "
            f"{r.n_requests:>3} {r.duration_s:>7.1f}  {r.source}"
        )
    return 0


def _show(s: Session, args: argparse.Namespace) -> int:
    from app.storage.episode_io import constraints_at_start_and_end
    from app.storage.episode_list import summary_of
    from app.storage.episodes import get_episode, read_events
    from app.storage.frames import frame_index

    summ = summary_of(s, args.id)
    ep = get_episode(s, args.id)
    imported = ep.info.get("imported")
    c0, c1 = (
        (imported["constraints_start"], imported["constraints_end"])
        if imported
        else constraints_at_start_and_end(s, ep)
    )
    events = read_events(s, args.id)
    chunks = frame_index(s, args.id)
    n_frames = sum(c.n_frames for c in chunks)
    if args.json:
        out = summ.to_json() | {
            "seed": ep.seed,
            "info": ep.info,
            "frames": n_frames,
            "constraints_start": c0,
            "constraints_end": c1,
            "events": [{"seq": e.seq, "t": e.t, "kind": e.kind, "payload": e.payload} for e in events],
        }
        print(json.dumps(out))
        return 0
    print(
        f"episode {summ.id}: {summ.user}, task {summ.task}, policy {summ.policy}, seed {ep.seed}, "
        f"{summ.source}\nstarted {summ.started:%Y-%m-%d %H:%M:%S} UTC, outcome {summ.outcome}, "
        f"{summ.n_requests} requests, {summ.duration_s:.1f} s, {len(events)} events, {n_frames} frames"
    )
    for title, cs in (("constraints at the start", c0), ("constraints at the end", c1)):
        print(f"{title}: " + ("none" if not cs else ""))
        for c in cs:
            lock = ", locked" if c.get("locked") else ""
            print(
                f"  {c['part']}.{c['axis']} {c['op']} {c['bound']:.3f}  Ns={c['ns']} Nf={c['nf']} "
                f"({c['source']}{lock})"
            )
    print("events:")
    for e in events:
        print(f"  {e.t:8.2f} s  {e.payload.get('line', ''):<5} {e.kind:<20} {_brief(e.kind, e.payload)}")
    return 0


def _brief(kind: str, p: dict[str, Any]) -> str:
    keys = {
        "request_shown": ("text",),
        "episode_finished": ("outcome", "message"),
        "plan_attempted": ("goal", "status", "reason"),
        "execution_started": ("goal", "arm"),
        "execution_halted": ("goal", "why"),
        "goal_reached": ("goal",),
        "goal_infeasible": ("goal", "reason"),
        "expectation_checked": ("action", "met"),
        "constraint_changed": ("change", "constraint"),
        "mode_changed": ("mode",),
        "no_placement": ("advice",),
        "placement_chosen": ("placement",),
    }.get(kind, ())
    return "  ".join(str(p[k]) for k in keys if p.get(k) not in (None, ""))[:100]


def _export(s: Session, args: argparse.Namespace) -> int:
    out = Path(args.output)
    if not out.parent.exists():
        raise InvalidInputError(f"cannot write {out}: its folder {out.parent} does not exist")
    if args.format == "json":
        from app.storage.episode_io import export_episode, write_json

        doc = export_episode(s, args.id)
        write_json(doc, out)
        print(f"episode {args.id}: {len(doc['events'])} events, {len(doc['frames'])} frames -> {out}")
    else:
        from app.replay.mcap_export import export_mcap

        counts = export_mcap(s, args.id, out)
        print(f"episode {args.id} -> {out} (" + ", ".join(f"{k}: {v}" for k, v in counts.items()) + ")")
    return 0


def _import(s: Session, args: argparse.Namespace) -> int:
    from app.storage.episode_io import import_episode, read_json

    doc = read_json(args.file)
    eid = import_episode(s, doc, args.file)
    print(f"imported {args.file} as episode {eid} ({len(doc['events'])} events, {len(doc['frames'])} frames)")
    return 0
