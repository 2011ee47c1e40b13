"""The ``simulate`` options that choose between the paper's protocol and ours (no heavy imports).

``--failure-handling`` defaults to the paper's (``reselect``) with ``--policy
paper`` and to ours (``replan``) otherwise; an explicit value always wins.
"""

from __future__ import annotations

import argparse

FAILURE_HANDLINGS = ("replan", "reselect")  # app.engine.variants checks them


def add_protocol_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--failure-handling",
        choices=FAILURE_HANDLINGS,
        default=None,
        help="after the user stops short: replan where they stopped (ours) or reselect a new pose "
        "(the paper's, section 3.4); default reselect with --policy paper, else replan",
    )


def variant_fields(args: argparse.Namespace) -> dict:
    """The engine's Variants fields the options ask for (the default by policy where not given)."""
    handling = getattr(args, "failure_handling", None)
    if handling is None:
        handling = "reselect" if args.policy == "paper" else "replan"
    return {"failure_handling": handling}
