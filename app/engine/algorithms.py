"""Algorithms 1 and 2 of the paper, line by line, with the ids the engine's events name ("A1.3").

The text is the paper's (Klee et al. 2015, Algorithms 1 and 2), with "≠" for
its "6=". The console shows it with the line executing highlighted.
"""

from __future__ import annotations

ALGORITHM_1 = (
    "Execution of Personalized Human-Robot Motion Interactions",
    (
        ("A1.1", "procedure execute(template, vision, motion, constraints)"),
        ("A1.2", "while goals ≠ ∅ do"),
        ("A1.3", "goals ← vision.instantiate(template)"),
        ("A1.4", "goals ← manipulation(goals, motion)  // remaining goals"),
        ("A1.5", "if goals ≠ ∅ then"),
        ("A1.6", "newPose ← feasiblePosition(template, vision, constraints, motion)"),
        ("A1.7", "interactions ← planInteractions(vision, constraints, newPose)"),
        ("A1.8", "constraints ← interaction(interactions, vision, constraints)"),
    ),
)
ALGORITHM_2 = (
    "Motion Planning",
    (
        ("A2.1", "procedure manipulation(goals, motion, vision)"),
        ("A2.2", "for Pi ∈ goals do"),
        ("A2.3", "plan ← motion.rrt(Pi)"),
        ("A2.4", "if plan == ('Infeasible') then"),
        ("A2.5", "break"),
        ("A2.6", "while plan.executing() do"),
        ("A2.7", "if vision.feedback() == 'User Moving' then"),
        ("A2.8", "motion.pauseUntilUserStopped(vision)"),
        ("A2.9", "plan.replan(vision)"),
        ("A2.10", "return goals.remaining()"),
    ),
)
INDENT = {  # nesting depth of each line, as the paper prints it
    "A1.1": 0, "A1.2": 1, "A1.3": 2, "A1.4": 2, "A1.5": 2, "A1.6": 3, "A1.7": 3, "A1.8": 3,
    "A2.1": 0, "A2.2": 1, "A2.3": 2, "A2.4": 2, "A2.5": 3, "A2.6": 2, "A2.7": 3, "A2.8": 4,
    "A2.9": 4, "A2.10": 1,
}  # fmt: skip
LINE_IDS = tuple(i for _, lines in (ALGORITHM_1, ALGORITHM_2) for i, _ in lines)
