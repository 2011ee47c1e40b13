"""The therapist's 3D view of one user, in one browser (``client.scene``): the body at a
neutral placement with a plane per limit, the selected plane draggable with a transform
handle along its axis.

The stand sits beside the live scene (``STAND_ORIGIN``) so that it does not cover the
robot and the live person that every browser shares; inside it, coordinates are the
world's (Baxter at the origin, marked by its pedestal), so a plane at x = 0.9 is 90 cm in
front of Baxter as in the live scene.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import viser

from app.body.capsules import capsule_body
from app.body.person import PersonModel, Placement
from app.learning.constraints import Constraint
from app.skeleton import SkeletonFrame
from app.ui.scene import shapes
from app.vision.body_parts import body_state
from app.workspace.limits import to_display, unit_of
from app.workspace.service import ConstraintView

STAND_ORIGIN = (0.0, 4.0, 0.0)  # [m] in world: beside the live scene
NEUTRAL = Placement(1.0, 0.0, 0.0)  # [m, m, rad] the user 1 m in front of Baxter, facing it
BODY_COLOUR = (150, 170, 200)
PLANE_COLOUR = (230, 120, 40)
SELECTED_COLOUR = (220, 30, 30)
LOCKED_COLOUR = (150, 40, 160)
AXIS_INDEX = {"x": 0, "y": 1, "z": 2}


class Stand:
    def __init__(
        self, scene: viser.SceneApi, on_drag: Callable[[str, float], None], root: str = "/therapist"
    ) -> None:
        self.scene, self.on_drag, self.root = scene, on_drag, root
        self._anchors: dict[str, np.ndarray] = {}
        self._views: list[ConstraintView] = []
        self._selected: str | None = None
        self._handle: viser.TransformControlsHandle | None = None
        self._planes: dict[str, viser.BoxHandle | viser.LineSegmentsHandle] = {}
        self._labels: dict[str, viser.LabelHandle] = {}
        scene.add_frame(root, show_axes=False, position=STAND_ORIGIN)
        scene.add_box(f"{root}/baxter", (60, 60, 60), (0.5, 0.5, 0.92), position=(0.0, 0.0, 0.46))
        scene.add_label(f"{root}/baxter/label", "Baxter (x = 0)", position=(0.0, 0.0, 0.6))
        scene.add_grid(f"{root}/floor", width=4.0, height=4.0, position=(1.0, 0.0, 0.0))

    @property
    def look_at(self) -> np.ndarray:
        return np.asarray(np.asarray(STAND_ORIGIN) + np.array([0.9, 0.0, 0.9]))

    @property
    def camera(self) -> np.ndarray:
        return np.asarray(np.asarray(STAND_ORIGIN) + np.array([2.9, -2.4, 2.0]))

    def set_body(self, height_m: float | None, seated: bool) -> None:
        joints = PersonModel(height_m or 1.7, seated).skeleton(NEUTRAL)
        body = capsule_body(joints, margin=0.0)
        v, f = shapes.capsules_mesh(body.p0, body.p1, body.radius)
        self.scene.add_mesh_simple(f"{self.root}/body", v, f, color=BODY_COLOUR, flat_shading=False)
        parts = body_state(SkeletonFrame(0.0, joints, "world")).parts
        self._anchors = {name: np.asarray(p.position) for name, p in parts.items()}

    def set_limits(self, views: Sequence[ConstraintView], selected_uid: str | None) -> None:
        self.scene.remove_by_name(f"{self.root}/limits")
        self.scene.add_frame(f"{self.root}/limits", show_axes=False)
        self._planes.clear()
        self._labels.clear()
        self._views = list(views)
        for v in self._views:
            self._draw(v.constraint.uid, v.constraint, v.constraint.bound)
        self.select(selected_uid)

    def _draw(self, uid: str, c: Constraint, bound: float) -> None:
        shape = shapes.constraint_shape((c.part, c.axis, c.op, bound), self._anchors.get(c.part, np.zeros(3)))
        node = f"{self.root}/limits/{uid}"
        colour = SELECTED_COLOUR if uid == self._selected else LOCKED_COLOUR if c.locked else PLANE_COLOUR
        text = f"{c.part}.{c.axis} {c.op} {to_display(c.axis, bound):.1f} {unit_of(c.axis)}"
        if shape.ray_end is None:
            self._planes[uid] = self.scene.add_box(
                node, colour, shape.dimensions, opacity=0.3, side="double", position=shape.centre
            )
            at = shape.centre + np.array([0.0, 0.0, shape.dimensions[2] / 2 + 0.06])
        else:
            seg = np.stack([shape.centre, shape.ray_end])[None].astype(np.float32)
            self._planes[uid] = self.scene.add_line_segments(node, seg, colour, thickness=0.02)
            at = shape.ray_end
        self._labels[uid] = self.scene.add_label(f"{node}_label", text, position=at)

    def preview(self, uid: str, bound: float) -> None:
        """Move one plane (and its number) to ``bound`` [m] or [rad] without storing anything."""
        v = next((v for v in self._views if v.constraint.uid == uid), None)
        if v is not None:
            self._draw(uid, v.constraint, bound)

    def select(self, uid: str | None) -> None:
        """Highlight ``uid``'s plane and give it a handle along its axis (none for yaw)."""
        previous, self._selected = self._selected, uid
        for v in self._views:
            if v.constraint.uid in (previous, uid):
                self._draw(v.constraint.uid, v.constraint, v.constraint.bound)
        if self._handle is not None:
            self._handle.remove()
            self._handle = None
        chosen = next((v for v in self._views if v.constraint.uid == uid), None)
        if chosen is None or chosen.constraint.axis == "yaw":
            return
        c = chosen.constraint
        i = AXIS_INDEX[c.axis]
        shape = shapes.constraint_shape(c, self._anchors.get(c.part, np.zeros(3)))
        axes = (i == 0, i == 1, i == 2)  # only along the limit's axis
        self._handle = h = self.scene.add_transform_controls(
            f"{self.root}/handle",
            scale=0.6,
            active_axes=axes,
            disable_rotations=True,
            disable_sliders=True,
            position=shape.centre,
        )

        def moved(_: viser.TransformControlsEvent) -> None:
            bound = float(h.position[i])
            self.preview(c.uid, bound)
            self.on_drag(c.uid, bound)

        h.on_update(moved)
