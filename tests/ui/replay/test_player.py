"""One browser's replay player through viser's own protocol (no browser, no robot meshes)."""

from __future__ import annotations

import time

import pytest

from app.replay.catalog import EpisodeCatalog
from app.storage import memory_engine

viser = pytest.importorskip("viser")
from app.ui.replay.player import ReplayPlayer  # noqa: E402

pytestmark = pytest.mark.slow  # the stored episode is a simulated trial


def _wait_for(condition, what: str, timeout_s: float = 30.0) -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.02)


def _timelines(w) -> list[dict]:
    """The "Time [s]" sliders the browser was sent, in order."""
    with w._lock:
        return [
            m for m in w.messages if m["type"] == "GuiSliderMessage" and m["props"]["label"] == "Time [s]"
        ]


def test_opening_an_episode_marks_its_events_on_the_browsers_timeline(store_trial, wire_browser):
    engine = memory_engine()
    eid = store_trial(engine)
    catalog = EpisodeCatalog(engine)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        w = wire_browser(server.get_port())
        _wait_for(lambda: server.get_clients(), "the browser to connect")
        (client,) = server.get_clients().values()
        player = ReplayPlayer(client, catalog, load_robot=False)
        try:
            player.open(eid)
            markers = player.replay.markers
            assert markers, "the stored trial has events to mark"
            _wait_for(lambda: len(_timelines(w)) == 2, "the episode's timeline")
            first, opened = _timelines(w)
            assert first["props"]["_marks"] in (None, [])  # no episode yet
            assert [m["value"] for m in opened["props"]["_marks"]] == [m.t for m in markers]
            assert opened["props"]["max"] >= player.replay.duration and not opened["props"]["disabled"]
            removed = {m["uuid"] for m in w.messages if m["type"] == "GuiRemoveMessage"}
            assert first["uuid"] in removed, "one timeline in the page, not two"
            player.seek(markers[0].t)
            assert player.timeline.value == pytest.approx(markers[0].t, abs=1e-3)
        finally:
            player.close()
    finally:
        server.stop()


def test_an_episode_opened_while_the_robot_loads_shows_at_once_and_its_scene_after(
    store_trial, wire_browser, monkeypatch
):
    """The list comes before Baxter's meshes (seconds): a click on "Open episode" meanwhile
    shows the episode's texts, and its screen once the scene is there (it raised, and the
    page never said the episode was open)."""
    import threading

    from viser import _messages

    import app.ui.replay.player as player_module
    from app.ui.replay.player import episode_label

    engine = memory_engine()
    eid = store_trial(engine)
    catalog = EpisodeCatalog(engine)
    (summary,) = catalog.episodes()
    loaded = threading.Event()
    real_scene = player_module.SceneView
    monkeypatch.setattr(
        player_module,
        "SceneView",
        lambda target, load_robot: (loaded.wait(60.0), real_scene(target, False))[1],
    )
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    made: list[ReplayPlayer] = []
    try:
        w = wire_browser(server.get_port())
        _wait_for(lambda: server.get_clients(), "the browser to connect")
        (client,) = server.get_clients().values()
        starting = threading.Thread(target=lambda: made.append(ReplayPlayer(client, catalog)), daemon=True)
        starting.start()

        def sent(kind: str, label: str) -> list[dict]:
            with w._lock:
                return [m for m in w.messages if m["type"] == kind and m["props"]["label"] == label]

        def said(text: str) -> bool:
            with w._lock:
                return any(text in str(m) for m in w.messages if m["type"] == "GuiUpdateMessage")

        _wait_for(lambda: said(episode_label(summary)), "the episode list")
        (pick,) = sent("GuiDropdownMessage", "Episode")
        (button,) = sent("GuiButtonMessage", "Open episode")
        w.send(_messages.GuiUpdateMessage(pick["uuid"], {"value": episode_label(summary)}))
        w.send(_messages.GuiUpdateMessage(button["uuid"], {"value": True}))
        _wait_for(lambda: said(f"**episode {eid}**"), "the episode said open while the robot loads")
        assert not said("Screen: ") and not made, "no scene yet"
        loaded.set()
        starting.join(30.0)
        _wait_for(lambda: said("Screen: "), "Baxter's screen once the scene is there")
        (player,) = made
        assert player.replay is not None and player.replay.summary.id == eid
        player.close()
    finally:
        loaded.set()
        server.stop()
