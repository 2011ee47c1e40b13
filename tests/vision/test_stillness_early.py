"""The noise floor usable from the first second, and the matched test's filter (app.vision.stillness)."""

from __future__ import annotations

import numpy as np
import pytest

from app.bench.stillness import _frames, noisy_profile
from app.simuser.profile import load_profile
from app.vision.camera import load_camera
from app.vision.pipeline import VisionPipeline, VisionSettings
from app.vision.stillness import HEAD_LEAN, StillnessSettings, matched_filter

CAMERA = load_camera()
SETTLE_S = 1.0  # the engine's settle time (EpisodeSettings.settle_s): stopped this long, then the arm starts


def ready_at(profile, seed: int, duration_s: float = 6.0) -> tuple[float | None, VisionPipeline]:
    """When a fresh pipeline first lets the engine start the arm: stopped for SETTLE_S and the pre-motion
    test (0.4 s, the default 25 mm tolerance) passing."""
    vp = VisionPipeline(CAMERA)
    since = None
    for f in _frames(profile, seed, duration_s, None):
        vp.process(f)
        since = (since if since is not None else f["t"]) if vp.is_stopped() else None
        if since is not None and f["t"] - since >= SETTLE_S and vp.pre_motion(0.4, 0.025).still:
            return f["t"], vp
    return None, vp


@pytest.mark.parametrize("posture", ["tall_wheelchair", "tall"])
def test_the_first_episode_behind_a_12_mm_tracker_may_start_within_3_s_of_a_still_person(posture):
    profile = noisy_profile(load_profile(posture), 0.012)
    ready = []
    for seed in range(6):
        t, vp = ready_at(profile, seed)
        assert t is not None and t <= 3.0, (seed, t)  # the floor itself takes 8 s to measure
        assert not vp.stillness.measured  # the prior, scaled by the measured frame-to-frame jitter
        assert vp.noise_m * 1000 == pytest.approx(12, rel=0.3)  # the operator's message has the noise
        ready.append(t)
    assert np.median(ready) <= 2.3  # stopped ~0.7-1.7 s in, then the engine's 1 s settle time


def test_without_the_jitter_scaling_the_first_episode_waits_for_the_floor():
    profile = noisy_profile(load_profile("tall_wheelchair"), 0.012)
    late = StillnessSettings(early_s=1e9)  # the prior until the floor is measured (the last session's)
    waits = []
    for seed in range(4):
        vp = VisionPipeline(CAMERA, VisionSettings(stillness=late))
        moving_after_2s = 0
        for f in _frames(profile, seed, 6.0, None):
            vp.process(f)
            moving_after_2s += f["t"] > 2.0 and not (vp.is_stopped() and vp.pre_motion(0.4, 0.025).still)
        waits.append(moving_after_2s)
    assert np.mean(waits) > 30  # frames judged not still between 2 and 6 s: the wait the scaling removes


def test_the_jitter_scaling_keeps_the_shipped_trackers_thresholds():
    t, vp = ready_at(noisy_profile(load_profile("tall_wheelchair"), 0.006), seed=1)
    assert t is not None and t <= 2.0
    assert vp.stillness.epsilon_m == pytest.approx([0.04] * 4)  # the paper's epsilon, as before
    assert vp.noise_m * 1000 == pytest.approx(6.5, rel=0.3)


def test_the_matched_filter_cancels_the_settled_position_and_reads_the_move_in_metres():
    h = matched_filter(HEAD_LEAN, StillnessSettings().match_history_s, 30.0)
    assert len(h) == 42  # 1 s of settled history + the 0.4 s budget
    assert abs(h.sum()) < 1e-9  # a constant offset (where the person sits) gives 0
    k = np.arange(len(h))
    u = np.clip((k - 30) / 9, 0, 1)
    assert h @ (u**3 * (10 - 15 * u + 6 * u * u)) == pytest.approx(1.0)  # the tuned move: its size
    # AR(1) noise of 0.4 s: its output sd is below what a plain 0.4 s change has (sqrt(2 (1 - e^-1)) sd)
    a = np.exp(-1 / 12)
    cov = a ** np.abs(k[:, None] - k[None, :])
    assert np.sqrt(h @ cov @ h) < 0.85 * np.sqrt(2 * (1 - a**12))
