"""The app run's Ctrl-C handling: a Ctrl-C during shutdown does not cut the shutdown short."""

from __future__ import annotations

import pytest

from app.ui.run import CtrlC


def test_ctrl_c_ends_the_run_but_not_its_shutdown(capsys):
    c = CtrlC()
    with pytest.raises(KeyboardInterrupt):
        c(2, None)  # the first: the run ends
    c.stopping = True
    c(2, None)  # a second one while the episode is stored and the planner stops: said, not raised
    assert c.pressed and "still stopping" in capsys.readouterr().out
