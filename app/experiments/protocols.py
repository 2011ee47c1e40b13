"""The paper's experiments (section 4) re-run with the simulated user.

``table1`` (section 4.1): the two people (1.83 m and 1.62 m), four cases:
A starts at a feasible placement; B starts out of reach with no limits; C is
seated in a wheelchair with ``head.x > 0.9``; D adds ``head.y > -0.2``. Every
trial starts with no learned constraints (the robot learns within the
episode, as in the paper's Table 1).

``learning`` (section 4.2): for each person with both limits, episodes are
run with the constraints carried over (stored in the database and loaded
back, as the live app does) until the model is learned, then 5 trials per
person with the learned model. "Learned" means every true limit has a
learned constraint near its bound, or, when the policy never needs to cross
a limit (so never meets it), that the model has not changed for
``CONVERGED_AFTER`` episodes in a row; the report says which.

With ``first_pose = "user-infeasible"`` (the paper's definition of C and D:
"the robot initially selects a user-infeasible pose") a C or D trial whose
first pose the person could reach is stopped there and drawn again
(app/experiments/case_definition.py); A and B have no limits and are as drawn.

Start placements are explicit: A at the robust placement of P nearest a
comfortable spot in front of the right arm; B-D at (1.35, 0, 0), out of
reach straight in front of the robot. Each trial jitters its start by a few
centimetres and degrees with its own seed.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.body.person import Placement
from app.engine.variants import Variants
from app.errors import InfeasibleTaskError, StorageError
from app.experiments.case_definition import run_case
from app.experiments.trial import TrialResult, TrialSpec
from app.feasible.placements import BodySize
from app.learning.constraints import Constraint, ConstraintModel
from app.learning.selection import Policy
from app.session.recorder import Recorder
from app.session.world import World
from app.simuser.profile import UserProfile, load_profile

PAPER_TABLE1 = {
    "A": {"time_mean_s": 11.6, "time_sd_s": 1.8, "requests_mean": 0.0},
    "B": {"time_mean_s": 32.0, "time_sd_s": 12.3, "requests_mean": 2.1},
    "C": {"time_mean_s": 53.0, "time_sd_s": None, "requests_mean": 3.3},
    "D": {"time_mean_s": 78.0, "time_sd_s": None, "requests_mean": 3.5},
}
PAPER_LEARNED = {
    "time_mean_s": 35.35,
    "time_sd_s": None,
    "requests_mean": 2.6,
    "note": "34.2 +- 29.4 s (shorter user), 36.5 +- 8.5 s (taller user), 2.6 interactions",
}
CASE_PROFILES = {
    "A": ("tall", "short"),
    "B": ("tall", "short"),
    "C": ("tall_wheelchair", "short_wheelchair"),
    "D": ("tall_wheelchair_left", "short_wheelchair_left"),
}
LEARNING_PROFILES = ("tall_wheelchair_left", "short_wheelchair_left")
CONVERGED_AFTER = 3  # learning episodes in a row without a constraint change: the model has converged
FAR_START = Placement(1.35, 0.0, 0.0)  # [m, m, rad] out of reach, in front of the robot
COMFORT = (0.65, -0.25, 0.0)  # where case A looks for its feasible start


@dataclass(frozen=True)
class ProtocolSettings:
    trials: int = 40
    seed: int = 0
    policy: Policy = "fewest-requests"
    template: str = "hat"
    learning_trials: int = 5
    max_learning_episodes: int = 12
    variants: Variants = Variants()
    taught: bool = False
    """learning: the robot is first taught a perfect model (section 4.2) instead of learning it."""
    first_pose: str = "any"
    """table1 C and D: "user-infeasible" keeps only trials whose first pose crosses a limit (4.1)."""


def stored_user(store: Recorder, profile: UserProfile, name: str) -> int:
    """The id of the user row ``name`` of a simulated person (found or created) in ``store``."""
    uid = store.user_for_profile(profile, name)
    if uid is None:  # a strict recorder raises on a failed write: only a missing database gets here
        raise StorageError(f"cannot store user {name!r}: the recorder has no database")
    return uid


def jitter(p: Placement, rng: np.random.Generator, d_m: float = 0.03, d_deg: float = 4.0) -> Placement:
    return Placement(
        p.x + rng.uniform(-d_m, d_m),
        p.y + rng.uniform(-d_m, d_m),
        p.yaw + np.radians(rng.uniform(-d_deg, d_deg)),
    )


def feasible_start(world: World, profile: UserProfile, template: str) -> Placement:
    """A robust placement of P near the comfortable spot: case A starts reachable."""
    P = world.feasible_sets(template, BodySize.binned(profile.height_m, profile.seated))
    idx = np.flatnonzero(P.robust) if P.robust.any() else np.flatnonzero(P.feasible)
    if len(idx) == 0:
        raise InfeasibleTaskError(f"{profile.name}: the {template} task has no feasible placement at all")
    d = P.placements[idx] - np.array(COMFORT)
    x, y, yaw = P.placements[idx[int(np.argmin(np.einsum("ij,ij->i", d, d)))]]
    return Placement(float(x), float(y), float(yaw))


def table1_specs(world: World, s: ProtocolSettings, user: UserProfile | None = None) -> list[TrialSpec]:
    """Every trial of Table 1 (or, with ``user``, cases A and B for that profile and its own limits)."""
    rng = np.random.default_rng(s.seed)
    cases: dict[str, Sequence[UserProfile]]
    if user is None:
        cases = {c: [load_profile(n) for n in names] for c, names in CASE_PROFILES.items()}
    else:
        cases = {"A": [user], "B": [user]}
    specs = []
    for case, profiles in cases.items():
        for profile in profiles:
            base = feasible_start(world, profile, s.template) if case == "A" else FAR_START
            for _ in range(s.trials):
                seed = int(rng.integers(2**31))
                start = jitter(base, np.random.default_rng(seed), 0.02 if case == "A" else 0.05)
                specs.append(
                    TrialSpec(
                        case,
                        profile,
                        start,
                        seed,
                        s.policy,
                        s.template,
                        variants=s.variants,
                        first_pose=s.first_pose,
                    )
                )
    return specs


def run_specs(
    world: World,
    specs: Sequence[TrialSpec],
    workers: int = 1,
    on_result: Callable[[TrialResult], None] | None = None,
) -> list[TrialResult]:
    """Run independent trials, in ``workers`` forked processes when more than one.

    Not forked beside other running threads: a fork copies the locks they hold, and a worker
    could wait on one for ever (the trials then run here, with the same results: each is seeded).
    """
    import threading

    results: list[TrialResult] = []
    beside = [t.name for t in threading.enumerate() if t is not threading.current_thread()]
    if workers > 1 and beside:
        print(f"trials run in this process, not in {workers} workers: threads {beside} run", file=sys.stderr)
    if workers <= 1 or len(specs) < 4 or beside:
        for spec in specs:
            results.append(run_case(world, spec))
            if on_result:
                on_result(results[-1])
        return results
    import multiprocessing as mp

    global _WORLD
    _WORLD = world
    pool = mp.get_context("fork").Pool(workers)
    try:
        for r in pool.imap(_run_in_worker, specs, chunksize=2):
            results.append(r)
            if on_result:
                on_result(r)
    except BaseException:
        pool.terminate()
        raise
    else:
        # Every trial answered: the workers end on the pool's own sentinels. Not terminate() (what
        # `with Pool` runs), which SIGTERMs idle workers while holding their task queue's lock and
        # then waits for them: in the CI a worker survived it and the run waited for ever.
        pool.close()
    finally:
        pool.join()
    return results


_WORLD: World | None = None


def _run_in_worker(spec: TrialSpec) -> TrialResult:
    assert _WORLD is not None
    return run_case(_WORLD, spec)


def learned(model: ConstraintModel, profile: UserProfile, tol_m: float = 0.06, tol_rad: float = 0.1) -> bool:
    """Every true limit has a learned constraint on its part, axis and side, close to its bound."""
    for lim in profile.limits:
        tol = tol_rad if lim.axis == "yaw" else tol_m
        if not any(abs(c.bound - lim.bound) <= tol for c in model.find(lim.part, lim.axis, lim.op)):
            return False
    return True


def taught_model(profile: UserProfile) -> ConstraintModel:
    """Section 4.2's "perfect constraint model": each true limit as a constraint at its bound.

    As the paper's: learned constraints with no evidence yet, so at the starting confidence (1).
    """
    return ConstraintModel(
        tuple(
            Constraint(lim.part, lim.axis, lim.op, lim.bound, note="taught: the person's true limit")
            for lim in profile.limits
        )
    )


def summarize(results: Iterable[TrialResult]) -> dict[str, Any]:
    rs = list(results)
    ok = [r for r in rs if r.success]
    times = np.array([r.duration_s for r in ok])
    reqs = np.array([r.requests for r in rs], dtype=float)
    return {
        "trials": len(rs),
        "success_rate": len(ok) / len(rs) if rs else 0.0,
        "time_mean_s": float(np.mean(times)) if ok else None,  # no success: unknown (JSON null)
        "time_sd_s": float(np.std(times, ddof=1)) if len(ok) > 1 else 0.0,
        "requests_mean": float(np.mean(reqs)) if rs else 0.0,
        "requests_sd": float(np.std(reqs, ddof=1)) if len(rs) > 1 else 0.0,
        "outcomes": {o: sum(r.outcome == o for r in rs) for o in sorted({r.outcome for r in rs})},
        "discarded_draws": int(sum(r.discarded_draws for r in rs)),
    }


def safety(results: Iterable[TrialResult]) -> dict[str, Any]:
    rs = list(results)
    clearances = [r.safety["min_clearance_m"] for r in rs if r.safety.get("min_clearance_m") is not None]
    return {
        "arm_moved_while_user_moving": int(sum(r.arm_moved_while_user_moving for r in rs)),
        "collisions": int(sum(r.collisions for r in rs)),
        "coincident_starts": int(sum(r.coincident_starts for r in rs)),
        "episodes": len(rs),
        "min_clearance_m": min(clearances) if clearances else None,
        "slowed_s": round(sum(r.safety.get("slowed_s", 0.0) for r in rs), 2),
        "protective_stops": int(sum(r.safety.get("protective_stops", 0) for r in rs)),
    }
