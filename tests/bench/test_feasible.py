"""``bench feasible`` times the build the operator waits for: the live app's, beside its threads."""

from __future__ import annotations

import threading

from app.bench.feasible import measure


def test_the_live_apps_build_is_timed_without_workers_and_the_forked_one_gives_its_set(monkeypatch):
    import multiprocessing.context as ctx

    forks: list[int] = []
    real = ctx.ForkContext.Pool

    def counted(self, *args, **kwargs):
        forks.append(threading.active_count())
        return real(self, *args, **kwargs)

    monkeypatch.setattr(ctx.ForkContext, "Pool", counted)
    out = measure((("hat", 1.70, False),))
    (row,) = out["cases"]
    assert row["same_set"] and row["feasible"] > 0
    assert row["wall_s"] > 0 and row["wall_workers_s"] > 0 and out["target_s"] == 3.0
    assert forks == [1], "only the workers' build forks, from a process without other threads"
