"""The operator's panel, one per browser: episode buttons, control, status, algorithms, screen, events.

viser runs GUI callbacks on its own threads: each one only hands a command
(with this browser's client id) to the runner, which applies it between ticks
(DESIGN section 5). Only the client holding control can press episode
buttons; the others see a notice and a "Take control" button. "Stop robot"
works from every browser, always.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Literal

import numpy as np
import viser

from app.body.person import Placement
from app.session import commands as cmd
from app.session.recorder import UserInfo
from app.ui.widgets.inputs import set_value

PROMPT_PREVIEW_WIDTH = 512  # [px] width of the screen preview in the panel
POLICIES = ("fewest-requests", "paper")
ROS_SOURCE = {"OpenNI tracker (ROS /tf)": "ros"}  # offered when the app was started with --tracker ros
TRACKED_USERS = ("nearest", "1", "2", "3", "4", "5", "6")  # OpenNI numbers its users from 1
PROFILE_USER = "(the simulated person's own record)"
SOURCES = {
    "simulated person": "simulated",
    "live tracker (UDP)": "udp",
    "live tracker (WebSocket)": "websocket",
    "recording (1x)": "recording",
}
LOST_NOTICE = (
    "<div style='background:#c62828;color:white;font-size:26px;font-weight:bold;"
    "padding:12px;border-radius:6px;text-align:center'>TRACKER LOST<br>"
    "<span style='font-size:16px'>the arm is halted until the person is seen again</span></div>"
)


def legend_html() -> str:
    """A small legend of the scene's colours."""
    from app.ui.scene.view import LEGEND

    rows = "".join(
        f"<div><span style='display:inline-block;width:12px;height:12px;margin-right:6px;"
        f"background:rgb{c}'></span>{name}</div>"
        for name, c in LEGEND
    )
    return f"<div style='font-size:12px;line-height:1.5'>{rows}</div>"


