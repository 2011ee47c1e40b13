"""``python -m app bench ui``: the operator console live, with 0, 1 and 5 browsers connected.

Runs the real console (planner worker, viser, the session runner at 30 Hz,
the drawing at 15 Hz) with the simulated person on the wall clock, a new
episode whenever one ends, and prints one JSON object:

- ``ticks_per_s``: engine ticks per second over ``--seconds`` with 0, 1 and 5
  clients connected (keys "0", "1", "5"; the target is the tracker's 30 Hz).
  A client is a websocket client that speaks viser's protocol as a browser
  does (it sends a camera message, so it gets its own panel) and reads
  everything sent to it, without rendering: the browsers of a clinic run on
  other machines, not on the robot's.
- ``bytes_per_s_per_client``: what each of the 5 clients received per second.
- ``page_to_robot_s``: Debian's Chromium loads the page until Baxter's red is
  on screen (the 3D view's pixels read in the page every 0.1 s), in a browser
  that has finished starting (:meth:`app.bench.chromium.Chromium.settle`).
  None without Chromium and Playwright.
- ``rss_growth``: resident memory of this process after ``--episodes`` more
  episodes (the clock runs ``FAST`` times faster for them, one client
  connected) over that after the first episode.
"""

from __future__ import annotations

import argparse
import json
import os
import threading
import time
from typing import Any

import numpy as np

from app.bench import chromium
from app.clock import WallClock
from app.errors import InvalidInputError
from app.session.commands import StartEpisode
from app.session.runner import LiveSettings

FAST = 8.0  # clock speed-up for the memory phase


class ScaledClock(WallClock):
    """A wall clock that can run ``factor`` times faster from now on (continuous)."""

    def __init__(self) -> None:
        self._base, self._t0, self.factor = 0.0, time.monotonic(), 1.0

    def now(self) -> float:
        return self._base + (time.monotonic() - self._t0) * self.factor

    def set_factor(self, factor: float) -> None:
        self._base, self._t0, self.factor = self.now(), time.monotonic(), float(factor)

    def sleep_until(self, t: float) -> None:
        time.sleep(max(0.0, (t - self.now()) / self.factor))


def _rss_bytes() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


class _Client:
    """A viser websocket client that reads everything and counts the bytes."""

    def __init__(self, port: int) -> None:
        import msgspec
        import viser
        from viser._messages import ViewerCameraMessage
        from websockets.sync.client import connect
        from websockets.typing import Subprotocol

        self.bytes = 0
        self._ws = connect(
            f"ws://127.0.0.1:{port}",
            subprotocols=[Subprotocol(f"viser-v{viser.__version__}")],
            max_size=None,
        )
        camera = ViewerCameraMessage(
            wxyz=(1.0, 0.0, 0.0, 0.0),
            position=(2.9, -2.3, 2.1),
            fov=1.0,
            near=0.01,
            far=100.0,
            image_height=700,
            image_width=1000,
            look_at=(0.75, 0.35, 0.95),
            up_direction=(0.0, 0.0, 1.0),
        )
        self._ws.send(msgspec.msgpack.encode(camera.as_serializable_dict()))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self._ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 - closed
                return
            self.bytes += len(msg)

    def close(self) -> None:
        self._stop.set()
        self._ws.close()
        self._thread.join(2.0)


RED_PIXELS_JS = """() => {
  // Baxter's red in the 3D view as shown: the WebGL canvas's pixels (viser keeps its drawing
  // buffer), left of the panel, counted only while the canvas is fully opaque and visible.
  let best = 0;
  for (const c of document.querySelectorAll("canvas")) {
    if (!c.width || !c.height || !c.getContext || c.offsetParent === null) continue;
    if (getComputedStyle(c).opacity !== "1" || getComputedStyle(c).visibility !== "visible") continue;
    const w = Math.floor(c.width * 0.6), h = c.height;
    const o = document.createElement("canvas");
    o.width = w; o.height = h;
    const x = o.getContext("2d");
    x.drawImage(c, 0, 0);
    const d = x.getImageData(0, 0, w, h).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] > 150 && d[i + 1] < 80 && d[i + 2] < 80 && d[i + 3] > 200) n++;
    }
    best = Math.max(best, n);
  }
  return best;
}"""
RED_MIN_PIXELS = 400  # Baxter's red arms and head at 1000 x 700


