"""The ``simulate`` options that choose between the paper's protocol and ours (no heavy imports).

Without a preset: ``--policy`` defaults to ours (``fewest-requests``),
``--failure-handling`` to the paper's (``reselect``) with ``--policy paper``
and to ours (``replan``) otherwise, ``--inference-rule`` to ours
(``shortfall``), ``--no-answer`` to ours (``ask-again``), ``--plan-time`` to
``none``, and learning starts untaught.
With ``--as-paper`` every default is the paper's (app/experiments/presets.py).
An explicit value always wins.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from app.errors import InvalidInputError, UnknownNameError

if TYPE_CHECKING:
    from app.learning.selection import Policy

FAILURE_HANDLINGS = ("replan", "reselect")  # app.engine.variants checks them
INFERENCE_RULES = ("shortfall", "every-part")  # app.learning.constraints checks them
NO_ANSWERS = ("ask-again", "infer")  # app.engine.variants checks them
FIRST_POSES = ("any", "user-infeasible")  # app.experiments.case_definition


def add_protocol_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--task",
        action="append",
        default=None,
        metavar="NAME[,NAME...]",
        help="tasks: only these templates under models/tasks (repeat the option or give a comma "
        "list); default every template",
    )
    p.add_argument(
        "--as-paper",
        action="store_true",
        help="the paper's protocol as written: its policy, failure handling, inference rule, "
        "planning time and (learning) taught model; options given beside it win",
    )
    p.add_argument(
        "--failure-handling",
        choices=FAILURE_HANDLINGS,
        default=None,
        help="after the user stops short: replan where they stopped (ours) or reselect a new pose "
        "(the paper's, section 3.4); default reselect with --policy paper, else replan",
    )
    p.add_argument(
        "--inference-rule",
        choices=INFERENCE_RULES,
        default=None,
        help="a stop short teaches a constraint to the parts that fell short (shortfall, default) "
        "or to every part of the request (every-part, the paper's section 3.5)",
    )
    p.add_argument(
        "--no-answer",
        choices=NO_ANSWERS,
        default=None,
        help="a request the person did not move for at all, nor for its repeat: ask again, "
        "learning nothing (ask-again, default) or learn a limit where they stand (infer, the "
        "paper's stop-short rule, section 3.5)",
    )
    p.add_argument(
        "--plan-time",
        default=None,
        metavar="none|measured|SECONDS",
        help="simulated time the robot waits for each plan: none (default), the planner's "
        "measured time, or a modelled number of seconds per plan attempt",
    )
    p.add_argument(
        "--first-pose",
        choices=FIRST_POSES,
        default=None,
        help="table1 cases C and D: every trial as drawn (any, default) or only trials whose first "
        "pose crosses the person's limit (user-infeasible: the paper's definition, section 4.1)",
    )
    p.add_argument(
        "--taught",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="learning: first teach the robot a perfect model of each person, then run the "
        "trials (section 4.2); default: learn from scratch (taught with --as-paper)",
    )


def selected_tasks(given: list[str] | None, valid: list[str]) -> list[str]:
    """The templates ``--task`` names (each option may be a comma list), in ``valid``'s order,
    or every one of ``valid`` when none is given; an unknown name is an error naming the valid ones."""
    if not given:
        return list(valid)
    names = [n.strip() for g in given for n in g.split(",")]
    for n in names:
        if n not in valid:
            raise UnknownNameError("task", n, valid)
    return [v for v in valid if v in names]


@dataclass(frozen=True)
class Choices:
    """What the options ask for, resolved: the policy, the Variants fields, taught or not."""

    preset: str | None
    policy: Policy
    variant_fields: dict[str, Any]
    taught: bool
    first_pose: str


def plan_time_fields(text: str) -> dict[str, Any]:
    """``--plan-time`` as Variants fields: "none", "measured" or seconds (modelled)."""
    if text in ("none", "measured"):
        return {"plan_time": text}
    try:
        seconds = float(text)
    except ValueError:
        seconds = float("nan")
    if not (0.0 <= seconds < 600.0):
        raise InvalidInputError(
            f"--plan-time must be none, measured or a number of seconds in [0, 600); got {text!r}"
        )
    return {"plan_time": "modelled", "modelled_plan_s": seconds}


def resolve(args: argparse.Namespace) -> Choices:
    """The choices the options ask for: the preset's (or ours) where an option is not given."""
    as_paper = bool(getattr(args, "as_paper", False))
    from app.experiments.presets import AS_PAPER  # the engine's Variants: imported only here
    from app.learning.selection import as_policy

    policy = as_policy(getattr(args, "policy", None) or ("paper" if as_paper else "fewest-requests"))

    fields: dict[str, Any] = {}
    if as_paper:
        fields = {
            "failure_handling": AS_PAPER.variants.failure_handling,
            "inference_rule": AS_PAPER.variants.inference_rule,
            "no_answer": AS_PAPER.variants.no_answer,
            "plan_time": AS_PAPER.variants.plan_time,
            "modelled_plan_s": AS_PAPER.variants.modelled_plan_s,
        }
    handling = getattr(args, "failure_handling", None)
    if handling is not None:
        fields["failure_handling"] = handling
    elif not as_paper:
        fields["failure_handling"] = "reselect" if policy == "paper" else "replan"
    if getattr(args, "inference_rule", None) is not None:
        fields["inference_rule"] = args.inference_rule
    if getattr(args, "no_answer", None) is not None:
        fields["no_answer"] = args.no_answer
    if getattr(args, "plan_time", None) is not None:
        fields.pop("modelled_plan_s", None)
        fields.update(plan_time_fields(args.plan_time))
    taught = getattr(args, "taught", None)
    if taught is None:
        taught = as_paper and getattr(args, "protocol", "") == "learning"
    first_pose = getattr(args, "first_pose", None) or (AS_PAPER.first_pose if as_paper else "any")
    return Choices("as-paper" if as_paper else None, policy, fields, bool(taught), first_pose)


def variant_fields(args: argparse.Namespace) -> dict[str, Any]:
    """The engine's Variants fields the options ask for."""
    return resolve(args).variant_fields
