"""The live view's control panel: episode buttons, person sliders, status, events, constraints.

viser runs GUI callbacks on its own threads: each one only hands a command
to the runner (``put``), which applies it between ticks (DESIGN section 5).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import viser

from app.body.person import Placement
from app.ui.live_world import MovePerson, SetMode, StartEpisode, StepOnce

PROMPT_PREVIEW_WIDTH = 512  # [px] width of the screen preview in the panel
POLICIES = ("fewest-requests", "paper")


class LivePanel:
    """The GUI of ``make run``; commands go to ``put``."""

    def __init__(
        self,
        server: viser.ViserServer,
        put: Callable[[object], None],
        profiles: Sequence[str],
        profile: str,
        policy: str,
        start: Placement,
    ) -> None:
        self._put = put
        gui = server.gui
        gui.configure_theme(control_width="large")
        with gui.add_folder("Episode"):
            self.profile = gui.add_dropdown("User profile", tuple(profiles), initial_value=profile)
            self.policy = gui.add_dropdown("Policy", POLICIES, initial_value=policy)
            start_button = gui.add_button("Start episode", color="green")
            start_button.on_click(lambda _: put(StartEpisode(self.profile.value, self.policy.value)))
            self._button(gui, "Auto", SetMode("auto"), "blue")
            self._button(gui, "Step", StepOnce(), None)
            self._button(gui, "Pause", SetMode("paused"), None)
            self._button(gui, "Stop robot", SetMode("aborted"), "red")
        with gui.add_folder("Status"):
            self._status = gui.add_markdown("Starting ...")
        with gui.add_folder("Baxter's screen"):
            blank = np.zeros((PROMPT_PREVIEW_WIDTH * 600 // 1024, PROMPT_PREVIEW_WIDTH, 3), np.uint8)
            self._prompt = gui.add_image(blank, format="jpeg")
        with gui.add_folder("Last events"):
            self._events = gui.add_markdown("-")
        with gui.add_folder("Constraints"):
            self._constraints = gui.add_markdown("none learned yet")
        with gui.add_folder("Person (simulated)", expand_by_default=False):
            self.x = gui.add_slider("x [m]", 0.3, 1.6, 0.01, float(start.x))
            self.y = gui.add_slider("y [m]", -0.8, 0.8, 0.01, float(start.y))
            self.yaw = gui.add_slider("yaw [deg]", -90.0, 90.0, 1.0, float(np.rad2deg(start.yaw)))
            for s in (self.x, self.y, self.yaw):
                s.on_update(lambda _: self._put_placement())
            self.show_grid = gui.add_checkbox("Show occupancy grid", True)

    def _button(self, gui, label: str, command: object, colour: str | None) -> None:
        button = gui.add_button(label, color=colour)  # type: ignore[arg-type]
        button.on_click(lambda _: self._put(command))

    def _put_placement(self) -> None:
        self._put(MovePerson(float(self.x.value), float(self.y.value), float(np.deg2rad(self.yaw.value))))

    def set_status(self, markdown: str) -> None:
        self._status.content = markdown

    def set_events(self, markdown: str) -> None:
        self._events.content = markdown

    def set_constraints(self, markdown: str) -> None:
        self._constraints.content = markdown

    def set_prompt(self, image: np.ndarray) -> None:
        """Show the screen image (H, W, 3) RGB, scaled to the panel's width."""
        step = max(1, image.shape[1] // PROMPT_PREVIEW_WIDTH)
        self._prompt.image = np.ascontiguousarray(image[::step, ::step])
