"""``python -m app simulate tasks``: every dressing task for every person.

Each template under ``models/tasks`` is run for each profile under
``models/users`` (or the one given with ``--user``), ``--trials`` episodes a
pair, each from the profile's own start placement jittered by a few
centimetres and degrees, with no learned constraints (a person the robot has
not met yet). Per pair: trials, success rate, requests, simulated time, a
count per outcome and the safety audit of ``simulate table1``.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

import numpy as np

from app.engine.variants import Variants
from app.errors import InvalidInputError
from app.experiments import protocols as pr
from app.experiments.options import resolve, selected_tasks
from app.experiments.trial import TrialResult, TrialSpec
from app.feasible.placements import BodySize
from app.learning.selection import Policy
from app.session.recorder import Recorder
from app.session.world import World
from app.simuser.profile import UserProfile, available_profiles, load_profile
from app.storage.db import create_engine_for, init_db
from app.tasks.loader import list_templates

DEFAULT_TRIALS = 3


def task_specs(
    templates: Sequence[str],
    profiles: Sequence[UserProfile],
    trials: int,
    seed: int,
    policy: Policy,
    variants: Variants | None = None,
) -> list[TrialSpec]:
    """``trials`` specs per (template, profile), seeds drawn from ``seed`` in that order."""
    rng = np.random.default_rng(seed)
    variants = variants or Variants()
    specs = []
    for template in templates:
        for profile in profiles:
            for _ in range(trials):
                s = int(rng.integers(2**31))
                start = pr.jitter(profile.start, np.random.default_rng(s), 0.05)
                specs.append(TrialSpec(profile.name, profile, start, s, policy, template, variants=variants))
    return specs


def pair_summary(results: list[TrialResult]) -> dict[str, Any]:
    """Summary of one pair's trials: the table1 figures and its safety audit."""
    out = pr.summarize(results)
    out.update(pr.safety(results))
    if np.isnan(out["time_mean_s"]):
        out["time_mean_s"] = None  # no success: no time (JSON has no NaN)
    return out


def main(args: argparse.Namespace) -> int:
    trials = args.trials if args.trials is not None else DEFAULT_TRIALS
    if trials < 1:
        raise InvalidInputError(f"--trials must be at least 1; got {trials}")
    choices = resolve(args)  # --policy, --as-paper, --failure-handling, ... as for table1
    if choices.taught:
        raise InvalidInputError("--taught is for 'simulate learning' (section 4.2); tasks starts untaught")
    templates = selected_tasks(args.task, list_templates())  # before the profiles: cheap errors first
    variants = Variants(**choices.variant_fields)
    profiles = [load_profile(args.user)] if args.user else [load_profile(n) for n in available_profiles()]
    engine = create_engine_for("sqlite://" if args.db in (None, "memory") else args.db)
    init_db(engine)
    store = Recorder(engine, strict=True)
    wall0 = time.perf_counter()
    from app.experiments.cli import COARSE

    world = World(COARSE if getattr(args, "coarse", False) else None, show_progress=True)
    for template in templates:
        for p in profiles:
            world.feasible_sets(template, BodySize.binned(p.height_m, p.seated))
    specs = task_specs(templates, profiles, trials, args.seed, choices.policy, variants)
    users: dict[str, int] = {}

    def save(r: TrialResult, template: str) -> None:
        if r.user not in users:
            profile = next(p for p in profiles if p.name == r.user)
            users[r.user] = pr.stored_user(store, profile, f"sim-tasks-{r.user}")
        store.save(users[r.user], r, choices.policy, template, learn=False)

    results: list[tuple[str, TrialResult]] = []
    for spec in specs:
        r = pr.run_specs(world, [spec])[0]
        save(r, spec.template)
        results.append((spec.template, r))
    pairs = []
    for template in templates:
        for p in profiles:
            rs = [r for t, r in results if t == template and r.user == p.name]
            pairs.append({"task": template, "user": p.name, **pair_summary(rs)})
    out = {
        "protocol": "tasks",
        "pairs": pairs,
        "safety": pr.safety([r for _, r in results]),
        "policy": choices.policy,
        "variants": asdict(variants),
        "preset": choices.preset,
        "wall_s": round(time.perf_counter() - wall0, 2),
    }
    print(json.dumps(out) if args.json else tasks_table(out))
    return 0


def _m(v: float | None) -> str:
    return "-" if v is None else f"{v * 100:.1f} cm"


def tasks_table(out: dict[str, Any]) -> str:
    head = (
        f"{'task':<14} {'user':<22} {'trials':>6} {'success':>8} {'requests':>9} {'time (sim s)':>12}"
        "  outcomes"
    )
    lines = ["Every task for every person (simulated user, unlearned)", head, "-" * len(head)]
    for p in out["pairs"]:
        t = "-" if p["time_mean_s"] is None else f"{p['time_mean_s']:.1f}"
        outcomes = ", ".join(f"{k} {v}" for k, v in p["outcomes"].items())
        lines.append(
            f"{p['task']:<14} {p['user']:<22} {p['trials']:>6} {p['success_rate']:>8.0%} "
            f"{p['requests_mean']:>9.2f} {t:>12}  {outcomes}"
        )
    s = out["safety"]
    lines += [
        "",
        f"safety over {s['episodes']} episodes: arm moved while the user moved: "
        f"{s['arm_moved_while_user_moving']}, collisions: {s['collisions']}, "
        f"coincident starts: {s['coincident_starts']}; safety monitor: least clearance "
        f"{_m(s['min_clearance_m'])}, slowed {s['slowed_s']:.1f} s, protective stops {s['protective_stops']}",
        f"policy: {out['policy']}; wall time {out['wall_s']:.1f} s",
    ]
    return "\n".join(lines)
