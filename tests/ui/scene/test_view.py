"""SceneView smoke test: a real viser server on a free port, everything drawn, then closed."""

from __future__ import annotations

import numpy as np
import pytest

from app.body.capsules import capsule_body, skeleton_grid
from app.body.person import PersonModel, Placement
from app.errors import InvalidInputError, UnknownNameError
from app.geometry import Pose
from app.tasks.goals import PoseGoal

viser = pytest.importorskip("viser")
from app.loopback import free_port  # noqa: E402
from app.ui.scene import SceneView, wxyz  # noqa: E402


@pytest.fixture(scope="module")
def view():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        yield SceneView(server)
    finally:
        server.stop()


def _node(view, name):
    return view.server.scene.get_handle_by_name(name)


def test_quaternions_become_wxyz():
    assert wxyz(np.array([0.1, 0.2, 0.3, 0.9])).tolist() == [0.9, 0.1, 0.2, 0.3]


def test_robot_stands_on_its_pedestal_and_moves_by_joint_name(view):
    assert _node(view, "/robot").position[2] == pytest.approx(0.924)
    assert "right_s0" in view.joint_names and "head_pan" in view.joint_names
    shoulder = _node(view, view.link_node("right_upper_shoulder"))
    before = np.array(shoulder.wxyz)
    view.set_robot({"right": [0.9, -0.55, 0.0, 1.2, 0.0, 0.9, 0.0]})
    assert not np.allclose(before, shoulder.wxyz)  # right_s0 turned the shoulder link
    view.set_robot({"head_pan": 0.2})  # other joints keep their values
    with pytest.raises(UnknownNameError, match="right_s0"):
        view.set_robot({"elbow": 1.0})
    with pytest.raises(UnknownNameError, match="link"):
        view.link_node("no_such_link")


def test_person_grid_goals_path_constraints_and_screen_are_drawn(view):
    joints = PersonModel(1.75).skeleton(Placement(0.65, 0.0, 0.0))
    view.set_person(joints)
    grid = skeleton_grid(joints)
    view.set_grid(grid)
    head = joints[0]
    hat = Pose(head + [0, 0, 0.1], [0, 0.70710678, 0, 0.70710678])
    goal = PoseGoal("right", hat, [0.02] * 3 + [0.05] * 4, "hat")
    view.set_goals([goal, Pose(head, [0, 0, 0, 1])])
    view.set_path(np.array([[0.4, -0.5, 1.0], [0.6, -0.2, 1.6], head + [0, 0, 0.1]]))
    view.set_constraints(["head.x > 0.9", ("head", "z", "<", 1.2), ("torso", "yaw", "<", 0.5)])
    image = view.set_screen("Please move 0.3 m towards me")
    for name in ("/person", "/grid", "/goals/0", "/goals/1", "/goals/0/label", "/path", "/constraints/2"):
        assert _node(view, name) is not None, name
    assert _node(view, "/constraints/0").position[0] == pytest.approx(0.9)  # the plane x = 0.9
    assert _node(view, "/goals/0").position[2] == pytest.approx(head[2] + 0.1)
    assert _node(view, f"{view.link_node('display')}/prompt") is not None
    assert image.shape == (600, 1024, 3)


def test_the_grid_is_drawn_in_the_legends_colour(view):
    """The legend's "occupancy grid" swatch is the colour the points are drawn in."""
    from app.ui.scene.view import LEGEND

    view.set_grid(skeleton_grid(PersonModel(1.75).skeleton(Placement(0.65, 0.0, 0.0))))
    swatch = dict(LEGEND)["occupancy grid"]
    colours = np.asarray(_node(view, "/grid").colors).reshape(-1, 3)
    assert (colours == np.array(swatch)).all()


def test_grid_toggles_and_things_can_be_removed(view):
    joints = PersonModel(1.6, seated=True).skeleton(Placement(0.9, 0.1, 0.3))
    view.set_grid(skeleton_grid(joints))
    view.grid_visible = False
    assert _node(view, "/grid").visible is False
    view.set_grid(skeleton_grid(joints))  # a new grid keeps the toggle
    assert _node(view, "/grid").visible is False
    view.grid_visible = True
    for clear in (view.set_person, view.set_grid, view.set_path):
        clear(None)
    view.set_goals([])
    view.set_constraints([])
    for name in ("/person", "/grid", "/path", "/goals/0", "/constraints/0"):
        assert _node(view, name) is None, name


def test_bad_input_is_refused_with_the_reason(view):
    with pytest.raises(InvalidInputError, match=r"\(15, 3\)"):
        view.set_person(np.zeros((14, 3)))
    with pytest.raises(InvalidInputError, match="PoseGoal or Pose"):
        view.set_goals([(0, 0, 1)])
    with pytest.raises(InvalidInputError, match="path"):
        view.set_path(np.zeros((3, 2)))
    with pytest.raises(UnknownNameError, match="head"):
        view.set_constraints([("nose", "x", ">", 1.0)])


def test_a_moving_person_is_sent_as_transforms_not_new_meshes(view):
    model = PersonModel(1.7)
    view.set_person(model.skeleton(Placement(1.2, 0.0, 0.0)))
    figure = view._person
    first = figure.meshes_sent
    assert first >= 10, "one mesh per capsule, once"
    for k in range(1, 20):  # the person walks 40 cm towards Baxter and turns
        joints = model.skeleton(Placement(1.2 - 0.02 * k, 0.01 * k, 0.02 * k))
        view.set_person(joints)
    assert figure.meshes_sent == first, "a move sends transforms only"
    head = _node(view, "/person/head")
    assert head.position == pytest.approx(capsule_body(joints, margin=0.0).p0[0], abs=1e-6)
    view.set_person(PersonModel(1.5).skeleton(Placement(1.0, 0.0, 0.0)))  # another body: new meshes
    assert figure.meshes_sent > first


