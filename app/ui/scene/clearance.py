"""The safety monitor's clearance in the live scene: the arm's least distance to the person.

The rule is the monitor's own (:mod:`app.engine.safety`): spheres covering the
arm at its joint angles (:class:`~app.engine.safety.ArmClearance`), the
person as capsules of the tracked skeleton without a safety margin, and the
least sphere-to-capsule surface distance over both arms. The scene shows it
as a line from the arm to the nearest point of the body, with the distance
and what the monitor does about it (full speed, slowed, stopped: the arm's
speed scale in the snapshot) as a label, coloured alike, large enough to read
from 1-2 m. Pure geometry here (:func:`nearest_clearance`); :class:`ClearanceFigure`
draws it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import viser

from app.body.capsules import capsule_body

ZONE_COLOURS = {"full speed": (40, 200, 90), "slowed": (250, 170, 0), "stopped": (230, 40, 40)}
SLOWED_BELOW = 0.999  # a speed scale below this is slowed (the monitor's FULL_SPEED)


@dataclass(frozen=True)
class Clearance:
    """The least distance from an arm to the person, and where it is."""

    arm: str
    distance_m: float
    """Sphere surface to capsule surface [m] (< 0: overlapping)."""
    arm_point: np.ndarray
    """(3,) [m] the point of the arm's covering sphere nearest the body."""
    body_point: np.ndarray
    """(3,) [m] the point of the body's surface nearest that sphere."""


def nearest_clearance(
    centres: Mapping[str, tuple[np.ndarray, np.ndarray]], joints: np.ndarray
) -> Clearance | None:
    """The least clearance over arms given as arm -> (sphere centres (K, 3), radii (K,)) [m].

    ``joints`` (15, 3) [m] is the tracked skeleton; None when no arm is given.
    """
    body = capsule_body(joints, margin=0.0)
    u = body.p1 - body.p0
    L2 = np.maximum(np.einsum("mi,mi->m", u, u), 1e-12)
    best: Clearance | None = None
    for arm, (c, r) in centres.items():
        d = c[:, None, :] - body.p0[None]  # (K, M, 3)
        t = np.clip(np.einsum("kmi,mi->km", d, u) / L2, 0.0, 1.0)
        axis = body.p0[None] + t[..., None] * u[None]  # nearest point on each capsule's axis
        gap = np.linalg.norm(c[:, None, :] - axis, axis=-1)  # (K, M)
        dist = gap - body.radius[None] - r[:, None]
        k, m = np.unravel_index(int(np.argmin(dist)), dist.shape)
        if best is not None and dist[k, m] >= best.distance_m:
            continue
        towards = axis[k, m] - c[k]
        unit = towards / max(float(np.linalg.norm(towards)), 1e-9)
        best = Clearance(
            arm,
            float(dist[k, m]),
            c[k] + r[k] * unit,
            axis[k, m] - body.radius[m] * unit,
        )
    return best


def zone(scale: float, moving: bool) -> str:
    """What the monitor does with a moving arm at this speed scale ("full speed" when at rest)."""
    if not moving or scale >= SLOWED_BELOW:
        return "full speed"
    return "stopped" if scale <= 0.0 else "slowed"


def label_text(c: Clearance, what: str) -> str:
    return f"clearance {100 * c.distance_m:.0f} cm ({c.arm} arm, {what})"


class ClearanceFigure:
    """The clearance line and label under ``root`` of a viser scene."""

    def __init__(self, scene: viser.SceneApi, root: str = "/clearance") -> None:
        self.scene, self.root = scene, root
        self.shown: str | None = None
        """The label drawn last (None: nothing drawn)."""
        self._label: viser.LabelHandle | None = None

    def draw(self, c: Clearance | None, what: str = "full speed") -> None:
        if c is None:
            self.remove()
            return
        seg = np.stack([c.arm_point, c.body_point])[None].astype(np.float32)
        self.scene.add_line_segments(f"{self.root}/line", seg, ZONE_COLOURS[what], thickness=0.02)
        text = label_text(c, what)
        at = 0.5 * (c.arm_point + c.body_point) + np.array([0.0, 0.0, 0.08])
        if text != self.shown or self._label is None:
            self._label = self.scene.add_label(
                f"{self.root}/label", text, position=at, font_screen_scale=1.6, anchor="bottom-center"
            )
        else:
            self._label.position = at
        self.shown = text

    def remove(self) -> None:
        if self.shown is not None:
            self.scene.remove_by_name(self.root)
        self.shown, self._label = None, None
