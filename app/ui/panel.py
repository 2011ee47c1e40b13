"""The reach demo's control panel: buttons, person sliders, status, the screen prompt.

viser runs GUI callbacks on its own threads. They never touch the demo's
state: each one puts a :class:`Command` on a queue that the animation loop
drains (DESIGN section 5).
"""

from __future__ import annotations

import queue
from dataclasses import dataclass

import numpy as np
import viser

from app.body.person import Placement
from app.planning.types import PlanResult

PROMPT_PREVIEW_WIDTH = 512  # [px] width of the screen preview in the panel


@dataclass(frozen=True)
class Command:
    """Something the operator asked for; the loop decides what it means now."""


@dataclass(frozen=True)
class Reach(Command):
    """Reach the task's goals (and keep cycling: reach, home, reach ...)."""


@dataclass(frozen=True)
class GoHome(Command):
    """Return to the home configuration and stay there."""


@dataclass(frozen=True)
class Stop(Command):
    """Halt smoothly on the path and stay."""


@dataclass(frozen=True)
class MovePerson(Command):
    """Put the simulated person at a new placement."""

    x: float
    """[m] in world."""
    y: float
    """[m] in world."""
    yaw: float
    """[rad]; 0 faces the robot."""


@dataclass(frozen=True)
class ShowGrid(Command):
    """Show or hide the occupancy grid."""

    visible: bool


class ControlPanel:
    """The GUI of ``make run``; commands go to ``commands``."""

    def __init__(
        self,
        server: viser.ViserServer,
        commands: queue.Queue,
        placement: tuple[float, float, float],
        task: str = "hat",
    ) -> None:
        self._commands = commands
        self._gui = gui = server.gui
        gui.configure_theme(control_width="large")
        with gui.add_folder("Robot"):
            self._button(f"Reach {task.replace('_', ' ')}", Reach(), "green")
            self._button("Home", GoHome(), None)
            self._button("Stop", Stop(), "red")
        with gui.add_folder("Person"):
            x, y, yaw = placement
            self.x = gui.add_slider("x [m]", 0.3, 1.6, 0.01, float(x))
            self.y = gui.add_slider("y [m]", -0.8, 0.8, 0.01, float(y))
            self.yaw = gui.add_slider("yaw [deg]", -90.0, 90.0, 1.0, float(np.rad2deg(yaw)))
            for s in (self.x, self.y, self.yaw):
                s.on_update(lambda _: self._put_placement())
            grid = gui.add_checkbox("Show occupancy grid", True)
            grid.on_update(lambda _: self._commands.put(ShowGrid(bool(grid.value))))
        with gui.add_folder("Status"):
            self._status = gui.add_markdown("Starting ...")
        with gui.add_folder("Baxter's screen"):
            blank = np.zeros((PROMPT_PREVIEW_WIDTH * 600 // 1024, PROMPT_PREVIEW_WIDTH, 3), np.uint8)
            self._prompt = gui.add_image(blank, format="jpeg")

    def _button(self, label: str, command: Command, colour: str | None) -> None:
        button = self._gui.add_button(label, color=colour)  # type: ignore[arg-type]
        button.on_click(lambda _: self._commands.put(command))

    def _put_placement(self) -> None:
        self._commands.put(
            MovePerson(float(self.x.value), float(self.y.value), float(np.deg2rad(self.yaw.value)))
        )

    def set_status(self, markdown: str) -> None:
        self._status.content = markdown

    def set_prompt(self, image: np.ndarray) -> None:
        """Show the screen image (H, W, 3) RGB, scaled to the panel's width."""
        step = max(1, image.shape[1] // PROMPT_PREVIEW_WIDTH)
        self._prompt.image = np.ascontiguousarray(image[::step, ::step])


def status_markdown(
    phase: str,
    cycling: bool,
    message: str,
    placement: Placement,
    grid_voxels: int,
    last_plan: PlanResult | None,
) -> str:
    """The operator's view of the demo: its phase, the person, the last plan and its timings [ms]."""
    p = placement
    lines = [
        f"**{phase}**{' (cycling)' if cycling else ''}",
        message or "-",
        f"person: x {p.x:.2f} m, y {p.y:.2f} m, yaw {np.rad2deg(p.yaw):.0f} deg",
        f"occupancy grid: {grid_voxels} voxels",
    ]
    r = last_plan
    if r is not None:
        ms = ", ".join(f"{k} {v:.0f}" for k, v in r.timings_ms.items() if v > 0)
        lines.append(f"last plan: **{r.status}** ({r.plan_method}); ms: {ms or '-'}")
        if r.trajectory is not None:
            lines.append(f"trajectory: {r.trajectory.duration:.2f} s, {len(r.path)} waypoints")
    return "  \n".join(lines)
