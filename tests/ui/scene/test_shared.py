"""The live scene drawn only into its member browsers (app.ui.scene.shared), over viser's protocol."""

from __future__ import annotations

import time

import numpy as np
import pytest

from app.body.capsules import capsule_body
from app.body.person import PersonModel, Placement

viser = pytest.importorskip("viser")
from app.ui.scene import SceneView  # noqa: E402
from app.ui.scene.shared import SharedScene  # noqa: E402

PERSON_NODES = ("/person", "/skeleton")


def wait_for(condition, what: str, timeout_s: float = 30.0) -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.02)


def person_messages(w, since: int = 0) -> list[tuple[str, str]]:
    """(type, name) of what a wire browser was sent of the person (its body and skeleton)."""
    with w._lock:
        got = w.messages[since:]
    return [(m["type"], m["name"]) for m in got if str(m.get("name", "")).startswith(PERSON_NODES)]


@pytest.fixture
def live(wire_browser):
    """(server, the live scene, its SceneView, browse() -> (wire browser, its ClientHandle))."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    shared = SharedScene()
    view = SceneView(shared.target(), load_robot=False)

    def browse():
        before = set(server.get_clients())
        w = wire_browser(server.get_port())
        wait_for(lambda: set(server.get_clients()) - before, "the browser to connect")
        (cid,) = set(server.get_clients()) - before
        return w, server.get_clients()[cid]

    yield server, shared, view, browse
    server.stop()


def test_a_browser_that_joins_gets_the_scene_as_it_is_now_and_every_change_after(live):
    _, shared, view, browse = live
    model = PersonModel(1.7)
    view.set_person(model.skeleton(Placement(1.2, 0.0, 0.0)))
    now = model.skeleton(Placement(1.0, 0.1, 0.2))  # moved before anyone joined
    view.set_person(now)
    view.set_skeleton(now, "stopped")
    w_in, member = browse()
    w_out, outsider = browse()
    shared.join(member)
    head = member.scene.get_handle_by_name("/person/head")
    assert head is not None and member.scene.get_handle_by_name("/skeleton/joints") is not None
    assert head.position == pytest.approx(capsule_body(now, margin=0.0).p0[0], abs=1e-6), "as it is now"
    wait_for(lambda: ("MeshMessage", "/person/head") in person_messages(w_in), "the member's person")

    later = model.skeleton(Placement(0.8, 0.1, 0.2))
    view.set_person(later)
    view.set_skeleton(later, "stopped")
    assert head.position == pytest.approx(capsule_body(later, margin=0.0).p0[0], abs=1e-6), "and after"
    wait_for(lambda: ("SceneNodeUpdateMessage", "/skeleton/joints") in person_messages(w_in), "a move")
    assert outsider.scene.get_handle_by_name("/person") is None
    assert person_messages(w_out) == [], "a browser not joined is sent nothing of the person"
    with w_in._lock, w_out._lock:
        lit = [{m["type"] for m in w.messages} for w in (w_in, w_out)]
    assert "EnableLightsMessage" in lit[0] and "EnableLightsMessage" not in lit[1], "the lights too"
    assert shared.get_handle_by_name("/person/head").position == pytest.approx(head.position)


def test_a_browser_that_leaves_is_sent_no_more_and_its_scene_is_cleared(live):
    _, shared, view, browse = live
    model = PersonModel(1.6, seated=True)
    view.set_person(model.skeleton(Placement(1.0, 0.0, 0.0)))
    view.set_skeleton(model.skeleton(Placement(1.0, 0.0, 0.0)), "stopped")
    (w_a, a), (w_b, b) = browse(), browse()
    shared.join(a)
    shared.join(b)
    shared.leave(a.client_id)
    assert a.scene.get_handle_by_name("/person") is None and a.scene.get_handle_by_name("/floor") is None
    wait_for(lambda: ("RemoveSceneNodeMessage", "/person") in person_messages(w_a), "the person removed")
    left_at = len(w_a.messages)
    view.set_person(model.skeleton(Placement(0.7, 0.2, 0.0)))
    view.set_skeleton(model.skeleton(Placement(0.7, 0.2, 0.0)), "moving")
    wait_for(lambda: ("PointCloudMessage", "/skeleton/joints") in person_messages(w_b), "the other's redraw")
    assert person_messages(w_a, left_at) == [], "nothing more of the person after leaving"
    assert shared.member_ids == {b.client_id}
    shared.join(a)  # back (logged in again): the whole scene again
    assert a.scene.get_handle_by_name("/person/head") is not None


def test_removed_nodes_are_not_replayed_and_what_the_live_scene_does_not_draw_is_refused(live):
    _, shared, view, browse = live
    view.set_path(np.array([[0.4, -0.5, 1.0], [0.6, -0.2, 1.6]]))
    path = shared.get_handle_by_name("/path")
    view.set_path(None)
    _, c = browse()
    shared.join(c)
    assert c.scene.get_handle_by_name("/path") is None, "a removed node is not replayed"
    with pytest.raises(RuntimeError, match="removed"):
        path.visible = False
    with pytest.raises(AttributeError, match="add_transform_controls"):  # its drags are one browser's
        shared.add_transform_controls  # noqa: B018 - the attribute access is what is refused


def test_a_trimesh_is_sent_to_every_member_as_one_glb(live):
    import trimesh

    _, shared, _, browse = live
    (_, a), (_, b) = browse(), browse()
    shared.join(a)
    shared.add_mesh_trimesh("/robot/part", trimesh.creation.box((0.1, 0.2, 0.3)), position=(0.0, 0.0, 1.0))
    shared.join(b)  # joins after: the same GLB, where it was put
    glbs = [c.scene.get_handle_by_name("/robot/part") for c in (a, b)]
    assert all(isinstance(h, viser.GlbHandle) for h in glbs)
    assert glbs[0].glb_data == glbs[1].glb_data and tuple(glbs[1].position) == (0.0, 0.0, 1.0)
