"""Min-jerk timelines and the tracker-noise stream."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.simuser.motion import Timeline, min_jerk
from app.simuser.noise import NoiseStream, joint_noise_sd


def test_min_jerk_starts_and_ends_at_rest():
    tau = np.linspace(0, 1, 1001)
    s = min_jerk(tau)
    assert s[0] == 0 and s[-1] == 1 and np.all(np.diff(s) >= 0)
    v = np.gradient(s, tau)
    assert v[0] == pytest.approx(0, abs=1e-2) and v[-1] == pytest.approx(0, abs=1e-2)
    assert v.max() == pytest.approx(1.875, abs=1e-3)  # peak speed = 1.875 x mean


def test_a_new_segment_continues_from_where_the_timeline_is():
    tl = Timeline(np.zeros(2))
    tl.add(1.0, 2.0, np.array([1.0, 0.0]))
    assert tl.at(0.5).tolist() == [0.0, 0.0] and tl.at(5.0).tolist() == [1.0, 0.0]
    assert tl.moving(2.0) and not tl.moving(3.5)
    mid = tl.at(2.0)
    tl.add(2.0, 1.0, np.array([0.0, 1.0]))  # interrupted half way
    assert tl.at(2.0) == pytest.approx(mid)
    assert tl.at(4.0).tolist() == [0.0, 1.0]
    assert not tl.static_between(1.5, 2.5) and tl.static_between(3.1, 9.0)
    tl.prune(3.5)
    assert tl.at(3.5).tolist() == [0.0, 1.0]


def test_noise_has_its_documented_size_and_is_the_same_however_it_is_sliced():
    sd = joint_noise_sd(0.006, 0.008, 0.015)

    def draw(chunks):
        ns = NoiseStream(np.random.default_rng(4), sd, 0.0)
        out, k = [], 0
        for c in chunks:
            out.append(ns.frames(k, c).copy())
            ns.release(k)
            k += c
        return np.concatenate(out)

    a = draw([1] * 300)
    assert np.array_equal(a, draw([300])) and np.array_equal(a, draw([7, 250, 43]))
    long = draw([30000])
    assert long[:, 2].std(axis=0) == pytest.approx([0.006] * 3, rel=0.2)  # torso
    assert long[:, 5].std(axis=0) == pytest.approx([0.015] * 3, rel=0.2)  # left hand
    with pytest.raises(InvalidInputError, match="released"):
        ns = NoiseStream(np.random.default_rng(4), sd, 0.0)
        ns.frames(0, 300)
        ns.release(300)
        ns.frames(10, 1)