def test_baxters_meshes_are_simplified_for_the_browsers_without_losing_their_surface():
    import io
    import json

    import trimesh
    import yourdfpy

    from app.robot.assets import baxter_assets
    from app.ui.scene.view import DISPLAY_MAX_BOX_M, decimated

    assets = baxter_assets()

    def load():
        return yourdfpy.URDF.load(
            assets.urdf,
            build_scene_graph=True,
            load_meshes=True,
            filename_handler=lambda fname: yourdfpy.filename_handler_magic(fname, dir=assets.urdf.parent),
        )

    full, simple = load(), load()
    faces = decimated(simple)
    assert faces < 60_000, "an eighth of the DAE's 412k faces: what a browser without a GPU draws"
    # Baxter as a whole keeps its size: the box around every part as drawn, within 5 mm (the casters)
    assert np.asarray(simple.scene.bounds) == pytest.approx(np.asarray(full.scene.bounds), abs=0.005)
    for name, g in full.scene.geometry.items():  # no part shredded (the DAE's loose vertices once did)
        part = simple.scene.geometry[name]
        assert part.area >= 0.7 * g.area, name
        assert np.asarray(part.bounds) == pytest.approx(np.asarray(g.bounds), abs=DISPLAY_MAX_BOX_M), name
        # one material kind for every part (one shader program in the browser): its colour, no
        # vertex colours, and no normals in the GLB (the browser flat-shades it)
        assert isinstance(part.visual, trimesh.visual.TextureVisuals), name
        material = part.visual.material
        if isinstance(g.visual, trimesh.visual.ColorVisuals):  # sent without a material: glTF's default
            colour, shine = g.visual.main_color, (1.0, 1.0)
        else:
            colour, shine = g.visual.material.main_color, (0.0, g.visual.material.roughnessFactor)
        assert tuple(material.main_color) == (*colour[:3], 255), name  # opaque, as it was drawn
        assert (material.metallicFactor, material.roughnessFactor) == pytest.approx(shine), name
        buffer = io.BytesIO()
        part.export(buffer, file_type="glb")
        glb = buffer.getvalue()
        gltf = json.loads(glb[20 : 20 + int.from_bytes(glb[12:16], "little")])  # the GLB's JSON chunk
        attributes = {a for m in gltf["meshes"] for p in m["primitives"] for a in p["attributes"]}
        assert attributes == {"POSITION"}, name


@pytest.fixture
def bare_view():
    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        yield SceneView(server, load_robot=False)
    finally:
        server.stop()


def test_only_what_moved_is_sent_again(bare_view, sent_messages):
    from app.skeleton import JOINT_INDEX

    view, sent = bare_view, sent_messages(bare_view.server.scene)
    joints = PersonModel(1.7).skeleton(Placement(0.9, 0.0, 0.0))
    view.set_person(joints)
    view.set_skeleton(joints, "stopped")
    assert sent.take(), "the first draw sends the person and the skeleton"

    view.set_person(joints.copy())
    view.set_skeleton(joints.copy(), "stopped")
    assert sent.take() == [], "an unchanged person or skeleton sends nothing"

    noise = np.random.default_rng(0).uniform(-0.001, 0.001, joints.shape)  # a tracker's jitter
    moved = joints + noise
    moved[JOINT_INDEX["right_hand"]] += [0.0, 0.0, 0.05]  # the right hand lifted 5 cm
    view.set_person(moved)
    names = {name.rsplit("/", 1)[-1] for _, name in sent.take()}
    body, hand = capsule_body(joints, margin=0.0), joints[JOINT_INDEX["right_hand"]]
    at_hand = {
        n
        for n, a, b in zip(body.names, body.p0, body.p1, strict=True)
        if np.allclose(a, hand) or np.allclose(b, hand)
    }
    assert at_hand and names == at_hand, "only the capsules at the hand are sent, not all ~30 jittered"
    i = body.names.index(sorted(at_hand)[0])
    assert _node(view, f"/person/{body.names[i]}").position == pytest.approx(
        capsule_body(moved, margin=0.0).p0[i], abs=1e-6
    ), "... and they are where the hand is"

    view.set_skeleton(moved, "stopped")
    kinds = sent.take()
    assert kinds and {k for k, _ in kinds} == {"SceneNodeUpdateMessage"}, "the skeleton moves in place"
    view.set_skeleton(moved, "moving")  # a new colour: drawn anew
    assert {k for k, _ in sent.take()} >= {"LineSegmentsMessage", "PointCloudMessage"}


def test_the_ghost_stands_at_the_placement_and_a_turning_skeleton_moves_only_its_frame(
    bare_view, sent_messages
):
    from app.geometry import Pose
    from app.ui.scene import shapes

    view, sent = bare_view, sent_messages(bare_view.server.scene)
    model, placement = PersonModel(1.7), (1.0, 0.2, 0.4)
    view.set_ghost(model.skeleton(Placement(1.4, -0.3, 0.0)), placement)
    sent.take()
    turned = model.skeleton(Placement(1.4, -0.3, 0.0003))  # the tracker's sway turns the body
    view.set_ghost(turned, placement)
    assert {name for _, name in sent.take()} <= {"/ghost"}, "the frame moves, no capsule is sent"
    frame, head = _node(view, "/ghost"), _node(view, "/ghost/head")
    R = Pose(np.zeros(3), np.roll(frame.wxyz, -1)).rotation  # viser's wxyz to the project's xyzw
    at = R @ head.position + frame.position
    expected = capsule_body(shapes.moved_skeleton(turned, placement), margin=0.0).p0[0]
    assert at == pytest.approx(expected, abs=0.004), "the head stands where the moved skeleton's is"
