"""Named protocol presets: one flag for a bundle of choices (``simulate table1 --as-paper``).

``as-paper`` runs the paper as written, as far as the paper says how:

- the paper's pose selection: uniform among the placements of P that satisfy
  the active constraints (``policy = "paper"``, section 3.4);
- its failure handling: a stop short infers a constraint, selects a new pose
  and tries again (``failure_handling = "reselect"``, end of section 3.4);
- its inference rule: a constraint for every body part of the request
  (``inference_rule = "every-part"``, section 3.5);
- a request the person did not answer at all is a stop short where they
  stand, as the paper's "stopped, and is not in the expected position"
  (``no_answer = "infer"``, section 3.5; app/engine/no_answer.py);
- the robot waits for its plan: a modelled 1 s per plan attempt
  (:data:`app.engine.variants.MODELLED_PLAN_S`; the paper's own robot planned
  in real time, ours answers in milliseconds);
- ``simulate table1``: cases C and D as the paper defines them, "the robot
  initially selects a user-infeasible pose" (``first_pose =
  "user-infeasible"``: app/experiments/case_definition.py);
- ``simulate learning``: the robot is first taught a perfect model of each
  person, then runs the trials (section 4.2). ``table1`` always starts
  untaught, as the paper's Table 1.

Any option given explicitly beside the preset wins over it (to ablate one
choice at a time: ``--as-paper --failure-handling replan``).
"""

from __future__ import annotations

from dataclasses import dataclass

from app.engine.variants import MODELLED_PLAN_S, Variants


@dataclass(frozen=True)
class Preset:
    name: str
    policy: str
    variants: Variants
    taught: bool
    """For ``simulate learning`` only."""
    first_pose: str = "any"
    """For ``simulate table1`` only (cases C and D)."""


AS_PAPER = Preset(
    "as-paper",
    policy="paper",
    variants=Variants(
        failure_handling="reselect",
        inference_rule="every-part",
        no_answer="infer",
        plan_time="modelled",
        modelled_plan_s=MODELLED_PLAN_S,
    ),
    taught=True,
    first_pose="user-infeasible",
)
OURS = Preset("ours", policy="fewest-requests", variants=Variants(), taught=False)
"""Today's defaults, for comparison."""