def _page_to_robot_s(url: str, timeout_s: float = 120.0) -> float | None:
    """Seconds from page load until Baxter's red shows in Chromium's 3D view.

    Polled by reading the view's canvas in the page (:data:`RED_PIXELS_JS`), every 0.1 s: a
    full screenshot took 0.5-10 s each in software GL, which bounded the figure's resolution
    and slowed the page it measured.
    """
    if not chromium.available():
        return None
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        return None

    with chromium.Chromium() as process, sync_playwright() as p:
        browser = chromium.connect(p, process.cdp_url)
        try:
            page = browser.new_context(viewport={"width": 1000, "height": 700}).new_page()
            page.set_default_timeout(timeout_s * 1000)
            process.settle()  # the browser's own start-up is not the page's load (Chromium.settle)
            t0 = time.monotonic()
            page.goto(url, timeout=int(timeout_s * 1000))
            while time.monotonic() - t0 < timeout_s:
                if page.evaluate(RED_PIXELS_JS) > RED_MIN_PIXELS:
                    return round(time.monotonic() - t0, 2)
                time.sleep(0.1)
            return None
        finally:
            browser.close()


def main(args: argparse.Namespace) -> int:
    import tempfile

    from app.experiments.cli import COARSE
    from app.ui.operator.page import CAMERA_LOOK_AT, CAMERA_POSITION, DRAW_HZ, console
    from app.ui.operator.view import LOADING_S
    from app.ui.run import session

    seconds = float(args.seconds)
    if not (np.isfinite(seconds) and seconds > 0):  # before anything starts (it ran, then raised)
        raise InvalidInputError(f"--seconds must be > 0; got {args.seconds}")
    if args.episodes < 1:  # it waited for ever for a negative count of episodes
        raise InvalidInputError(f"--episodes must be >= 1; got {args.episodes}")
    out: dict[str, Any] = {"seconds_per_phase": seconds}
    clock = ScaledClock()
    with (
        tempfile.TemporaryDirectory(prefix="bench-ui-") as tmp,
        session("127.0.0.1", 0, CAMERA_POSITION, CAMERA_LOOK_AT) as run,
    ):
        settings = LiveSettings()
        runner, view = console(run, settings, f"sqlite:///{tmp}/bench.sqlite", COARSE, clock=clock)
        stop = threading.Event()
        episodes = [0]

        def draw() -> None:
            while not stop.is_set():
                if runner.episode is not None and runner.episode.done and runner.commands.empty():
                    episodes[0] += 1
                    runner.put(StartEpisode(profile=settings.profile))
                view.draw(runner.state)
                stop.wait(view.period(DRAW_HZ))

        runner.put(StartEpisode(profile=settings.profile))
        runner.start()
        while not runner.state.running:  # planner and feasible sets ready, the first episode runs
            time.sleep(0.2)
        drawer = threading.Thread(target=draw, daemon=True)
        drawer.start()
        import viser

        assert isinstance(run.server, viser.ViserServer)  # session() started it
        port = run.server.get_port()
        url = f"http://127.0.0.1:{port}"
        try:
            out["page_to_robot_s"] = _page_to_robot_s(url)
        except Exception as e:  # noqa: BLE001 - the browser's trouble must not lose the other figures
            out["page_to_robot_s"], out["page_error"] = None, f"{type(e).__name__}: {str(e)[:200]}"
        ticks: dict[str, float] = {}
        clients: list[_Client] = []
        for n in (0, 1, 5):
            while len(clients) < n:
                clients.append(_Client(port))
            time.sleep(LOADING_S + 1.0)  # the new clients' first scene is sent, the full draw rate is back
            k0, b0, t0 = runner.ticks, [c.bytes for c in clients], time.monotonic()
            time.sleep(seconds)
            dt = time.monotonic() - t0
            ticks[str(n)] = round((runner.ticks - k0) / dt, 1)
            if n == 5:
                rates = [(c.bytes - b) / dt for c, b in zip(clients, b0, strict=True)]
                out["bytes_per_s_per_client"] = round(float(np.mean(rates)))
        out["ticks_per_s"] = ticks
        for c in clients[1:]:
            c.close()
        # Memory: after the first episode, then over args.episodes more (faster clock, one client).
        clock.set_factor(FAST)
        start = episodes[0]
        while episodes[0] < start + 1:
            time.sleep(0.5)
        rss0 = _rss_bytes()
        while episodes[0] < start + 1 + args.episodes:
            time.sleep(0.5)
        out["rss_growth"] = round(_rss_bytes() / rss0, 3)
        out["rss_mb_after_first"] = round(rss0 / 2**20, 1)
        out["episodes"] = episodes[0]
        stop.set()
        drawer.join(5.0)
        clients[0].close()
    out["load_avg_1min"] = round(os.getloadavg()[0], 2)
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")
    return 0
