"""``python -m app simulate table1|learning``: the paper's experiments in simulation."""

from __future__ import annotations

import json
import sys
import time
from dataclasses import replace

import numpy as np

from app.errors import InvalidInputError
from app.experiments import protocols as pr
from app.experiments.report import learning_table, plot_learning, table1_table
from app.experiments.store import EpisodeStore
from app.experiments.trial import SimWorld, TrialResult
from app.learning.feasible import BodySize
from app.simuser.profile import load_profile
from app.storage.db import create_engine_for, init_db


def _progress(total: int, desc: str):
    from tqdm import tqdm

    return tqdm(
        total=total, desc=desc, unit="episode", file=sys.stderr, leave=False, disable=not sys.stderr.isatty()
    )


def main(args) -> int:
    trials = args.trials if args.trials is not None else (40 if args.protocol == "table1" else 5)
    if trials < 1:
        raise InvalidInputError(f"--trials must be at least 1; got {trials}")
    settings = pr.ProtocolSettings(trials=trials, seed=args.seed, policy=args.policy)
    user = load_profile(args.user) if args.user else None
    engine = create_engine_for("sqlite://" if args.db in (None, "memory") else args.db)
    init_db(engine)
    store = EpisodeStore(engine)
    wall0 = time.perf_counter()
    world = SimWorld(show_progress=True)
    if args.protocol == "table1":
        out = _table1(world, settings, user, store, args.workers)
    else:
        out = _learning(world, settings, user, store, args.plot)
    out["wall_s"] = round(time.perf_counter() - wall0, 2)
    out["policy"] = settings.policy
    if args.json:
        print(json.dumps(out, indent=None))
    else:
        print(table1_table(out) if args.protocol == "table1" else learning_table(out))
    return 0


def _prepare_sets(world: SimWorld, profiles, template: str) -> None:
    for p in profiles:
        world.feasible_sets(template, BodySize.binned(p.height_m, p.seated))


def _table1(world: SimWorld, s: pr.ProtocolSettings, user, store: EpisodeStore, workers: int) -> dict:
    specs = pr.table1_specs(world, s, user)
    _prepare_sets(world, {sp.profile.name: sp.profile for sp in specs}.values(), s.template)
    bar = _progress(len(specs), "table1")
    users: dict[str, int] = {}

    def save(r: TrialResult) -> None:
        spec_profile = next(sp.profile for sp in specs if sp.profile.name == r.user)
        name = f"sim-{r.user}"
        if name not in users:
            users[name] = store.user(name, spec_profile)
        store.save(users[name], r, s.policy, s.template, learn=False)
        bar.update(1)

    results = pr.run_specs(world, specs, workers=workers, on_result=save)
    bar.close()
    cases = {
        c: pr.summarize([r for r in results if r.case == c]) for c in dict.fromkeys(sp.case for sp in specs)
    }
    return {"protocol": "table1", "cases": cases, "safety": pr.safety(results), "paper": pr.PAPER_TABLE1}


def _learning(world: SimWorld, s: pr.ProtocolSettings, user, store: EpisodeStore, plot: str | None) -> dict:
    profiles = [user] if user is not None else [load_profile(n) for n in pr.LEARNING_PROFILES]
    _prepare_sets(world, profiles, s.template)
    rng = np.random.default_rng(s.seed)
    curves: dict[str, list[int]] = {}
    learned_results: list[TrialResult] = []
    all_results: list[TrialResult] = []
    learned_after: dict[str, int | None] = {}
    for profile in profiles:
        uid = store.user(f"sim-learning-{profile.name}", profile)
        curve: list[int] = []
        learned_after[profile.name] = None
        n_learn = 0
        while True:
            model = store.constraints(uid)
            is_learned = pr.learned(model, profile)
            if is_learned and learned_after[profile.name] is None:
                learned_after[profile.name] = n_learn
            if not is_learned and n_learn >= s.max_learning_episodes:
                break
            phase = "learned" if is_learned else "learning"
            seed = int(rng.integers(2**31))
            spec = pr.TrialSpec(
                phase,
                profile,
                pr.jitter(pr.FAR_START, np.random.default_rng(seed), 0.05),
                seed,
                s.policy,
                s.template,
                model,
            )
            r = pr.run_specs(world, [spec])[0]
            store.save(uid, r, s.policy, s.template, learn=True)
            curve.append(r.requests)
            all_results.append(r)
            if phase == "learned":
                learned_results.append(replace(r, case="learned"))
                if sum(x.user == profile.name for x in learned_results) >= s.learning_trials:
                    break
            else:
                n_learn += 1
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
        "curves": curves,
        "safety": pr.safety(all_results),
        "paper": {"learned": pr.PAPER_LEARNED},
    }
