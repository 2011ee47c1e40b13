"""``python -m app bench vision --quick``: runs and reports the figures' keys (no timing asserted)."""

from __future__ import annotations

import json

from app.cli import main


def test_bench_vision_quick_reports_every_figure(capsys):
    assert main(["bench", "vision", "--json", "--quick"]) == 0
    result = json.loads(capsys.readouterr().out)
    for key in ("frames_per_s", "skeleton_grid_ms", "depth_grid_ms"):
        assert result[key] > 0
    assert result["quick"] is True and result["skeleton_grid_voxels"] > 10_000
