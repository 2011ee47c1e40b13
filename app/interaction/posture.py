"""The posture a task wants of the person: the heights its arms must be lifted (or lowered) to.

A template may say how a seated (or standing) person holds an arm while the
task is done (``Template.postures``: a seated person lifts the arm off the
armrest for a sleeve). The feasible set P is computed on that posture, so
its part values hold the arm parts' wanted heights; the engine compares
them with the tracked arm and asks for the difference with the paper's
``up(x)`` / ``down(x)`` on that arm (``plan_interactions``' ``z_targets``).
"""

from __future__ import annotations

from app.body.parts import BodyState
from app.feasible.placements import FeasibleSet
from app.tasks.template import Template


def posture_targets(
    template: Template, P: FeasibleSet, body: BodyState, seated: bool, skip_m: float = 0.05
) -> dict[str, float]:
    """Arm part -> wanted height [m], for the arms the task wants more than ``skip_m`` higher or lower."""
    out: dict[str, float] = {}
    for part in template.posture(seated):
        z = float(P.values(part, "z")[0])  # a placement moves the body on the floor: z is the same everywhere
        if abs(z - body.value(part, "z")) > skip_m:
            out[part] = z
    return out
