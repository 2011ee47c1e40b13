"""The operator's panel without a browser: its buttons reach the runner, control moves between panels."""

from __future__ import annotations

import pytest

from app.clock import SimulatedClock
from app.session import commands as cmd
from app.session.runner import START, SessionRunner
from app.ui.operator.panel import OperatorPanel
from app.ui.widgets.algorithms import algorithms_html

viser = pytest.importorskip("viser")


@pytest.fixture(scope="module")
def server():
    s = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield s
    s.stop()


def _panel(server, client: str, put) -> OperatorPanel:
    return OperatorPanel(
        server.gui,
        client,
        put,
        ("tall", "short_wheelchair"),
        ("hat", "backpack"),
        "tall",
        "paper",
        "hat",
        START,
    )


def _press(button) -> None:
    for cb in list(button._impl.update_cb):  # what viser runs when the browser sends the click
        cb(None)


def test_each_button_sends_its_command_with_the_browser_id(server):
    sent: list = []
    p = _panel(server, "client-7", sent.append)
    p.task.value = "backpack"
    for b in (p.start_button, p.step_button, p.pause_button, p.auto_button, p.stop_button, p.take_control):
        _press(b)
    assert sent == [
        cmd.StartEpisode(client="client-7", profile="tall", policy="paper", task="backpack", mode="auto"),
        cmd.StepOnce(client="client-7"),
        cmd.SetMode(client="client-7", mode="paused"),
        cmd.SetMode(client="client-7", mode="auto"),
        cmd.SetMode(client="client-7", mode="aborted"),
        cmd.TakeControl(client="client-7"),
    ]


def test_the_panel_follows_control_and_the_users(server):
    from app.session.recorder import UserInfo

    p = _panel(server, "client-1", lambda c: None)
    p.set_control("client-2")
    assert p.step_button.disabled and p.start_button.disabled and p.take_control.visible
    assert not p.stop_button.disabled, "Stop robot is never disabled"
    p.set_control("client-1")
    assert not p.step_button.disabled and not p.take_control.visible
    p._wanted_user = "Ms Test"
    p.set_users((UserInfo(3, "Ms Test", 1.62, True),))
    assert p.user.value == "Ms Test (1.62 m, seated)" and p.start_command().user_id == 3


def test_the_panels_step_button_reaches_the_runner_and_the_highlight_moves(server, sim_world):
    runner = SessionRunner(sim_world.planner, clock=SimulatedClock(), feasible_params=sim_world.params)
    p = _panel(server, "client-1", runner.put)
    p.policy.value = "fewest-requests"
    p.start_in_step.value = True
    _press(p.start_button)
    runner.step_for(10.0)  # the person is judged still by now (the noise floor takes 8 s)
    held = runner.state.snapshot
    assert held.phase == "wait_still" and held.mode == "step", "held at its first phase"
    _press(p.step_button)
    runner.step_for(1.0)
    assert runner.state.snapshot.mode == "step" and runner.state.controller == "client-1"
    lines = []
    for _ in range(3):
        _press(p.step_button)
        runner.step_for(1.0)
        lines.append(runner.state.snapshot.line)
    assert len(set(lines)) == 3 and "A2.3" in lines, f"each step moves the highlight: {lines}"
    html = algorithms_html("A2.3", "plan to hat: ok")
    assert html.count("current-line") == 1 and "data-line='A2.3' class='current-line'" in html
    assert html.index("current-line") < html.index("plan to hat: ok") < html.index("data-line='A2.4'")
    other = _panel(server, "client-2", runner.put)
    _press(other.step_button)  # without control: refused, said so
    runner.step_for(0.2)
    assert "Take control" in runner.state.notices[-1].text
