"""``python -m app replay``: the episode browser and replay in viser, a server of their own.

Replay runs beside the live console, not inside it: its own viser server
(own port) and process, reading the database only. Each browser gets its
own :class:`~app.ui.replay.player.ReplayPlayer` (list, filters, timeline,
scene), so several replays run at once and none of them touches the live
session, its scene or its interpreter lock.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import time
import traceback
from typing import TYPE_CHECKING

import numpy as np

from app.replay.catalog import EpisodeCatalog
from app.storage.db import create_engine_for, init_db
from app.ui.run import CtrlC, check_port, start_server

if TYPE_CHECKING:
    import viser

CAMERA_POSITION = (2.9, -2.3, 2.1)  # [m] as the console's first view
CAMERA_LOOK_AT = (0.75, 0.35, 0.95)


def main(args: argparse.Namespace) -> int:
    seconds = args.headless_seconds
    if seconds is not None and not (np.isfinite(seconds) and seconds > 0):
        print(f"error: --headless-seconds must be > 0; got {seconds}", file=sys.stderr)
        return 2
    check_port(args.host, args.port)  # out of range or taken: an error before anything starts
    engine = create_engine_for(args.db)
    init_db(engine)
    catalog = EpisodeCatalog(engine)
    from app.ui.replay.player import ReplayPlayer

    ctrl_c = CtrlC()
    previous = signal.signal(signal.SIGINT, ctrl_c)
    server = None
    players: dict[int, ReplayPlayer] = {}
    try:
        server = start_server(args.host, args.port, CAMERA_POSITION, CAMERA_LOOK_AT)
        server.gui.set_panel_label("Dressing assistant: episodes")

        def connect(client: viser.ClientHandle) -> None:
            try:
                players[client.client_id] = ReplayPlayer(client, catalog)
            except Exception:  # viser would drop it silently: say it, and tell the browser
                traceback.print_exc()
                client.add_notification("Replay failed", "The replay page could not start: see the log.")

        def disconnect(client: viser.ClientHandle) -> None:
            p = players.pop(client.client_id, None)
            if p is not None:
                p.close()

        server.on_client_connect(connect)
        server.on_client_disconnect(disconnect)
        host = "localhost" if args.host in ("0.0.0.0", "") else args.host
        print(f"Dressing assistant replay: http://{host}:{server.get_port()}  (Ctrl-C to stop)", flush=True)
        end = None if seconds is None else time.monotonic() + seconds
        while not ctrl_c.pressed and (end is None or time.monotonic() < end):
            time.sleep(0.2)
    except KeyboardInterrupt:
        pass
    finally:
        with contextlib.suppress(KeyboardInterrupt):
            for p in players.values():
                p.close()
            if server is not None:
                server.stop()
        signal.signal(signal.SIGINT, previous)
    return 0
