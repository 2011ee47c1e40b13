"""A real simulated episode (with requests, a learned constraint and an arm motion), stored on demand."""

from __future__ import annotations

from functools import cache

from app.experiments.trial import TrialResult, TrialSpec, run_trial
from app.session.recorder import Recorder
from app.simuser.profile import load_profile
from tests._sim import sim_world


@cache
def learning_trial() -> TrialResult:
    """The wheelchair user with both limits, from out of reach: requests, stops short, learns."""
    from app.experiments.protocols import FAR_START

    profile = load_profile("tall_wheelchair_left")
    return run_trial(sim_world(), TrialSpec("learning", profile, FAR_START, seed=3, policy="paper"))


def store_trial(engine, r: TrialResult | None = None, user: str = "ann", learn: bool = True) -> int:
    """Store the trial as ``simulate`` does (constraint changes too); returns the episode id."""
    r = r or learning_trial()
    store = Recorder(engine, strict=True)
    uid = store.user_for_profile(load_profile("tall_wheelchair_left"), user)
    eid = store.save(uid, r, "paper", "hat", learn=learn)
    assert eid is not None
    return eid
