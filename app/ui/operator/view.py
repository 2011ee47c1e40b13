"""Draws the session's snapshots: the shared scene once for every browser, then each browser's panel.

Only what changed is sent: the robot's joints every draw, the person when a
joint moved more than ``PERSON_REDRAW_M`` (:mod:`app.ui.scene.shown`), the grid, goals, path and
constraints when the snapshot holds new ones.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING, Literal

import numpy as np
import viser

from app.session.runner import SessionState
from app.snapshot import Snapshot
from app.snapshot.state import ARMS
from app.ui.operator.panel import OperatorPanel
from app.ui.scene import SceneView
from app.ui.scene.clearance import ClearanceFigure, nearest_clearance, zone
from app.ui.scene.paths import gripper_path
from app.ui.scene.shown import Shown, same_pose
from app.ui.widgets.algorithms import algorithms_html
from app.ui.widgets.text import (
    constraints_markdown,
    describe_event,
    events_markdown,
    hardware_markdown,
    source_markdown,
    status_markdown,
)

if TYPE_CHECKING:
    from app.engine.safety import ArmClearance
    from app.robot.model import BaxterModel

NOTICE_COLOURS: dict[str, Literal["red", "yellow", "blue"]] = {
    "error": "red",
    "warning": "yellow",
    "info": "blue",
}
LOADING_S = 3.0  # [s] after a browser connects it is still loading Baxter's meshes ...
LOADING_HZ = 2.0  # [1/s] ... and the scene is drawn this often meanwhile (see OperatorView.period)


class OperatorView:
    """Turns :class:`SessionState` values into viser updates (call :meth:`draw` from one thread)."""

    def __init__(self, server: viser.ViserServer, scene: SceneView, baxter: BaxterModel) -> None:
        self.server, self.scene, self.baxter = server, scene, baxter
        self._shown = Shown()
        self._panels: dict[int, tuple[viser.ClientHandle, OperatorPanel]] = {}
        self._notice_seen: dict[int, int] = {}
        self._lock = threading.Lock()
        self._image: np.ndarray | None = None
        self._clearance = ClearanceFigure(server.scene)
        self._arm_spheres: dict[str, ArmClearance] = {}  # made at the first draw
        self._loading_until = 0.0  # time.monotonic() until which a browser that connected loads

    # --- browsers --------------------------------------------------------------------------

    def add_client(self, client: viser.ClientHandle, panel: OperatorPanel, seen: int) -> None:
        self._loading_until = time.monotonic() + LOADING_S
        with self._lock:
            self._panels[client.client_id] = (client, panel)
            self._notice_seen[client.client_id] = seen  # old notices are not shown again

    def remove_client(self, client_id: int) -> None:
        with self._lock:
            self._panels.pop(client_id, None)
            self._notice_seen.pop(client_id, None)

    @property
    def panels(self) -> list[OperatorPanel]:
        with self._lock:
            return [p for _, p in self._panels.values()]

    def period(self, draw_hz: float) -> float:
        """Seconds to the next draw: ``1 / draw_hz``, or ``1 / LOADING_HZ`` while a browser loads.

        A browser without a GPU that opens the console while the scene is drawn 15 times a
        second showed Baxter after 4.3-5.0 s; with nothing drawn meanwhile after 2.4-2.7 s:
        every update sent while its meshes load costs that browser a frame in software GL and
        the app's drawing thread CPU on the same cores. So for ``LOADING_S`` after a browser
        connects the scene and panels are drawn at ``LOADING_HZ`` (every browser then sees the
        live scene at that rate; Stop robot and every command act at once, as always).
        """
        return 1.0 / (LOADING_HZ if time.monotonic() < self._loading_until else draw_hz)

    # --- drawing ---------------------------------------------------------------------------

    def draw(self, state: SessionState) -> None:
        with self.server.atomic():
            self._draw_scene(state)
        with self._lock:
            clients = list(self._panels.values())
        texts = self._panel_texts(state) if clients else {}  # once per draw, not per browser
        for client, panel in clients:
            self._draw_panel(state, client, panel, texts)

    def _draw_scene(self, state: SessionState) -> None:
        sc, s = self.scene, state.snapshot
        if s.q:
            sc.set_robot(s.q)
        if self._shown.changed("person", s.skeleton, same_pose):
            sc.set_person(s.skeleton)  # a new mesh: costly in the browser, so only for real moves
        if self._shown.changed(
            "skeleton", (s.skeleton, s.tracking), lambda a, b: a[1] == b[1] and a[0] is b[0]
        ):
            sc.set_skeleton(s.skeleton, s.tracking)
        ghost = None
        if s.placement is not None and s.skeleton is not None and not s.done:
            ghost = (s.placement, np.round(s.skeleton, 2).tobytes())
        if self._shown.changed("ghost", ghost, lambda a, b: a == b):
            sc.set_ghost(None if ghost is None else s.skeleton, None if ghost is None else ghost[0])
        panels = self.panels
        show_p = bool(panels[0].show_placements.value) if panels else False
        p = s.feasible  # P as the episode's record has it (replay draws the same)
        if self._shown.changed("placements", (id(p), show_p), lambda a, b: a == b):
            sc.set_placements(None if p is None or not show_p else p)
        if panels:
            sc.grid_visible = bool(panels[0].show_grid.value)
        if self._shown.changed("grid", s.grid):
            sc.set_grid(s.grid)
        if self._shown.changed("goals", s.goals):
            sc.set_goals(s.goals)
        if self._shown.changed("path", s.path):
            path = s.path
            sc.set_path(None if path is None else gripper_path(self.baxter, path.arm, path.trajectory))
        active = tuple(s.is_active(c) for c in s.constraints)
        texts = tuple(f"{c.text} {c.confidence():.2f}" for c in s.constraints)
        anchors_at = None if s.skeleton is None else np.round(s.skeleton[0], 1).tobytes()
        if self._shown.changed("constraints", (texts, active, anchors_at), lambda a, b: a == b):
            sc.set_constraints(s.constraints, active=active)
        self._draw_clearance(s)
        self._image = sc.set_screen(s.screen)

    def _draw_clearance(self, s: Snapshot) -> None:
        """The safety monitor's clearance: arm to the nearest point of the tracked person."""
        if s.skeleton is None or not s.q or s.done:
            self._clearance.draw(None)
            return
        from app.engine.safety import ArmClearance

        centres: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for arm, q in s.q.items():
            if arm not in self._arm_spheres:
                self._arm_spheres[arm] = ArmClearance(self.baxter, arm)
            a = self._arm_spheres[arm]
            centres[arm] = (a.centres(q), a.radii)
        c = nearest_clearance(centres, s.skeleton)
        motion = s.motions[ARMS.index(c.arm)] if c is not None and len(s.motions) == len(ARMS) else None
        what = "full speed" if motion is None else zone(motion.scale, motion.moving(s.t))
        self._clearance.draw(c, what)

    @staticmethod
    def _panel_texts(state: SessionState) -> dict[str, str]:
        s = state.snapshot
        last = "" if s.last_event is None else describe_event(s.last_event)
        return {
            "source": source_markdown(state),
            "status": status_markdown(state),
            "hardware": hardware_markdown(state.hardware),
            "algorithms": algorithms_html(s.line, last),
            "events": events_markdown(s.recent),
            "constraints": constraints_markdown(s),
        }

    def _draw_panel(
        self, state: SessionState, client: viser.ClientHandle, panel: OperatorPanel, texts: dict[str, str]
    ) -> None:
        s = state.snapshot
        panel.set_control(state.controller)
        panel.set_users(state.users)
        panel.set_tracker_lost(s.tracking == "lost" and state.running)
        panel.set_source(texts["source"])
        panel.set_status(texts["status"])
        panel.set_hardware(texts["hardware"])
        panel.set_algorithms(texts["algorithms"])
        panel.set_events(texts["events"])
        panel.set_constraints(texts["constraints"])
        if self._image is not None:
            panel.set_prompt(s.screen, self._image)
        seen = self._notice_seen.get(client.client_id, 0)
        for n in state.notices:
            if n.seq > seen:
                client.add_notification(
                    n.level.capitalize(),
                    n.text,
                    auto_close_seconds=12.0,
                    color=NOTICE_COLOURS.get(n.level, "gray"),
                )
                self._notice_seen[client.client_id] = n.seq
