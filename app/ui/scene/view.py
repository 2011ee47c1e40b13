"""The 3D scene in viser: Baxter, the person, the grid, goals, path, constraints, screen.

The only module with viser drawing code for the scene. Every method takes
plain values (joint angles, skeleton joints, grids, goals, text), so the live
view and replay draw the same way. Quaternions arrive as (qx, qy, qz, qw) and
are converted to viser's wxyz here and nowhere else (DESIGN section 2).

Calls may come from any thread; each ``set_*`` replaces what it drew before.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import trimesh
import viser
import yourdfpy
from viser.extras import ViserUrdf

from app.body.capsules import capsule_body
from app.body.occupancy import OccupancyGrid
from app.errors import InvalidInputError, UnknownNameError
from app.geometry import Pose, matrix_to_quat, quat_from_axis_angle, quat_multiply
from app.robot.assets import baxter_assets
from app.robot.model import RobotConfig
from app.screen import ScreenState, render_prompt
from app.screen.render import SCREEN_HEIGHT, SCREEN_WIDTH
from app.skeleton import BONES, JOINT_INDEX, N_JOINTS
from app.tasks.goals import PoseGoal
from app.ui.scene import shapes

_Skeleton = tuple[tuple[int, int, int], viser.LineSegmentsHandle, viser.PointCloudHandle]
SceneTarget = viser.ViserServer | viser.ClientHandle
"""What a scene draws into: the server's scene, shared by every browser, or one browser's."""
ROBOT_ROOT = "/robot"
DISPLAY_LINK = "display"
DISPLAY_WIDTH = 0.205  # [m] drawn width of the screen image (the display box is 0.218 x 0.16)
DISPLAY_TILT = np.deg2rad(15.0)  # the URDF tilts the display's visual 15 deg about x
DISPLAY_OFFSET = 0.003  # [m] image in front of the display's surface
X_AXIS = np.array([1.0, 0.0, 0.0])
PERSON_COLOUR = (222, 184, 150)
GRID_COLOUR = (255, 150, 70)
GRID_POINT_SCALE = 0.18  # point size over voxel size: small, the tracked person stays visible inside
GOAL_COLOUR = (40, 200, 90)
PATH_COLOUR = (250, 210, 0)
CONSTRAINT_COLOUR = (200, 60, 200)  # active this round (or before any selection)
INACTIVE_COLOUR = (150, 150, 150)  # ignored this round (active with probability conf)
GHOST_COLOUR = (60, 140, 255)  # the person at the requested placement
PLACEMENT_COLOUR = (0, 170, 170)  # the feasible placements P
TRACKING_COLOURS = {  # the skeleton's joints and bones
    "tracked": (40, 160, 255),
    "stopped": (30, 190, 80),
    "moving": (255, 140, 0),
    "lost": (220, 30, 30),
    "none": (160, 160, 160),
}
LEGEND = (
    ("robot arm path", PATH_COLOUR),
    ("goal and its tolerance box", GOAL_COLOUR),
    ("occupancy grid", GRID_COLOUR),
    ("skeleton: still", TRACKING_COLOURS["stopped"]),
    ("skeleton: moving", TRACKING_COLOURS["moving"]),
    ("skeleton: lost", TRACKING_COLOURS["lost"]),
    ("requested placement (ghost)", GHOST_COLOUR),
    ("constraint, active", CONSTRAINT_COLOUR),
    ("constraint, ignored this round", INACTIVE_COLOUR),
    ("feasible placements P", PLACEMENT_COLOUR),
)
PART_JOINT = {"head": "head", "torso": "torso", "left_arm": "left_elbow", "right_arm": "right_elbow"}
DEFAULT_ANCHOR = np.array([0.9, 0.0, 1.0])  # [m] where constraint planes centre with no person drawn
SKY_LIGHT, GROUND_LIGHT, SKY_INTENSITY = (255, 255, 255), (110, 110, 110), 2.5  # in place of viser's map


DISPLAY_FACE_SHARES = (0.05, 0.08, 0.15)  # Baxter's visual meshes keep the first share that passes:
DISPLAY_MIN_AREA = 0.7  # ... a simplified mesh keeps this share of its surface
DISPLAY_MAX_BOX_M = 0.01  # [m] ... and its bounding box within this of the original's, else the next
DISPLAY_MIN_FACES = 400  # no mesh goes below this many faces (small parts stay as they are)
# (kept: the pedestal 0.71 of its area, its doubled inner faces going first; the grippers' bases 0.72;
# every other part >= 0.8; no part's box more than 9 mm off, Baxter's 5 mm)


def _material(g: trimesh.Trimesh) -> trimesh.visual.material.PBRMaterial:
    """The mesh's colour as a plain opaque material that draws as its own did.

    A DAE part keeps its material's colour, metalness and roughness; a vertex-coloured one (the
    torso, the URDF's boxes and cylinders: a GLB without a material) gets glTF's default
    material (metallic and rough: dark without an environment map) in its colour, opaque as
    it was drawn (its vertex colours' alpha was not blended).
    """
    colour: np.ndarray | None
    if isinstance(g.visual, trimesh.visual.ColorVisuals):
        colour, metallic, rough = g.visual.main_color, 1.0, 1.0
    else:
        m = getattr(g.visual, "material", None)  # the DAE's, as trimesh converts it: a PBR material
        colour = getattr(m, "main_color", None)
        metallic, rough = (
            getattr(m, "metallicFactor", None) or 0.0,
            getattr(m, "roughnessFactor", None) or 1.0,
        )
    rgb = (128, 128, 128) if colour is None else tuple(int(c) for c in np.asarray(colour).ravel()[:3])
    return trimesh.visual.material.PBRMaterial(  # type: ignore[no-untyped-call]  # trimesh leaves it untyped
        baseColorFactor=(*rgb, 255), metallicFactor=metallic, roughnessFactor=rough
    )


def decimated(urdf: yourdfpy.URDF) -> int:
    """Simplify the URDF's visual meshes in place for the browsers; the faces left in all.

    Baxter's DAE meshes have 412k faces: ~11 MB to every browser and seconds per frame in
    software GL. Quadric decimation (after merging the DAE's per-face vertices, without which
    it shreds the torso and pedestal: 7 % of their area left) keeps the shapes: each mesh keeps
    the smallest share of :data:`DISPLAY_FACE_SHARES` whose result keeps ``DISPLAY_MIN_AREA`` of
    its surface and its bounding box within ``DISPLAY_MAX_BOX_M``, else it is kept whole. The
    planner's models are not touched.

    Every mesh is sent with merged vertices, without normals, in its colour as a plain material
    (no textures, no vertex colours): all of Baxter then draws with one shader program in the
    browser (viser's GLB loader flat-shades a mesh without normals), where its DAE parts with
    normals, its decimated parts and its vertex-coloured boxes had needed three.
    """
    total = 0
    for name, g in list(urdf.scene.geometry.items()):
        whole = trimesh.Trimesh(np.asarray(g.vertices), np.asarray(g.faces), process=True)
        best, n = whole, len(whole.faces)
        for share in DISPLAY_FACE_SHARES:
            target = max(DISPLAY_MIN_FACES, int(n * share))
            if n <= target:
                break
            s = whole.simplify_quadric_decimation(face_count=target)
            box = float(np.abs(np.asarray(s.bounds) - np.asarray(whole.bounds)).max())
            if s.area >= DISPLAY_MIN_AREA * g.area and box <= DISPLAY_MAX_BOX_M:
                best = s
                break
        best.visual = trimesh.visual.TextureVisuals(material=_material(g))  # type: ignore[no-untyped-call]  # trimesh leaves it untyped
        urdf.scene.geometry[name] = best
        total += len(best.faces)
    return total


REMESH_M = 0.02  # [m] a capsule's length changed this much (a new person, a bad frame): new mesh
STILL_M = 0.003  # [m] a capsule whose two ends each moved less than this since it was sent stays


class CapsuleFigure:
    """A body drawn as one mesh per capsule, each moved by its transform.

    A moving person costs a position and an orientation per capsule (tens of bytes)
    instead of a new mesh (~100 kB): a capsule's mesh is sent again only when its
    length or radius changes by more than ``REMESH_M`` (a tracker's bones keep their
    lengths within a few mm), or the colour changes. A capsule whose ends each moved
    less than ``STILL_M`` since its pose was sent is not sent at all (a person who moves
    an arm moves two or three of the ~30 capsules; the drawn body stays within STILL_M).
    """

    def __init__(self, scene: viser.SceneApi, root: str, opacity: float | None = None) -> None:
        self.scene, self.root, self.opacity = scene, root, opacity
        self._shape: np.ndarray | None = None  # (M, 2) length, radius of each capsule's mesh
        self._colour: tuple[int, ...] | None = None
        self._nodes: list[viser.MeshHandle | None] = []
        self._ends: np.ndarray | None = None  # (M, 2, 3) each capsule's ends as last sent
        self._frame: viser.FrameHandle | None = None
        self.meshes_sent = 0
        """Capsule meshes sent so far (the rest were transforms)."""

    def draw(
        self,
        joints: np.ndarray,
        colour: tuple[int, int, int],
        frame: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        """Capsules of ``joints`` (15, 3) [m] in the figure's frame, placed at ``frame`` (position,
        wxyz) in the scene (None: where the joints are)."""
        body = capsule_body(joints, margin=0.0)
        lengths = np.linalg.norm(body.p1 - body.p0, axis=1)
        shape = np.column_stack([lengths, body.radius])
        ends = np.stack([body.p0, body.p1], axis=1)  # (M, 2, 3) each capsule's ends now
        old = self._shape
        if old is None or old.shape != shape.shape or self._colour != tuple(colour):
            self.remove()
            self._frame = self.scene.add_frame(self.root, show_axes=False)
            old, self._nodes = None, [None] * len(body.names)
            self._shape, self._colour = shape.copy(), tuple(colour)
            self._ends = ends.copy()
        drawn, sent, root = self._shape, self._ends, self._frame
        assert drawn is not None and sent is not None and root is not None  # set here or by an earlier draw
        position, q = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0])) if frame is None else frame
        root.position, root.wxyz = position, q  # sent only when it moved
        still = np.all(np.linalg.norm(ends - sent, axis=2) < STILL_M, axis=1)
        for i, name in enumerate(body.names):
            node = self._nodes[i]
            kept = old is not None and node is not None and np.all(np.abs(old[i] - shape[i]) <= REMESH_M)
            if kept and still[i]:
                continue  # nothing to send: the drawn capsule is where this one is
            position, R = shapes.capsule_pose(body.p0[i], body.p1[i])
            q = wxyz(matrix_to_quat(R))
            sent[i] = ends[i]
            if kept and node is not None:
                node.position, node.wxyz = position, q
                continue
            tip, radius = np.array([[0.0, 0.0, lengths[i]]]), body.radius[i : i + 1]
            v, f = shapes.capsules_mesh(np.zeros((1, 3)), tip, radius)
            self._nodes[i] = self.scene.add_mesh_simple(
                f"{self.root}/{name}",
                v,
                f,
                color=colour,
                flat_shading=False,
                position=position,
                wxyz=q,
                opacity=self.opacity,  # None: opaque, viser's default
            )
            drawn[i] = shape[i]
            self.meshes_sent += 1

    def remove(self) -> None:
        self.scene.remove_by_name(self.root)
        self._shape, self._colour, self._nodes, self._ends, self._frame = None, None, [], None, None


def light_for_software_gl(scene: viser.SceneApi) -> None:
    """Lights a browser without a GPU draws at once: no shadows, no environment map.

    viser's defaults cost a clinic's PC without a GPU (software GL, as the browser tests
    and ``bench ui`` measure) most of the page load: three shadow-casting cascade lights
    draw the scene three more times every frame, and the default environment map's
    prefiltering took ~6 s during which viser shows the canvas at 5 % opacity (Baxter was
    drawn but not visible until ~15 s). Two plain directional lights and a sky/ground
    light instead: Baxter's red, black and grey stay apart (the grey a little darker).
    """
    scene.configure_default_lights(enabled=True, cast_shadow=False)
    scene.configure_environment_map(hdri=None)
    scene.add_light_hemisphere(
        "/lights/sky", sky_color=SKY_LIGHT, ground_color=GROUND_LIGHT, intensity=SKY_INTENSITY
    )


def wxyz(quat_xyzw: np.ndarray) -> np.ndarray:
    """viser's (w, x, y, z) from the project's (qx, qy, qz, qw)."""
    q = np.asarray(quat_xyzw, dtype=float)
    return np.array([q[3], q[0], q[1], q[2]])


def _link_node(urdf: yourdfpy.URDF, root: str, link: str) -> str:
    """viser node name of a URDF link, as ViserUrdf names frames (root/parent/child/...)."""
    graph = urdf.scene.graph
    if link not in urdf.link_map:
        raise UnknownNameError("link", link, sorted(urdf.link_map))
    names, frame = [], link
    while frame != graph.base_frame:
        names.append(frame)
        frame = graph.transforms.parents[frame]
    return "/".join([root, *names[::-1]])


def _joint_motion(joint: yourdfpy.Joint, q: float) -> np.ndarray:
    """T_parent_child (4, 4) of a revolute or prismatic URDF joint at q, as yourdfpy computes it."""
    origin = np.eye(4) if joint.origin is None else joint.origin
    axis = np.asarray(joint.axis, dtype=float)
    M = np.eye(4)
    if joint.type == "prismatic":
        M[:3, 3] = q * axis
    else:
        M[:3, :3] = Pose(np.zeros(3), quat_from_axis_angle(axis, q)).rotation
    return np.asarray(origin @ M)


class SceneView:
    """Draws the dressing scene into a viser server (or one client's scene)."""

    def __init__(self, server: SceneTarget, config: RobotConfig | None = None, load_robot: bool = True):
        self.server = server
        self.config = config or RobotConfig.load()
        self._joints: dict[str, float] = {}
        self._screen_text: ScreenState | None = None
        self._screen_image: np.ndarray | None = None
        self._person_joints: np.ndarray | None = None
        self._grid_visible = True
        self._grid: viser.PointCloudHandle | None = None
        self._skeleton: _Skeleton | None = None  # its colour and the handles of its bones and joints
        self._urdf: ViserUrdf | None = None
        self._moving: dict[str, tuple[yourdfpy.Joint, viser.SceneNodeHandle]] = {}
        self._names: tuple[str, ...] = ()
        self._display: str | None = None
        self._yourdf: yourdfpy.URDF | None = None
        self._person = CapsuleFigure(server.scene, "/person")
        self._ghost = CapsuleFigure(server.scene, "/ghost", opacity=0.3)
        scene = server.scene
        scene.set_up_direction("+z")
        light_for_software_gl(scene)
        scene.add_grid("/floor", width=4.0, height=4.0, cell_size=0.25, position=(0.5, 0.0, 0.0))
        T = self.config.T_world_base
        scene.add_frame(ROBOT_ROOT, show_axes=False, position=T.position, wxyz=wxyz(T.quat))
        if load_robot:
            self._load_robot()

    def _load_robot(self) -> None:
        assets = baxter_assets()
        urdf = yourdfpy.URDF.load(
            assets.urdf,
            build_scene_graph=True,
            load_meshes=True,
            filename_handler=lambda fname: yourdfpy.filename_handler_magic(fname, dir=assets.urdf.parent),
        )
        decimated(urdf)
        self._urdf = ViserUrdf(self.server, urdf, root_node_name=ROBOT_ROOT)
        self._yourdf = urdf
        self._names = self._urdf.get_actuated_joint_names()
        self._display = self.link_node(DISPLAY_LINK)
        # Moving only the actuated joints' frames is ~10x cheaper than ViserUrdf.update_cfg,
        # which recomputes every link of the tree.
        self._moving = {j.name: (j, self._frame_of(j.child)) for j in urdf.actuated_joints if j.mimic is None}
        self._urdf.update_cfg(np.zeros(len(self._names)))  # every frame once, fingers and mimics included
        self.set_robot({a: q for a, q in self.config.home.items()})

    def _frame_of(self, link: str) -> viser.SceneNodeHandle:
        """The frame ViserUrdf drew for a link (named as :meth:`link_node` names it)."""
        node = self.link_node(link)
        frame = self.server.scene.get_handle_by_name(node)
        assert frame is not None, f"ViserUrdf drew no frame {node!r} for the link {link!r}"
        return frame

    @property
    def joint_names(self) -> tuple[str, ...]:
        """The viewer's actuated joints, in its own order."""
        return self._names

    def link_node(self, link: str) -> str:
        """Scene node of one of Baxter's links (e.g. "right_gripper"), to attach things to it."""
        if self._yourdf is None:
            raise InvalidInputError("the robot model is not loaded in this scene (load_robot=False)")
        return _link_node(self._yourdf, f"{ROBOT_ROOT}/visual", link)

    # --- the robot -------------------------------------------------------------------------

    def set_robot(self, q: object, full_names: Sequence[str] | None = None) -> None:
        """Move Baxter's joints [rad], matched by name; joints not given keep their last value.

        ``q`` is per arm {"right": (7,), "left": (7,)}, {joint name: angle}, or a full
        configuration in ``full_names`` order (e.g. pinocchio's ``model.names[1:]``).
        """
        values = shapes.joint_values(q, full_names)
        unknown = [
            n for n in values if self._names and n not in self._names and not n.endswith("finger_joint")
        ]
        if unknown:
            raise UnknownNameError("joint", unknown[0], self._names)
        changed = {n: v for n, v in values.items() if self._joints.get(n) != v}
        self._joints.update(values)
        with self.server.atomic():
            for name, v in changed.items():
                if name in self._moving:
                    joint, frame = self._moving[name]
                    T = _joint_motion(joint, v)
                    frame.position = T[:3, 3]
                    frame.wxyz = wxyz(matrix_to_quat(T[:3, :3]))

    # --- the person ------------------------------------------------------------------------

    def set_person(self, joints: np.ndarray | None, colour: tuple[int, int, int] = PERSON_COLOUR) -> None:
        """Draw a (15, 3) world skeleton [m] as capsules (the body without safety margin); None hides it.

        A move sends transforms, not meshes (:class:`CapsuleFigure`)."""
        if joints is None:
            self._person_joints = None
            self._person.remove()
            return
        j = np.asarray(joints, dtype=float)
        if j.shape != (N_JOINTS, 3) or not np.all(np.isfinite(j)):
            raise InvalidInputError(
                f"person joints must be (15, 3) finite positions [m]; got shape {j.shape}"
            )
        self._person_joints = j
        self._person.draw(j, colour)

    def set_grid(
        self,
        grid: OccupancyGrid | None,
        colour: tuple[int, int, int] = GRID_COLOUR,
        point_scale: float = GRID_POINT_SCALE,
    ) -> None:
        """Draw the occupancy grid's voxel centres (world frame) as points; None removes it.

        ``point_scale``: point size as a fraction of the voxel size (smaller: see-through).
        """
        if grid is None or grid.is_empty:
            self.server.scene.remove_by_name("/grid")
            self._grid = None
            return
        if grid.frame != "world":
            raise InvalidInputError(f"the scene draws world-frame grids; this one is in {grid.frame!r}")
        self._grid = self.server.scene.add_point_cloud(
            "/grid",
            points=grid.points.astype(np.float32),
            colors=colour,
            point_size=grid.resolution * point_scale,
            point_shape="square",
            point_shading="flat",
            visible=self._grid_visible,
        )

    @property
    def grid_visible(self) -> bool:
        return self._grid_visible

    @grid_visible.setter
    def grid_visible(self, visible: bool) -> None:
        self._grid_visible = bool(visible)
        if self._grid is not None:
            self._grid.visible = self._grid_visible

    def set_skeleton(self, joints: np.ndarray | None, tracking: str = "tracked") -> None:
        """The tracked joints and bones, coloured by tracking state ("stopped", "moving", "lost", ...).

        A new colour draws them anew; a move sends their positions only."""
        if joints is None:
            self.server.scene.remove_by_name("/skeleton")
            self._skeleton = None
            return
        j = np.asarray(joints, dtype=float)
        colour = TRACKING_COLOURS.get(tracking, TRACKING_COLOURS["none"])
        segs = np.array([[j[JOINT_INDEX[a]], j[JOINT_INDEX[b]]] for a, b in BONES], dtype=np.float32)
        if self._skeleton is not None and self._skeleton[0] == colour:
            _, bones, points = self._skeleton  # moved in place: only the positions are sent
            bones.points, points.points = segs, j.astype(np.float32)
            return
        bones = self.server.scene.add_line_segments("/skeleton/bones", segs, colour, thickness=0.012)
        points = self.server.scene.add_point_cloud(
            "/skeleton/joints", j.astype(np.float32), colors=colour, point_size=0.035, point_shape="circle"
        )
        self._skeleton = (colour, bones, points)

    def set_ghost(
        self, joints: np.ndarray | None, placement: tuple[float, float, float] | None = None
    ) -> None:
        """A translucent person at the requested placement; None removes it.

        ``joints`` (15, 3) [m] are world joints, or with ``placement`` (x, y, yaw) the tracked
        skeleton, drawn moved rigidly to stand there (:func:`shapes.moved_skeleton`): the move is
        the ghost's frame, so the tracker's sway turning the body sends that frame, not every capsule.
        """
        if joints is None:
            self._ghost.remove()
            return
        j = np.asarray(joints, dtype=float)
        if placement is None:
            self._ghost.draw(j, GHOST_COLOUR)
            return
        R, t = shapes.placement_move(j, placement)
        self._ghost.draw(j, GHOST_COLOUR, frame=(t, wxyz(matrix_to_quat(R))))

    def set_placements(self, placements: np.ndarray | None, visible: bool = True) -> None:
        """The feasible placements P ((N, 3) x, y, yaw) as points on the floor; None removes them."""
        if placements is None or len(placements) == 0:
            self.server.scene.remove_by_name("/placements")
            return
        p = np.asarray(placements, dtype=float)
        pts = np.column_stack([p[:, 0], p[:, 1], np.full(len(p), 0.01)]).astype(np.float32)
        self.server.scene.add_point_cloud(
            "/placements",
            pts,
            colors=PLACEMENT_COLOUR,
            point_size=0.03,
            point_shape="circle",
            visible=visible,
        )

    # --- goals, path, constraints ----------------------------------------------------------

    def set_goals(self, goals: Sequence[PoseGoal | Pose]) -> None:
        """Draw each goal pose as axes (x red, y green, z blue) with its name and position tolerance box."""
        scene = self.server.scene
        scene.remove_by_name("/goals")
        scene.add_frame("/goals", show_axes=False)
        for i, g in enumerate(goals):
            pose = g.pose if isinstance(g, PoseGoal) else g
            if not isinstance(pose, Pose):
                raise InvalidInputError(f"goals must be PoseGoal or Pose values; got {type(g).__name__}")
            node = f"/goals/{i}"
            scene.add_frame(
                node, axes_length=0.12, axes_radius=0.006, position=pose.position, wxyz=wxyz(pose.quat)
            )
            if isinstance(g, PoseGoal):
                scene.add_box(f"{node}/tolerance", GOAL_COLOUR, 2 * g.tolerance[:3], wireframe=True)
                scene.add_label(f"{node}/label", g.name or f"{g.arm} goal", position=(0.0, 0.0, 0.08))

    def set_path(self, positions: np.ndarray | None) -> None:
        """Draw a gripper path: (N, 3) world positions [m] joined by a line; None or N < 2 removes it."""
        if positions is None or len(positions) < 2:
            self.server.scene.remove_by_name("/path")
            return
        segments = shapes.polyline_segments(positions)
        self.server.scene.add_line_segments(
            "/path", segments.astype(np.float32), PATH_COLOUR, thickness=0.008
        )

    def set_constraints(
        self,
        constraints: Sequence[object],
        anchors: Mapping[str, np.ndarray] | None = None,
        active: Sequence[bool | None] | None = None,
    ) -> None:
        """Draw constraints as semi-transparent planes: ``head.x > 0.9`` is the plane x = 0.9.

        Each constraint is (part, axis, op, bound), an object with those fields, or its text.
        Planes centre on the part (``anchors`` part -> (3,) [m], else the drawn person); a yaw
        bound is a ray on the floor along the heading it allows at most.
        """
        scene = self.server.scene
        scene.remove_by_name("/constraints")
        scene.add_frame("/constraints", show_axes=False)
        for i, c in enumerate(constraints):
            part = shapes.parse_constraint(c)[0]
            shape = shapes.constraint_shape(c, self._anchor(part, anchors))
            is_active = None if active is None else active[i]
            colour = INACTIVE_COLOUR if is_active is False else CONSTRAINT_COLOUR
            node = f"/constraints/{i}"
            if shape.ray_end is None:
                scene.add_box(
                    node,
                    colour,
                    shape.dimensions,
                    opacity=0.12 if is_active is False else 0.3,
                    side="double",
                    position=shape.centre,
                )
                label_at = np.array([0.0, 0.0, shape.dimensions[2] / 2 + 0.05])  # above the plane
            else:
                seg = np.stack([shape.centre, shape.ray_end])[None].astype(np.float32)
                scene.add_line_segments(node, seg, colour, thickness=0.015)
                label_at = shape.ray_end
            label = shapes.constraint_label(c, is_active) if not isinstance(c, str | tuple) else shape.label
            scene.add_label(f"{node}/label", label, position=label_at)

    def _anchor(self, part: str, anchors: Mapping[str, np.ndarray] | None) -> np.ndarray:
        if anchors and part in anchors:
            return np.asarray(anchors[part], dtype=float)
        if self._person_joints is not None:
            return np.asarray(self._person_joints[JOINT_INDEX[PART_JOINT[part]]])
        return DEFAULT_ANCHOR

    # --- Baxter's screen -------------------------------------------------------------------

    def set_screen(self, screen: str | ScreenState) -> np.ndarray:
        """Show a prompt (text or ScreenState) on Baxter's head display; the RGB image (1024 x 600)."""
        state = ScreenState(text=screen) if isinstance(screen, str) else screen.with_seq(0)
        if state == self._screen_text and self._screen_image is not None:
            return self._screen_image  # drawn 15 times a second: render only a new prompt
        image = render_prompt(state, SCREEN_WIDTH, SCREEN_HEIGHT)
        self._screen_text, self._screen_image = state, image
        if self._display is None:
            return image
        # The display's front is its +z; viser images face -z with rows going down +y:
        # turn pi about x, then the URDF's 15 deg tilt.
        q = quat_multiply(quat_from_axis_angle(X_AXIS, DISPLAY_TILT), quat_from_axis_angle(X_AXIS, np.pi))
        offset = Pose(np.zeros(3), quat_from_axis_angle(X_AXIS, DISPLAY_TILT)).rotation @ [
            0,
            0,
            DISPLAY_OFFSET,
        ]
        self.server.scene.add_image(
            f"{self._display}/prompt",
            image,
            render_width=DISPLAY_WIDTH,
            render_height=DISPLAY_WIDTH * SCREEN_HEIGHT / SCREEN_WIDTH,
            format="jpeg",
            jpeg_quality=85,
            cast_shadow=False,
            receive_shadow=False,
            wxyz=wxyz(q),
            position=offset,
        )
        return image
