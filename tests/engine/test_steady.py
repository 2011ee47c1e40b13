"""The goals and the grid from the mean of the frames since the person stopped (app/engine/steady.py)."""

from __future__ import annotations

import numpy as np
import pytest

from app.clock import SimulatedClock
from app.engine.steady import steady_body, steady_frame
from app.errors import InvalidInputError
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.skeleton import SkeletonFrame
from app.vision.camera import load_camera


def still_person(seconds: float = 2.0):
    """A standing person's tracked world frames (with the tracker's noise) and their true joints."""
    clock = SimulatedClock()
    user = SimulatedUser(load_profile("tall"), load_camera(), seed=3, clock=clock)
    clock.advance(seconds)
    frames = user.world_frames_until(clock.now())
    return frames, user.ground_truth().joints_world


def test_the_mean_since_the_stop_is_closer_to_the_person_than_one_frame():
    frames, truth = still_person()
    one = np.abs(frames[-1].joints - truth).max()
    frame, body = steady_frame(frames, since_t=0.0), steady_body(frames, since_t=0.0)[1]
    assert np.abs(frame.joints - truth).max() < 0.6 * one
    assert frame.t == frames[-1].t and frame.frame == "world"
    assert body["torso"].position == pytest.approx(truth[2], abs=0.01)


def test_only_frames_since_the_stop_and_within_the_window_count():
    frames, _ = still_person()
    last = frames[-1]
    moved = [SkeletonFrame(f.t, f.joints + (0.5 if f.t < last.t - 0.3 else 0.0), "world") for f in frames]
    since = last.t - 0.3  # the person stopped 0.3 s ago, half a metre from where they were before
    mean = steady_frame(moved, since)
    assert mean.joints == pytest.approx(np.mean([f.joints for f in moved if f.t >= since - 1e-9], axis=0))
    window = steady_frame(frames, 0.0, window_s=0.2)
    assert window.joints == pytest.approx(
        np.mean([f.joints for f in frames if f.t >= last.t - 0.2 - 1e-9], axis=0)
    )
    assert steady_frame(frames, since_t=last.t + 1.0) is last  # nothing since: the last frame alone


def test_no_frame_or_a_camera_frame_is_refused():
    with pytest.raises(InvalidInputError, match="at least one tracked frame"):
        steady_frame([], 0.0)
    frames, _ = still_person(0.2)
    cam = SkeletonFrame(frames[-1].t, frames[-1].joints, "camera")
    with pytest.raises(InvalidInputError, match="world frames"):
        steady_frame([*frames, cam], 0.0)
