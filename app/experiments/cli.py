"""``python -m app simulate table1|learning``: the paper's experiments in simulation."""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Iterable
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from app import jsonout
from app.engine.variants import Variants
from app.errors import InvalidInputError
from app.experiments import protocols as pr
from app.experiments.options import resolve
from app.experiments.report import learning_table, plot_learning, table1_table
from app.experiments.trial import TrialResult, TrialSpec
from app.feasible.placements import BodySize, FeasibleSetParams
from app.learning.constraints import ConstraintModel
from app.session.recorder import Recorder
from app.session.world import World
from app.simuser.profile import UserProfile, load_profile
from app.storage.db import create_engine_for, init_db

COARSE = FeasibleSetParams(
    x_range=(0.4, 1.4), y_range=(-0.6, 0.6), yaw_range_deg=(-30, 30), n_x=11, n_y=13, n_yaw=5
)


class _Bar(Protocol):
    """What the runs use of tqdm's progress bar."""

    def update(self, n: int = 1) -> object: ...

    def close(self) -> None: ...


def _progress(total: int, desc: str) -> _Bar:
    from app.progress import progress_bar

    bar: _Bar = progress_bar(
        total=total, desc=desc, unit="episode", file=sys.stderr, leave=False, disable=not sys.stderr.isatty()
    )
    return bar


def main(args: argparse.Namespace) -> int:
    if args.protocol == "tasks":
        from app.experiments.tasks import main as tasks_main

        return tasks_main(args)
    if getattr(args, "task", None):
        raise InvalidInputError(
            f"--task chooses the templates of 'simulate tasks'; {args.protocol} runs the paper's hat task"
        )
    trials = args.trials if args.trials is not None else (40 if args.protocol == "table1" else 5)
    if trials < 1:
        raise InvalidInputError(f"--trials must be at least 1; got {trials}")
    if args.workers < 1:
        raise InvalidInputError(f"--workers must be at least 1; got {args.workers}")
    if args.plot is not None:
        _check_plot(args.plot, args.protocol)
    choices = resolve(args)
    settings = pr.ProtocolSettings(
        trials=trials,
        learning_trials=trials,
        seed=args.seed,
        policy=choices.policy,
        variants=Variants(**choices.variant_fields),
        taught=choices.taught,
        first_pose=choices.first_pose,
    )
    if settings.taught and args.protocol != "learning":
        raise InvalidInputError("--taught is for 'simulate learning' (section 4.2); table1 starts untaught")
    user = load_profile(args.user) if args.user else None
    engine = create_engine_for("sqlite://" if args.db in (None, "memory") else args.db)
    init_db(engine)
    store = Recorder(engine, strict=True)
    wall0 = time.perf_counter()
    world = World(COARSE if getattr(args, "coarse", False) else None, show_progress=True)
    if args.protocol == "table1":
        out = _table1(world, settings, user, store, args.workers)
    else:
        out = _learning(world, settings, user, store, args.plot)
    out["wall_s"] = round(time.perf_counter() - wall0, 2)
    out["policy"] = settings.policy
    out["variants"] = asdict(settings.variants)
    out["preset"] = choices.preset
    if args.protocol == "table1":
        out["first_pose"] = settings.first_pose
    if args.protocol == "learning":
        out["taught"] = settings.taught
    if args.json:
        print(jsonout.dumps(out))
    else:
        print(table1_table(out) if args.protocol == "table1" else learning_table(out))
    return 0


def _check_plot(plot: str, protocol: str) -> None:
    """Before the run, not after it: --plot applies to learning and needs a folder it can write."""
    if protocol != "learning":
        raise InvalidInputError(
            f"--plot draws the learning curve: use it with 'simulate learning', not {protocol}"
        )
    path = Path(plot)
    if path.suffix.lower() != ".png":
        raise InvalidInputError(
            f"--plot {plot!r}: the curve is written as PNG (valid: a path ending in .png)"
        )
    folder = path.parent
    if not folder.is_dir():
        raise InvalidInputError(f"--plot {plot!r}: folder {str(folder)!r} does not exist (create it first)")
    if not os.access(folder, os.W_OK) or path.is_dir():
        raise InvalidInputError(
            f"--plot {plot!r}: cannot write there (valid: a writable file path ending in .png)"
        )


