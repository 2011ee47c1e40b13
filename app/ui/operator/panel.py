"""The operator's panel, one per browser: episode buttons, control, status, algorithms, screen, events.

viser runs GUI callbacks on its own threads: each one only hands a command
(with this browser's client id) to the runner, which applies it between ticks
(DESIGN section 5). Only the client holding control can press episode
buttons; the others see a notice and a "Take control" button. "Stop robot"
works from every browser, always.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from app.body.person import Placement
from app.session import commands as cmd

PROMPT_PREVIEW_WIDTH = 512  # [px] width of the screen preview in the panel
POLICIES = ("fewest-requests", "paper")


class OperatorPanel:
    """One browser's GUI (``gui`` is ``client.gui``); commands go to ``put`` with ``client`` set."""

    def __init__(
        self,
        gui,
        client: str,
        put: Callable[[object], None],
        profiles: Sequence[str],
        tasks: Sequence[str],
        profile: str,
        policy: str,
        task: str,
        start: Placement,
    ) -> None:
        self.client = client
        self._put = put
        gui.configure_theme(control_width="large")
        self.stop_button = gui.add_button("STOP ROBOT", color="red", icon=None)
        self.stop_button.on_click(lambda _: self.send(cmd.SetMode(mode="aborted")))
        self._control = gui.add_markdown("")
        self.take_control = gui.add_button("Take control", color="orange")
        self.take_control.on_click(lambda _: self.send(cmd.TakeControl()))
        with gui.add_folder("Episode"):
            self.profile = gui.add_dropdown("Simulated person", tuple(profiles), initial_value=profile)
            self.task = gui.add_dropdown("Task", tuple(tasks), initial_value=task)
            self.policy = gui.add_dropdown("Policy", POLICIES, initial_value=policy)
            self.start_button = gui.add_button("Start episode", color="green")
            self.start_button.on_click(lambda _: self.send(self.start_command()))
            self.auto_button = self._button(gui, "Auto", cmd.SetMode(mode="auto"), "blue")
            self.step_button = self._button(gui, "Step", cmd.StepOnce(), None)
            self.pause_button = self._button(gui, "Pause", cmd.SetMode(mode="paused"), None)
        self.episode_buttons = (self.start_button, self.auto_button, self.step_button, self.pause_button)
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
        with gui.add_folder("View", expand_by_default=False):
            self.show_grid = gui.add_checkbox("Show occupancy grid", True)
        self._shown: dict[str, object] = {}

    def send(self, command: cmd.Command) -> None:
        from dataclasses import replace

        self._put(replace(command, client=self.client))

    def start_command(self) -> cmd.StartEpisode:
        return cmd.StartEpisode(profile=self.profile.value, policy=self.policy.value, task=self.task.value)

    def _button(self, gui, label: str, command: cmd.Command, colour: str | None):
        button = gui.add_button(label, color=colour)  # type: ignore[arg-type]
        button.on_click(lambda _: self.send(command))
        return button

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

    def set_prompt(self, text: str, image: np.ndarray) -> None:
        """Show the screen image (H, W, 3) RGB, scaled to the panel's width, when the text changed."""
        if self._changed("prompt", text):
            step = max(1, image.shape[1] // PROMPT_PREVIEW_WIDTH)
            self._prompt.image = np.ascontiguousarray(image[::step, ::step])