class OperatorPanel:
    """One browser's GUI (``gui`` is ``client.gui``); commands go to ``put`` with ``client`` set."""

    def __init__(
        self,
        gui: viser.GuiApi,
        client: str,
        put: Callable[[cmd.Command], None],
        profiles: Sequence[str],
        tasks: Sequence[str],
        profile: str,
        policy: str,
        task: str,
        start: Placement,
        hardware: tuple[str, str] | None = None,
    ) -> None:
        """``hardware``: (robot, tracker) of a run with real parts: ("ros", "ros"), ("ros", ""), ..."""
        self.client = client
        self._put = put
        gui.configure_theme(control_width="large")
        self.stop_button = gui.add_button("STOP ROBOT", color="red", icon=None)
        self.stop_button.on_click(lambda _: self.send(cmd.SetMode(mode="aborted")))
        self._lost = gui.add_html("")
        self._control = gui.add_markdown("")
        self.take_control = gui.add_button("Take control", color="orange")
        self.take_control.on_click(lambda _: self.send(cmd.TakeControl()))
        self._hardware: viser.GuiMarkdownHandle | None = None
        if hardware is not None:  # (robot, tracker) kinds of a run with real parts
            with gui.add_folder("Hardware"):
                self._hardware = gui.add_markdown("")
                if hardware[1] == "ros":
                    self.tracked_user = gui.add_dropdown(
                        "Tracked user", TRACKED_USERS, initial_value="nearest"
                    )
                    self.tracked_user.on_update(lambda _: self._put_tracked_user())
        self._user_ids: dict[str, int | None] = {PROFILE_USER: None}
        self._wanted_user = ""
        with gui.add_folder("Episode"):
            self.user = gui.add_dropdown("User", (PROFILE_USER,), initial_value=PROFILE_USER)
            self.profile = gui.add_dropdown("Simulated person", tuple(profiles), initial_value=profile)
            self.task = gui.add_dropdown("Task", tuple(tasks), initial_value=task)
            self.policy = gui.add_dropdown("Policy", POLICIES, initial_value=policy)
            self.start_in_step = gui.add_checkbox("Start in step mode", False)
            self.start_button = gui.add_button("Start episode", color="green")
            self.start_button.on_click(lambda _: self.send(self.start_command()))
            self.auto_button = self._button(gui, "Auto", cmd.SetMode(mode="auto"), "blue")
            self.step_button = self._button(gui, "Step", cmd.StepOnce(), None)
            self.pause_button = self._button(gui, "Pause", cmd.SetMode(mode="paused"), None)
        with gui.add_folder("New user", expand_by_default=False):
            self.new_name = gui.add_text("Name or code", "")
            self.new_height = gui.add_number("Height [m]", 1.70, min=0.5, max=2.5, step=0.01)
            self.new_seated = gui.add_checkbox("Seated (wheelchair)", False)
            self.new_notes = gui.add_text("Notes", "")
            self.create_button = gui.add_button("Create user", color="green")
            self.create_button.on_click(lambda _: self._create_user())
        with gui.add_folder("Person source", expand_by_default=False):
            sources = (*SOURCES, *ROS_SOURCE) if hardware is not None and hardware[1] == "ros" else SOURCES
            self.source_kind = gui.add_dropdown("Source", tuple(sources), initial_value="simulated person")
            self.source_port = gui.add_number("Tracker port", 9100, min=0, max=65535, step=1)
            self.source_path = gui.add_text("Recording file", "")
            self.source_button = gui.add_button("Use this source")
            self.source_button.on_click(lambda _: self._choose_source())
            self._source = gui.add_markdown("-")
        self.episode_buttons = (
            self.start_button,
            self.auto_button,
            self.step_button,
            self.pause_button,
            self.create_button,
            self.source_button,
        )
        with gui.add_folder("Status"):
            self._status = gui.add_markdown("Starting ...")
        with gui.add_folder("Algorithms 1 and 2"):
            self._algorithms = gui.add_html("")
        with gui.add_folder("Baxter's screen"):
            blank = np.zeros((PROMPT_PREVIEW_WIDTH * 600 // 1024, PROMPT_PREVIEW_WIDTH, 3), np.uint8)
            self._prompt = gui.add_image(blank, format="jpeg")
        with gui.add_folder("Last events", expand_by_default=False):
            self._events = gui.add_markdown("-")
        with gui.add_folder("Constraints"):
            self._constraints = gui.add_markdown("none learned yet")
        with gui.add_folder("Person (simulated)", expand_by_default=False):
            self.x = gui.add_slider("x [m]", 0.3, 1.6, 0.01, float(start.x))
            self.y = gui.add_slider("y [m]", -0.8, 0.8, 0.01, float(start.y))
            self.yaw = gui.add_slider("yaw [deg]", -90.0, 90.0, 1.0, float(np.rad2deg(start.yaw)))
            for s in (self.x, self.y, self.yaw):
                s.on_update(lambda _: self._put_placement())
        with gui.add_folder("View and legend", expand_by_default=False):
            self.show_grid = gui.add_checkbox("Show occupancy grid", True)
            self.show_placements = gui.add_checkbox("Show feasible placements P", False)
            gui.add_html(legend_html())
        self._shown: dict[str, object] = {}

    def send(self, command: cmd.Command) -> None:
        from dataclasses import replace

        self._put(replace(command, client=self.client))

    def start_command(self) -> cmd.StartEpisode:
        return cmd.StartEpisode(
            profile=self.profile.value,
            policy=self.policy.value,
            task=self.task.value,
            user_id=self._user_ids.get(self.user.value),
            mode="step" if self.start_in_step.value else "auto",
        )

    def _create_user(self) -> None:
        name = str(self.new_name.value).strip()
        self._wanted_user = name  # selected here once the runner lists it
        self.send(
            cmd.CreateUser(
                name=name,
                height_m=float(self.new_height.value),
                seated=bool(self.new_seated.value),
                notes=str(self.new_notes.value),
            )
        )

    def _choose_source(self) -> None:
        kind = {**SOURCES, **ROS_SOURCE}[self.source_kind.value]
        self.send(
            cmd.ChooseSource(
                kind=kind,
                port=int(self.source_port.value),
                path=str(self.source_path.value),
                profile=self.profile.value,
            )
        )

    def _button(
        self, gui: viser.GuiApi, label: str, command: cmd.Command, colour: Literal["blue"] | None
    ) -> viser.GuiButtonHandle:
        button = gui.add_button(label, color=colour)
        button.on_click(lambda _: self.send(command))
        return button

    def _put_tracked_user(self) -> None:
        v = self.tracked_user.value
        self.send(cmd.SelectTrackedUser(user=0 if v == "nearest" else int(v)))

    def set_hardware(self, markdown: str) -> None:
        if self._hardware is not None and self._changed("hardware", markdown):
            self._hardware.content = markdown

    def _put_placement(self) -> None:
        yaw = float(np.deg2rad(self.yaw.value))
        self.send(cmd.MovePerson(x=float(self.x.value), y=float(self.y.value), yaw=yaw))

    # --- updates (from the drawing thread; only what changed is sent) -----------------------

    def _changed(self, key: str, value: object) -> bool:
        if self._shown.get(key, object()) == value:
            return False
        self._shown[key] = value
        return True

    def set_control(self, controller: str) -> None:
        """Episode buttons work only in the browser holding control (or before anyone took it)."""
        mine = controller in ("", self.client)
        if not self._changed("control", mine):
            return
        for b in self.episode_buttons:
            b.disabled = not mine
        self.take_control.visible = not mine
        self._control.content = (
            "" if mine else "**Another console has control.** Press *Take control* to run episodes here."
        )

    def set_users(self, users: Sequence[UserInfo]) -> None:
        """The user dropdown lists the database's users; a user this browser created gets selected."""
        if not self._changed("users", users):
            return
        ids = {PROFILE_USER: None, **{u.label: u.id for u in users}}
        self._user_ids = ids
        self.user.options = tuple(ids)
        wanted = next((u.label for u in users if u.name == self._wanted_user), None)
        if wanted is not None:
            set_value(self.user, wanted)
            self._wanted_user = ""

    def set_tracker_lost(self, lost: bool) -> None:
        if self._changed("lost", lost):
            self._lost.content = LOST_NOTICE if lost else ""

    def set_source(self, markdown: str) -> None:
        if self._changed("source", markdown):
            self._source.content = markdown

    def set_status(self, markdown: str) -> None:
        if self._changed("status", markdown):
            self._status.content = markdown

    def set_algorithms(self, html: str) -> None:
        if self._changed("algorithms", html):
            self._algorithms.content = html

    def set_events(self, markdown: str) -> None:
        if self._changed("events", markdown):
            self._events.content = markdown

    def set_constraints(self, markdown: str) -> None:
        if self._changed("constraints", markdown):
            self._constraints.content = markdown

    def set_prompt(self, screen: object, image: np.ndarray) -> None:
        """Show the screen image (H, W, 3) RGB, scaled to the panel's width, when the text changed."""
        if self._changed("prompt", screen):
            step = max(1, image.shape[1] // PROMPT_PREVIEW_WIDTH)
            self._prompt.image = np.ascontiguousarray(image[::step, ::step])
