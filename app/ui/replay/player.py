"""One browser's episode browser and replay: its own timeline, its own scene (``client.scene``).

Everything here belongs to one client: the filters, the list, the episode
open, the time, play/pause and speed, and the 3D scene drawn into that
client's own scene. Several browsers replay different episodes (or the same
one at different times) without seeing each other, and none of them touches
the live console's scene or its session.

viser runs GUI callbacks on its threads and the player has a thread of its
own while playing: every change of time goes through :meth:`ReplayPlayer.seek`,
which draws under one lock.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, Literal

import numpy as np
import viser

from app.errors import DressingError
from app.replay.catalog import EpisodeCatalog, Filters
from app.replay.loader import EpisodeReplay, Marker
from app.snapshot import ARMS, Snapshot
from app.storage.episode_list import EpisodeSummary
from app.ui.scene import SceneView
from app.ui.scene.paths import gripper_path
from app.ui.scene.shown import Shown, same_pose
from app.ui.scene.view import SceneTarget
from app.ui.widgets.algorithms import algorithms_html
from app.ui.widgets.inputs import set_value
from app.ui.widgets.text import constraints_markdown, describe_event, events_markdown

if TYPE_CHECKING:
    from app.auth.policy import Principal
    from app.robot.model import BaxterModel


SPEEDS = ("0.25x", "0.5x", "1x", "2x", "4x", "8x")
PLAY_HZ = 10.0  # [1/s] timeline steps while playing
ANY = "(any)"
LIST_ROWS = 25  # episodes shown in the list
PREVIEW_WIDTH = 512  # [px] Baxter's screen in the panel


def episode_label(e: EpisodeSummary) -> str:
    return (
        f"#{e.id} · {e.started:%Y-%m-%d %H:%M} · {e.user} · {e.task} · {e.outcome} · "
        f"{e.n_requests} req · {e.duration_s:.0f} s · {e.source}"
    )


def episodes_markdown(rows: Sequence[EpisodeSummary]) -> str:
    if not rows:
        return "no episodes match"
    head = "| # | date (UTC) | user | task | outcome | req. | s | source |\n" + "|---" * 8 + "|"
    lines = [
        f"| {e.id} | {e.started:%Y-%m-%d %H:%M} | {e.user} | {e.task} | "
        f"{'**interrupted**' if e.interrupted else e.outcome} | {e.n_requests} | {e.duration_s:.0f} "
        f"| {e.source} |"
        for e in rows[:LIST_ROWS]
    ]
    more = f"\n\n{len(rows) - LIST_ROWS} more: narrow the filters" if len(rows) > LIST_ROWS else ""
    return head + "\n" + "\n".join(lines) + more


class ReplayPlayer:
    """The browser and replay page of one client (``client.gui``, ``client.scene``)."""

    def __init__(
        self,
        client: viser.ClientHandle,
        catalog: EpisodeCatalog,
        load_robot: bool = True,
        scene_target: SceneTarget | None = None,
        allowed: Callable[[], Principal | None] | None = None,
    ) -> None:
        """``scene_target``: what the scene draws into (default the client; the app's page gives one
        placed beside the live scene); ``allowed``: the gate's current principal (None: logged out)."""
        self.client, self.catalog = client, catalog
        self._allowed = allowed
        self.replay: EpisodeReplay | None = None
        self.t = 0.0
        self.playing = False
        self.speed = 1.0
        self._lock = threading.RLock()
        self._shown = Shown()
        self._stop = threading.Event()
        self._setting_slider = False
        gui = client.gui
        gui.configure_theme(control_width="large")
        gui.add_markdown("## Episodes and replay")
        with gui.add_folder("Episode browser") as self.browser_folder:
            self.f_user = gui.add_dropdown("User", (ANY,))
            self.f_task = gui.add_dropdown("Task", (ANY,))
            self.f_outcome = gui.add_dropdown("Outcome", (ANY,))
            self.f_since = gui.add_text("From (YYYY-MM-DD)", "")
            self.f_until = gui.add_text("To (YYYY-MM-DD)", "")
            self.apply = gui.add_button("Apply filters")
            self.apply.on_click(lambda _: self.refresh())
            self.table = gui.add_markdown("")
            self.pick = gui.add_dropdown("Episode", ("-",))
            self.open_button = gui.add_button("Open episode", color="green")
            self.open_button.on_click(lambda _: self.open_picked())
        with gui.add_folder("Replay") as self.replay_folder:
            self.status = gui.add_markdown("No episode open.")
            self.timeline = self._timeline(1.0, (), disabled=True)
            self.buttons = gui.add_button_group("Controls", ("◀ event", "Play", "Pause", "event ▶"))
            self.buttons.on_click(lambda e: self._button(e.target.value))
            self.speed_pick = gui.add_dropdown("Speed", SPEEDS, initial_value="1x")
            self.speed_pick.on_update(lambda _: self._set_speed())
            self.jump = gui.add_dropdown("Jump to event", ("-",))
            self.jump.on_update(lambda _: self._jumped())
        with gui.add_folder("Baxter's screen"):
            blank = np.zeros((PREVIEW_WIDTH * 600 // 1024, PREVIEW_WIDTH, 3), np.uint8)
            self.screen_image = gui.add_image(blank, format="jpeg")
            self.screen_text = gui.add_markdown("")
        with gui.add_folder("Algorithms 1 and 2"):
            self.algorithms = gui.add_html(algorithms_html(""))
        with gui.add_folder("Constraints then"):
            self.constraints = gui.add_markdown("-")
        with gui.add_folder("Events", expand_by_default=False):
            self.recent = gui.add_markdown("-")
        self._ids: dict[str, int] = {}
        self._jumps: dict[str, float] = {}
        self.scene: SceneView | None = None
        """None while Baxter's meshes load: an episode opened meanwhile shows its texts first."""
        self.refresh()  # the list first: the robot's meshes take a few seconds to load
        self._scene_ready(SceneView(scene_target or client, load_robot=load_robot))
        self._thread = threading.Thread(target=self._play_loop, daemon=True, name="replay-player")
        self._thread.start()

    def _scene_ready(self, scene: SceneView) -> None:
        with self._lock:
            self.scene = scene
            if self.replay is not None:  # opened while the meshes loaded: its scene now
                self._shown.clear()
                self._draw()

    # --- the browser -----------------------------------------------------------------------

    def notify(self, title: str, text: str, colour: Literal["red", "yellow"] = "red") -> None:
        self.client.add_notification(title, text, auto_close_seconds=10.0, color=colour)

    def filters(self) -> Filters:
        def val(d: viser.GuiDropdownHandle[str]) -> str | None:
            return None if d.value == ANY else d.value

        return Filters(
            val(self.f_user), val(self.f_task), val(self.f_outcome), self.f_since.value, self.f_until.value
        )

    def refresh(self) -> None:
        """Fill the filter choices and the list (newest first) from the database."""
        try:
            ch = self.catalog.choices()
            for d, key in ((self.f_user, "user"), (self.f_task, "task"), (self.f_outcome, "outcome")):
                keep = d.value
                d.options = (ANY, *ch[key])
                set_value(d, keep if keep in d.options else ANY)
            rows = self.catalog.episodes(self.filters())
        except DressingError as e:
            self.notify("Cannot list episodes", str(e))
            return
        self.table.content = episodes_markdown(rows)
        self._ids = {episode_label(e): e.id for e in rows}
        self.pick.options = tuple(self._ids) or ("-",)

    def open_picked(self) -> None:
        eid = self._ids.get(self.pick.value)
        if eid is None:
            self.notify("No episode", "Pick an episode from the list first.", "yellow")
            return
        self.open(eid)

    def open(self, episode_id: int) -> None:
        if self._allowed is not None and self._allowed() is None:
            self.notify("Logged out", "Your session has ended: log in again to replay episodes.")
            return
        try:
            replay = self.catalog.open(episode_id)
        except DressingError as e:
            self.notify("Cannot open the episode", str(e))
            return
        with self._lock:
            self.playing = False
            self.replay = replay
            self._shown.clear()
            self._jumps = {
                f"{m.t:6.1f} s · {m.line} · {m.mark}: {m.label}"[:110]: m.t for m in replay.markers
            }
            self.jump.options = tuple(self._jumps) or ("-",)
            self.timeline.remove()  # a new one: viser sets a slider's marks only as it adds it
            with self.replay_folder:
                end_s = max(math.ceil(replay.duration * 10.0) / 10.0, 0.1)
                self.timeline = self._timeline(end_s, replay.markers)
            self.seek(0.0)
        self.browser_folder.expand_by_default = (
            False  # make room for the replay (the list stays a click away)
        )

    # --- time ------------------------------------------------------------------------------

    def _timeline(
        self, end_s: float, markers: Sequence[Marker], disabled: bool = False
    ) -> viser.GuiSliderHandle[float]:
        """The time slider from 0 to ``end_s`` [s], the events marked on it, under the status
        (call it inside the Replay folder)."""
        timeline = self.client.gui.add_slider(
            "Time [s]",
            0.0,
            end_s,
            0.05,
            0.0,
            disabled=disabled,
            marks=tuple(m.t for m in markers),
            order=self.status.order + 0.5,
        )
        timeline.on_update(lambda _: self._scrubbed())
        return timeline

    def seek(self, t: float) -> None:
        """Show the episode at time t [s] (clamped), and put the timeline there."""
        with self._lock:
            if self.replay is None:
                return
            self.t = min(max(float(t), 0.0), self.replay.duration)
            if abs(self.timeline.value - self.t) > 1e-6:
                self._setting_slider = True
                try:
                    set_value(self.timeline, round(self.t, 3))
                finally:
                    self._setting_slider = False
            self._draw()

    def _scrubbed(self) -> None:
        if not self._setting_slider:
            self.seek(float(self.timeline.value))

    def _button(self, label: str) -> None:
        if self.replay is None:
            return
        if label == "Play":
            if self.t >= self.replay.duration - 1e-6:
                self.seek(0.0)
            self.playing = True
        elif label == "Pause":
            self.playing = False
        elif label == "event ▶":
            m = self.replay.next_marker(self.t)
            if m is not None:
                self.seek(m.t)
        elif label == "◀ event":
            m = self.replay.previous_marker(self.t)
            self.seek(0.0 if m is None else m.t)

    def _set_speed(self) -> None:
        self.speed = float(self.speed_pick.value.rstrip("x"))

    def _jumped(self) -> None:
        t = self._jumps.get(self.jump.value)
        if t is not None:
            self.playing = False
            self.seek(t)

    def _play_loop(self) -> None:
        last = time.monotonic()
        while not self._stop.wait(1.0 / PLAY_HZ):
            now = time.monotonic()
            dt, last = now - last, now
            if self.playing and self.replay is not None:
                t = self.t + dt * self.speed
                if t >= self.replay.duration:
                    self.playing = False
                self.seek(t)

    def close(self) -> None:
        self._stop.set()

    # --- drawing ---------------------------------------------------------------------------

    def _draw(self) -> None:
        r = self.replay
        assert r is not None
        s = r.at(self.t)
        image = None if self.scene is None else self._draw_scene(s, self.scene)
        e = r.summary
        self.status.content = (
            f"**episode {e.id}** · {e.user} · {e.task} · {e.outcome} · {e.source}  \n"
            f"**{self.t:.1f} s** of {r.duration:.1f} s · phase {s.phase.replace('_', ' ') or '-'} · "
            f"line {s.line or '-'} · requests {s.requests} · tracking {s.tracking}{_safety_words(s)}"
        )
        if image is not None and self._shown.changed("screen", s.screen.text):
            step = max(1, image.shape[1] // PREVIEW_WIDTH)
            self.screen_image.image = np.ascontiguousarray(image[::step, ::step])
            self.screen_text.content = f'Screen: "{s.screen.text}"' if s.screen.text else "Screen: (blank)"
        last = "" if s.last_event is None else describe_event(s.last_event)
        html = algorithms_html(s.line, last)
        if self._shown.changed("algorithms", html, lambda a, b: a == b):
            self.algorithms.content = html
        self.constraints.content = constraints_markdown(s)
        self.recent.content = events_markdown(s.recent)

    def _draw_scene(self, s: Snapshot, sc: SceneView) -> np.ndarray:
        """The scene at the snapshot (only what changed is sent); Baxter's screen image."""
        with self.client.atomic():
            if s.q:
                sc.set_robot(s.q)
            if self._shown.changed("person", s.skeleton, same_pose):
                sc.set_person(s.skeleton)
            if self._shown.changed("grid", s.grid):
                sc.set_grid(s.grid)
            if self._shown.changed("goals", s.goals):
                sc.set_goals(s.goals)
            if self._shown.changed("path", s.path):
                p = s.path
                sc.set_path(None if p is None else gripper_path(sc_baxter(), p.arm, p.trajectory))
            if self._shown.changed("constraints", tuple(c.text for c in s.constraints), lambda a, b: a == b):
                sc.set_constraints(s.constraints)
            return sc.set_screen(s.screen.text)


def _safety_words(s: Snapshot) -> str:
    """The safety monitor's hold on a moving arm then ("right arm at 40 % speed"), or ""."""
    words = [
        f"{arm} arm held (protective stop)" if m.scale < 0.02 else f"{arm} arm at {m.scale:.0%} speed"
        for arm, m in zip(ARMS, s.motions, strict=False)
        if m.moving(s.t) and m.scale < 0.995
    ]
    return "  \n**safety: " + ", ".join(words) + "**" if words else ""


def sc_baxter() -> BaxterModel:
    from app.robot.model import default_baxter

    return default_baxter()
