"""Draws the live runner's snapshots: the scene (robot, tracked person, grid, goals, path,
constraints, Baxter's screen) and the panel's texts. Only what changed is sent."""

from __future__ import annotations

import numpy as np

from app.ui.live_text import constraints_markdown, events_markdown, status_markdown
from app.ui.live_world import LiveState
from app.ui.scene import SceneView

_UNSET = object()
GRID_COLOUR = (255, 150, 70)
GRID_POINT_SCALE = 0.18  # small points: the tracked person stays visible inside the grid
PERSON_REDRAW_M = 0.015  # [m] a joint moved this far since the person was drawn: draw again


def _same_pose(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """Tracker noise and sway are not worth a new mesh; a move is."""
    if a is None or b is None:
        return a is b
    return bool(np.max(np.abs(a - b)) < PERSON_REDRAW_M)


class LiveView:
    """Turns :class:`LiveState` snapshots into viser updates (call :meth:`draw` from one thread)."""

    def __init__(self, server, scene: SceneView, panel=None) -> None:
        self.server, self.scene, self.panel = server, scene, panel
        self._shown: dict[str, object] = {}

    def _changed(self, key: str, value: object, same=None) -> bool:
        old = self._shown.get(key, _UNSET)
        if old is not _UNSET and (old is value if same is None else same(old, value)):
            return False
        self._shown[key] = value
        return True

    def draw(self, s: LiveState) -> None:
        with self.server.atomic():
            self._draw_scene(s)
        if self.panel is not None:
            self._draw_panel(s)

    def _draw_scene(self, s: LiveState) -> None:
        sc = self.scene
        if s.q:
            sc.set_robot(s.q)
        if self._changed("person", s.joints, _same_pose):
            sc.set_person(s.joints)  # a new mesh: costly in the browser, so only for real moves
        if self.panel is not None:
            sc.grid_visible = bool(self.panel.show_grid.value)
        if self._changed("grid", s.grid):
            sc.set_grid(s.grid, GRID_COLOUR, GRID_POINT_SCALE)  # type: ignore[arg-type]
        if self._changed("goals", s.goals):
            sc.set_goals(s.goals)
        if self._changed("path", s.path):
            sc.set_path(s.path)
        texts = tuple(c.text for c in s.constraints)
        anchors_at = None if s.joints is None else np.round(s.joints[0], 1).tobytes()
        if self._changed("constraints", (texts, anchors_at), lambda a, b: a == b):
            sc.set_constraints(s.constraints)
        self._image = sc.set_screen(s.screen)

    def _draw_panel(self, s: LiveState) -> None:
        p = self.panel
        if self._changed("profile", s.profile, lambda a, b: a == b) and s.profile:
            p.profile.value = s.profile  # the dropdown names the user of the episode shown
        if self._changed("status", status_markdown(s), lambda a, b: a == b):
            p.set_status(self._shown["status"])
        if self._changed("events", events_markdown(s.events), lambda a, b: a == b):
            p.set_events(self._shown["events"])
        if self._changed("constraint_text", constraints_markdown(s.constraints), lambda a, b: a == b):
            p.set_constraints(self._shown["constraint_text"])
        if self._changed("screen", s.screen, lambda a, b: a == b):
            p.set_prompt(self._image)
