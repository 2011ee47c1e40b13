"""``python -m app bench planning --quick --json``: one JSON object with every planning figure."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from app.bench.planning import _table

ROOT = Path(__file__).resolve().parents[2]
TIMED = ("ik", "plan", "simplify", "end_to_end", "infeasible")


@pytest.fixture(scope="module")
def report():
    cmd = [sys.executable, "-m", "app", "bench", "planning", "--quick", "--json", "--seed", "3"]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""  # no OMPL logging, no nanobind leak report
    return json.loads(out.stdout)  # exactly one object, nothing else on stdout


@pytest.mark.slow
def test_quick_benchmark_prints_one_json_object_with_the_figures(report):
    for key in TIMED:
        assert {"median_ms", "p95_ms"} <= set(report[key]), key
    for key in ("ik", "plan", "end_to_end"):
        assert "success_rate" in report[key]
    assert report["problems"] >= 3 and report["problems_detail"]["reachable"] >= 1
    assert report["problems_detail"]["unreachable"] >= 1
    assert report["collision_checks_per_s"] > 0 and report["peak_rss_mb"] > 0
    assert report["dense_recheck_failures"] == 0
    assert report["returned_path_collisions"] == 0 and report["trajectory_limit_violations"] == 0
    assert report["infeasible"]["answered_unreachable_rate"] == 1.0
    assert report["seed"] == 3 and report["quick"] is True


@pytest.mark.slow
def test_table_output_is_readable(report):
    text = _table(report)
    assert text.splitlines()[0].split()[:3] == ["phase", "median", "ms"]
    assert "end_to_end" in text and "dense re-check failures: 0" in text
