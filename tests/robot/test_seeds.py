"""The IK seed table: contents, and its on-disk cache."""

from __future__ import annotations

import numpy as np
import pytest

from app.robot import seeds
from app.robot.collision import CollisionChecker
from app.robot.model import default_baxter


def test_table_holds_self_collision_free_configurations_and_their_gripper_poses():
    b = default_baxter()
    arm = b.arm("right")
    table = seeds.build_seed_table(b, arm, 200, seed=1)
    c = CollisionChecker(b, "right")
    assert table.q.shape == (200, 7) and table.features.shape == (200, 9)
    assert all(c.is_valid(q) for q in table.q)
    k = 17
    pose = arm.gripper_pose(table.q[k])
    expected = seeds.pose_features(pose.position - arm.T_world_base.position, pose.rotation)
    assert np.allclose(table.features[k], expected)
    assert np.allclose(next(table.nearest(expected, 3)), table.q[k])


def test_nearest_yields_k_configurations_lazily():
    b = default_baxter()
    table = seeds.build_seed_table(b, b.arm("right"), 100, seed=2)
    got = list(table.nearest(table.features[0], 10, first=3))
    assert len(got) == 10 and np.allclose(got[0], table.q[0])
    assert len({tuple(q) for q in got}) == 10


def test_table_is_cached_on_disk_and_reused(tmp_path, monkeypatch):
    monkeypatch.setenv("DRESSING_CACHE_DIR", str(tmp_path))
    b = default_baxter()
    first = seeds.load_seed_table(b, b.arm("left"), 50)
    files = list(tmp_path.glob("ik_seeds_left_50_*.npz"))
    assert len(files) == 1

    def no_build(*_args, **_kw):
        raise AssertionError("the cached table should have been used")

    monkeypatch.setattr(seeds, "build_seed_table", no_build)
    again = seeds.load_seed_table(b, b.arm("left"), 50)
    assert np.array_equal(first.q, again.q)


def test_a_corrupt_cache_file_is_rebuilt(tmp_path, monkeypatch):
    monkeypatch.setenv("DRESSING_CACHE_DIR", str(tmp_path))
    b = default_baxter()
    seeds.load_seed_table(b, b.arm("right"), 30)
    (path,) = tmp_path.glob("ik_seeds_right_30_*.npz")
    path.write_bytes(b"not a numpy file")
    table = seeds.load_seed_table(b, b.arm("right"), 30)
    assert table.q.shape == (30, 7)


@pytest.mark.parametrize("n", [30, 31])
def test_cache_key_depends_on_the_table_size(tmp_path, monkeypatch, n):
    monkeypatch.setenv("DRESSING_CACHE_DIR", str(tmp_path))
    b = default_baxter()
    seeds.load_seed_table(b, b.arm("right"), n)
    assert len(list(tmp_path.glob("*.npz"))) == 1


def test_a_table_of_an_older_model_is_replaced(tmp_path, monkeypatch):
    monkeypatch.setenv("DRESSING_CACHE_DIR", str(tmp_path))
    stale = tmp_path / "ik_seeds_right_30_0123456789abcdef.npz"
    stale.write_bytes(b"old")
    b = default_baxter()
    seeds.load_seed_table(b, b.arm("right"), 30)
    assert not stale.exists()
    assert len(list(tmp_path.glob("ik_seeds_right_30_*.npz"))) == 1


@pytest.mark.parametrize("n", [1, 7, 9, 1000, 3001])
def test_the_tree_finds_exactly_what_scipys_kd_tree_finds(n):
    """The compiled search must give the true nearest seeds: the IK's first attempts depend on them."""
    from scipy.spatial import cKDTree

    from app.robot.seed_tree import SeedTree

    rng = np.random.default_rng(n)
    features = rng.normal(size=(n, 9)) * np.r_[np.full(3, 0.5), np.full(6, 0.25)]
    tree, reference = SeedTree(features), cKDTree(features)
    queries = np.vstack([features[: min(n, 20)], rng.normal(size=(40, 9))])  # on entries, and anywhere
    for x in queries:
        for k in (1, 3, 12):
            d, i = tree.query(x, k)
            d_ref, _ = reference.query(x, k=min(k, n))
            assert len(d) == min(k, n) and np.all(np.diff(d) >= 0)
            np.testing.assert_allclose(d, np.atleast_1d(d_ref), atol=1e-6)  # float32 storage
            np.testing.assert_allclose(np.linalg.norm(features[i] - x, axis=1), d, atol=1e-6)


def test_a_stored_table_keeps_its_tree(tmp_path, monkeypatch):
    monkeypatch.setenv("DRESSING_CACHE_DIR", str(tmp_path))
    baxter = default_baxter()
    built = seeds.load_seed_table(baxter, baxter.arm("right"), 300)
    loaded = seeds.load_seed_table(baxter, baxter.arm("right"), 300)
    x = built.features[17] + 0.01
    assert [d for d, _ in built.nearest_scored(x, 5)] == [d for d, _ in loaded.nearest_scored(x, 5)]
    with np.load(next(tmp_path.glob("ik_seeds_right_300_*.npz"))) as z:
        assert {"tree_dim", "tree_value", "tree_start"} <= set(z.files)