def _prepare_sets(world: World, profiles: Iterable[UserProfile], template: str) -> None:
    for p in profiles:
        world.feasible_sets(template, BodySize.binned(p.height_m, p.seated))


def _table1(
    world: World, s: pr.ProtocolSettings, user: UserProfile | None, store: Recorder, workers: int
) -> dict[str, Any]:
    specs = pr.table1_specs(world, s, user)
    # the users first: a name stored for another body stops the run before any trial
    users = {sp.profile.name: pr.stored_user(store, sp.profile, f"sim-{sp.profile.name}") for sp in specs}
    _prepare_sets(world, {sp.profile.name: sp.profile for sp in specs}.values(), s.template)
    bar = _progress(len(specs), "table1")

    def save(r: TrialResult) -> None:
        store.save(users[r.user], r, s.policy, s.template, learn=False)
        bar.update(1)

    results = pr.run_specs(world, specs, workers=workers, on_result=save)
    bar.close()
    cases = {
        c: pr.summarize([r for r in results if r.case == c]) for c in dict.fromkeys(sp.case for sp in specs)
    }
    return {"protocol": "table1", "cases": cases, "safety": pr.safety(results), "paper": pr.PAPER_TABLE1}


def _learning(
    world: World, s: pr.ProtocolSettings, user: UserProfile | None, store: Recorder, plot: str | None
) -> dict[str, Any]:
    profiles = [user] if user is not None else [load_profile(n) for n in pr.LEARNING_PROFILES]
    # the users first: a name stored for another body stops the run before any trial
    kind = "taught" if s.taught else "learning"
    uids = {p.name: pr.stored_user(store, p, f"sim-{kind}-{p.name}") for p in profiles}
    _prepare_sets(world, profiles, s.template)
    rng = np.random.default_rng(s.seed)
    curves: dict[str, list[int]] = {}
    learned_results: list[TrialResult] = []
    all_results: list[TrialResult] = []
    learned_after: dict[str, int | None] = {}
    status: dict[str, str] = {}
    for profile in profiles:
        uid = uids[profile.name]
        curve: list[int] = []
        learned_after[profile.name] = None
        status[profile.name] = "not learned"
        n_learn, quiet = 0, 0
        if s.taught:  # section 4.2: first taught a perfect model, then the trials
            store.teach(uid, pr.taught_model(profile))
            learned_after[profile.name], status[profile.name] = 0, "taught a perfect model"
        while True:
            model = store.constraints(uid) or ConstraintModel()
            if learned_after[profile.name] is None:
                if pr.learned(model, profile):
                    learned_after[profile.name], status[profile.name] = n_learn, "limits learned"
                elif quiet >= pr.CONVERGED_AFTER:
                    learned_after[profile.name], status[profile.name] = n_learn, "model converged"
                elif n_learn >= s.max_learning_episodes:
                    learned_after[profile.name] = n_learn  # evaluate what was learned, say so
            phase = "learning" if learned_after[profile.name] is None else "learned"
            seed = int(rng.integers(2**31))
            start = pr.jitter(pr.FAR_START, np.random.default_rng(seed), 0.05)
            r = pr.run_specs(
                world, [TrialSpec(phase, profile, start, seed, s.policy, s.template, model, s.variants)]
            )[0]
            store.save(uid, r, s.policy, s.template, learn=True)
            curve.append(r.requests)
            all_results.append(r)
            if phase == "learned":
                learned_results.append(replace(r, case="learned"))
                if sum(x.user == profile.name for x in learned_results) >= s.learning_trials:
                    break
            else:
                n_learn += 1
                quiet = 0 if r.changes else quiet + 1
        curves[profile.name] = curve
    if plot:
        plot_learning(curves, learned_after, plot)
    return {
        "protocol": "learning",
        "cases": {"learned": pr.summarize(learned_results)},
        "per_user": {
            p.name: pr.summarize([r for r in learned_results if r.user == p.name]) for p in profiles
        },
        "learning_episodes": learned_after,
        "learning_status": status,
        "curves": curves,
        "safety": pr.safety(all_results),
        "paper": {"learned": pr.PAPER_LEARNED},
    }
