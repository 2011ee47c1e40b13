"""The feasible set P of user placements for a template (paper sections 3.3-3.4).

P holds the placements (x, y, yaw on the floor; posture from the body size
and the template's ``[posture]``) for which every goal of a template has a
collision-free IK solution and each arm's home configuration (where its
first plan starts) is clear, with the person's own occupancy grid in the way
as the planner sees it: grown by the planner's padding. (A P checked against
a thinner person than the planner's accepted placements whose goals lie in
that 2 cm shell: no plan could serve them, and the robot asked again and
again.) It is computed ahead of time per
template, robot model and body size, cached on disk, and sampled at run time,
keeping the placements that satisfy every active constraint.

How it is built: one occupancy grid of the person in the person frame, moved
rigidly to each candidate placement (``CollisionChecker.set_environment_pose``)
rather than rebuilt; candidates are visited in lattice order with the last
solution as the IK hint, so neighbouring placements converge in a few steps.
Besides ``feasible``, each candidate gets ``robust``: feasible with every
lattice neighbour feasible too, so that a user who stops a little off the
requested spot is still reachable (used by the fewest-requests policy).
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from app.body import person as person_ratios
from app.body.capsules import skeleton_grid
from app.body.occupancy import OccupancyGrid
from app.body.parts import AXES, BODY_PARTS
from app.body.person import ArmPose, PersonModel, Placement, wheelchair
from app.errors import InvalidInputError
from app.geometry import Pose, quat_from_yaw
from app.paths import atomic_write, cache_dir
from app.planning.padding import pad_grid
from app.planning.planner import PlannerSettings
from app.robot.assets import baxter_assets
from app.robot.collision import CollisionChecker
from app.robot.ik import IKSettings, IKSolver
from app.robot.model import ROBOT_CONFIG, default_baxter
from app.robot.octree import surface_voxels
from app.skeleton import SkeletonFrame
from app.tasks.goals import PoseGoal
from app.tasks.loader import load_template, template_path
from app.tasks.template import Template, instantiate
from app.vision.body_parts import body_state
from app.vision.camera import load_camera
from app.vision.frames import TrackerRange

FORMAT_VERSION = 4  # bump when the meaning of a cached set changes


@dataclass(frozen=True)
class BodySize:
    """What of a person changes the feasible set: height (binned) and posture."""

    height_m: float
    seated: bool

    @staticmethod
    def binned(height_m: float, seated: bool, step: float = 0.05) -> BodySize:
        """Height rounded to ``step`` [m] so that sets can be shared and cached."""
        return BodySize(round(round(height_m / step) * step, 3), bool(seated))


@dataclass(frozen=True)
class FeasibleSetParams:
    """The lattice of candidate placements and how each is checked."""

    x_range: tuple[float, float] = (0.40, 1.40)  # [m]
    y_range: tuple[float, float] = (-0.70, 0.70)  # [m]
    yaw_range_deg: tuple[float, float] = (-45.0, 45.0)
    n_x: int = 23
    n_y: int = 29
    n_yaw: int = 15
    grid_resolution: float = 0.02  # [m]
    grid_margin: float = 0.05  # [m] safety margin of the person's capsules
    padding_voxels: int = PlannerSettings().padding_voxels  # the planner's padding of every grid
    ik_seed: int = 7
    ik_restarts: int = 12  # restarts per goal: fewer than a live query, neighbours give good hints
    ik_budget_s: float = 0.03  # [s] per goal

    @property
    def n_candidates(self) -> int:
        return self.n_x * self.n_y * self.n_yaw

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return (
            np.linspace(*self.x_range, self.n_x),
            np.linspace(*self.y_range, self.n_y),
            np.radians(np.linspace(*self.yaw_range_deg, self.n_yaw)),
        )

    def candidates(self) -> np.ndarray:
        """(N, 3) placements [x, y, yaw] in lattice order (yaw fastest, then y, then x)."""
        xs, ys, yaws = self.axes()
        X, Y, W = np.meshgrid(xs, ys, yaws, indexing="ij")
        return np.stack([X.ravel(), Y.ravel(), W.ravel()], axis=1)


@dataclass(frozen=True)
class FeasibleSet:
    """P for one template and body size over a lattice of candidate placements."""

    template: str
    body: BodySize
    params: FeasibleSetParams
    placements: np.ndarray
    """(N, 3) candidate placements [x, y, yaw] ([m], [m], [rad])."""
    feasible: np.ndarray
    """(N,) bool: every goal has a collision-free IK solution."""
    robust: np.ndarray
    """(N,) bool: feasible, and so is every lattice neighbour."""
    part_values: np.ndarray
    """(N, 4, 4) value of (part, axis) at each placement, parts in BODY_PARTS, axes in AXES."""
    key: str = ""

    def __len__(self) -> int:
        return int(self.feasible.sum())

    def values(self, part: str, axis: str) -> np.ndarray:
        return self.part_values[:, BODY_PARTS.index(part), AXES.index(axis)]

    def save(self, path: Path) -> None:
        meta = json.dumps(
            {
                "template": self.template,
                "body": asdict(self.body),
                "params": asdict(self.params),
                "key": self.key,
            }
        )
        with atomic_write(path) as tmp:  # a killed build never leaves half a file
            np.savez_compressed(
                tmp,
                placements=self.placements,
                feasible=self.feasible,
                robust=self.robust,
                part_values=self.part_values,
                meta=np.array(meta),
            )

    @staticmethod
    def load(path: Path) -> FeasibleSet:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            p = meta["params"]
            fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in p.items()}
            params = FeasibleSetParams(**fields)
            return FeasibleSet(
                meta["template"],
                BodySize(**meta["body"]),
                params,
                z["placements"],
                z["feasible"],
                z["robust"],
                z["part_values"],
                meta["key"],
            )


def neighbour_counts(feasible: np.ndarray, params: FeasibleSetParams) -> np.ndarray:
    """(N,) how many of each cell's 6 lattice neighbours (x, y, yaw) are feasible."""
    f = feasible.reshape(params.n_x, params.n_y, params.n_yaw)
    out = np.zeros(f.shape, dtype=int)
    for axis in range(3):
        for shift in (1, -1):
            nb = np.roll(f, shift, axis=axis)
            edge: list[slice | int] = [slice(None)] * 3
            edge[axis] = 0 if shift == 1 else -1
            nb[tuple(edge)] = False  # off the lattice counts as infeasible
            out += nb
    return out.ravel()


def robust_mask(feasible: np.ndarray, params: FeasibleSetParams) -> np.ndarray:
    """Feasible cells whose 6 lattice neighbours (x, y, yaw; edges excluded) are feasible too."""
    robust: np.ndarray = np.asarray(feasible, dtype=bool).ravel() & (neighbour_counts(feasible, params) == 6)
    return robust


def posture_arms(template: Template, seated: bool) -> tuple[ArmPose | None, ArmPose | None]:
    """(left, right) ArmPose the template wants of this posture; None: the person's resting arm."""
    wanted = template.posture(seated)
    return wanted.get("left_arm"), wanted.get("right_arm")


def part_values_at(
    person: PersonModel, placements: np.ndarray, arms: tuple[Any, ...] = (None, None)
) -> np.ndarray:
    """(N, 4, 4) body-part coordinates at each placement, by the vision module's own rule.

    A placement moves the whole body rigidly, so the parts are computed once in
    the person frame and then moved: positions rotate by the yaw and translate,
    yaws add (the rule is the same as calling ``body_state`` at every placement,
    which a test checks, at a fraction of the cost).
    """

    state = body_state(SkeletonFrame(0.0, person.skeleton(Placement(0.0, 0.0, 0.0), *arms)))
    local = np.array([[*state[p].position, state[p].yaw] for p in BODY_PARTS])  # (4, 4)
    x, y, yaw = placements[:, 0:1], placements[:, 1:2], placements[:, 2:3]
    c, s = np.cos(yaw), np.sin(yaw)
    out = np.empty((len(placements), len(BODY_PARTS), len(AXES)))
    out[:, :, 0] = c * local[:, 0] - s * local[:, 1] + x
    out[:, :, 1] = s * local[:, 0] + c * local[:, 1] + y
    out[:, :, 2] = local[:, 2]
    out[:, :, 3] = (local[:, 3] + yaw + np.pi) % (2 * np.pi) - np.pi
    return out


VISIBILITY_MARGIN = 0.1  # [m] inside the tracker's range, for noise and small moves
BLAS_ROWS = 20_000  # points moved into the camera frame at a time (see visible_mask)


def visible_mask(
    person: PersonModel,
    placements: np.ndarray,
    margin: float = VISIBILITY_MARGIN,
    arms: tuple[Any, ...] = (None, None),
) -> np.ndarray:
    """(N,) placements where the tracker (default camera) accepts every joint, with a margin.

    A placement the tracker cannot see is useless however reachable: frames
    there are rejected ("out_of_range") and the robot would wait for a user it
    cannot see.
    """

    cam, rng = load_camera(), TrackerRange()
    local = person.skeleton(Placement(0.0, 0.0, 0.0), *arms)  # (15, 3) person frame == world at the origin
    x, y, yaw = placements[:, 0, None], placements[:, 1, None], placements[:, 2, None]
    c, s = np.cos(yaw), np.sin(yaw)
    world = np.stack(
        [
            c * local[:, 0] - s * local[:, 1] + x,
            s * local[:, 0] + c * local[:, 1] + y,
            np.broadcast_to(local[:, 2], (len(placements), len(local))),
        ],
        axis=-1,
    )
    flat = world.reshape(-1, 3)
    # In pieces: OpenBLAS runs a product of more than ~260k multiply-adds in threads that then
    # spin for a while, 5x the CPU of the work on two shared cores; the same values either way.
    pieces = [cam.to_camera_points(flat[k : k + BLAS_ROWS]) for k in range(0, len(flat), BLAS_ROWS)]
    cam_pts = np.concatenate(pieces).reshape(world.shape)
    z = cam_pts[..., 2]
    lateral = np.abs(cam_pts[..., :2]).max(axis=-1)
    lo, hi = rng.camera_depth
    ok = (z >= lo + margin) & (z <= hi - margin) & (lateral <= rng.camera_lateral - margin)
    return np.asarray(ok.all(axis=1))


def set_key(template_text: str, body: BodySize, params: FeasibleSetParams) -> str:
    """Cache key: the template's content, the robot model, the parameters and the body size."""

    h = hashlib.sha256()
    assets = baxter_assets()
    for blob in (
        template_text.encode(),
        assets.urdf.read_bytes(),
        assets.srdf.read_bytes(),
        ROBOT_CONFIG.read_bytes(),
    ):
        h.update(hashlib.sha256(blob).digest())
    h.update(json.dumps([asdict(body), asdict(params), FORMAT_VERSION], sort_keys=True).encode())
    return h.hexdigest()[:20]


ProgressFn = Callable[[int, int], None]


def _no_bar() -> None:
    """No progress bar to close."""


def _tqdm_progress(total: int, desc: str) -> tuple[ProgressFn, Callable[[], None]]:
    from app.progress import progress_bar

    bar = progress_bar(
        total=total,
        desc=desc,
        unit="placement",
        file=sys.stderr,
        leave=False,
        disable=not sys.stderr.isatty() and os.environ.get("DRESSING_PROGRESS") != "1",
    )

    def update(done: int, _total: int) -> None:
        bar.update(done - bar.n)

    return update, bar.close


def build_feasible_set(
    template_name: str,
    body: BodySize,
    params: FeasibleSetParams | None = None,
    progress: ProgressFn | None = None,
    workers: int | None = None,
) -> FeasibleSet:
    """Check every candidate placement of the lattice (slow: seconds; use :func:`feasible_set`)."""

    params = params or FeasibleSetParams()
    template = load_template(template_name)
    person = PersonModel(body.height_m, body.seated)
    placements = params.candidates()
    if workers is None:
        import multiprocessing as mp

        # a pool's own workers are daemons and may not start processes
        workers = 1 if mp.current_process().daemon else min(2, os.cpu_count() or 1)
    arms = posture_arms(template, body.seated)
    visible = visible_mask(person, placements, arms=arms)
    feasible = _check_placements(template_name, body, params, progress, workers, visible)
    values = part_values_at(person, placements, arms)
    key = set_key(_template_text(template_name), body, params)
    return FeasibleSet(
        template.name, body, params, placements, feasible, robust_mask(feasible, params), values, key
    )


def _template_text(name: str) -> str:

    return template_path(name).read_text()


class _PlacementChecker:
    """Checks one candidate placement: each arm can start (its home configuration is clear of the
    person) and every goal has a collision-free IK solution, in the planner's padded model.

    The person moves rigidly from one placement to the next, so what does not need IK is done
    once for all candidates, with the same answers as checking each on its own: the goals are
    instantiated once in the person frame and moved (``T_place * T_person_goal``: the vision
    rule's body state moves with the body, which a test checks); goals farther from the
    shoulder than the arm reaches fail as the IK's own precheck would (:meth:`IKSolver.solve`);
    and the home configuration is proven clear of the person at most placements from the
    spheres covering the arm (:mod:`app.robot.arm_spheres`) and the distance to the nearest
    voxel of the grid, coal being asked only where the proof fails. The second arm's checker
    copies the first's placement of the person, and each checker asks first about the pair that
    collided last (``contact_first``: the IK's swivelled retries keep the gripper where it hit
    the person). Each of these gives the answers of the plain check (tests).
    """

    def __init__(
        self, template: Template, person: PersonModel, placements: np.ndarray, params: FeasibleSetParams
    ):

        baxter = default_baxter()
        boxes = wheelchair().boxes if person.seated else ()
        self.arms = posture_arms(template, person.seated)  # the task's posture, if it has one
        local = skeleton_grid(
            person.skeleton_person_frame(*self.arms), params.grid_resolution, params.grid_margin, boxes
        )
        # the planner's collision model, not a thinner one: it checks against the grid grown by
        # ``padding_voxels``, so a placement P accepts with goals in that shell no plan can serve
        padded = pad_grid(local, params.padding_voxels)
        grid = OccupancyGrid(padded.points, padded.resolution, frame="person")
        self.template, self.person, self.placements, self.params = template, person, placements, params
        self.checkers, self.quick, self.thorough = {}, {}, {}
        self.home = {arm: baxter.arm(arm).home for arm in ("left", "right")}
        for arm in sorted({g.arm for g in template.goals}):
            c = CollisionChecker(baxter, arm)
            c.contact_first = True  # the IK's swivelled retries: the gripper stays where it hit the person
            c.set_environment(grid, Pose())
            self.checkers[arm] = c
            self.quick[arm] = IKSolver(
                baxter.arm(arm), c, IKSettings(max_restarts=2, time_budget_s=params.ik_budget_s)
            )
            ik = IKSettings(max_restarts=params.ik_restarts, time_budget_s=params.ik_budget_s)
            # the same seed table (read once from the disk cache, not twice)
            self.thorough[arm] = IKSolver(baxter.arm(arm), c, ik, seed_table=self.quick[arm].table)
        self.solutions: dict[int, list[np.ndarray]] = {}
        state = body_state(SkeletonFrame(0.0, person.skeleton(Placement(0.0, 0.0, 0.0), *self.arms)))
        self.local_goals = instantiate(template, state)  # in the person frame (world at the origin)
        self.reachable = self._reachable()
        self._home_proven = {arm: self._home_clear_of_person(arm, grid) for arm in self.checkers}
        self._home_free: dict[str, bool] = {}  # is_valid(home) where the person is proven clear of it
        # per pass (quick, thorough) and goal: placements it failed at so far (the goals that fail
        # most are asked first; the two passes fail on different goals)
        self._failures = {False: [0] * len(self.local_goals), True: [0] * len(self.local_goals)}
        self._last_failed: dict[bool, int | None] = {False: None, True: None}
        self._failed_at: dict[int, int] = {}  # placement -> the goal it failed at last
        self._poses = self._goal_poses()

    def _goal_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """(G, N, 3) positions and (G, N, 4) unit quaternions of every goal at every placement.

        ``T_place * T_person_goal`` for all placements at once: a yaw about +z and a shift.
        """
        x, y, yaw = self.placements.T
        c, s = np.cos(yaw), np.sin(yaw)
        hz, hw = np.sin(yaw / 2.0), np.cos(yaw / 2.0)  # the placement's quaternion (0, 0, hz, hw)
        pos = np.empty((len(self.local_goals), len(x), 3))
        quat = np.empty((len(self.local_goals), len(x), 4))
        for k, goal in enumerate(self.local_goals):
            p, (qx, qy, qz, qw) = goal.pose.position, goal.pose.quat
            pos[k] = np.stack([c * p[0] - s * p[1] + x, s * p[0] + c * p[1] + y, np.full_like(x, p[2])], 1)
            q = np.stack([hw * qx - hz * qy, hw * qy + hz * qx, hw * qz + hz * qw, hw * qw - hz * qz], 1)
            quat[k] = q / np.linalg.norm(q, axis=1, keepdims=True)
        return pos, quat

    def goal_at(self, k: int, i: int) -> PoseGoal:
        """Goal k of the template, in world, with the person at placement i."""
        pos, quat = self._poses
        return PoseGoal.of_checked(self.local_goals[k], Pose.computed(pos[k, i], quat[k, i]))

    def _reachable(self) -> np.ndarray:
        """(N,) no goal is farther from its arm's shoulder than the arm reaches (the IK's precheck)."""
        x, y, yaw = self.placements.T
        c, s = np.cos(yaw), np.sin(yaw)
        ok = np.ones(len(self.placements), dtype=bool)
        for goal in self.local_goals:
            ik = self.quick[goal.arm]
            p = goal.pose.position
            world = np.stack([c * p[0] - s * p[1] + x, s * p[0] + c * p[1] + y, np.full_like(x, p[2])], 1)
            d = world - ik.p_wb - ik.shoulder
            slack = float(np.sqrt(goal.tolerance[:3] @ goal.tolerance[:3]))
            ok &= np.sqrt((d * d).sum(axis=1)) <= ik.reach + slack
        return ok

    def _home_clear_of_person(self, arm: str, grid: OccupancyGrid) -> np.ndarray:
        """(N,) placements where no sphere covering the arm at home comes near a voxel of the grid.

        A sphere of radius r whose centre is farther than r + the voxel's half diagonal (and a
        voxel more, for the octree's quantisation) from every voxel centre cannot touch the grid.
        """
        from scipy.spatial import cKDTree

        c = self.checkers[arm]
        spheres = c.arm_spheres
        data = c.model.createData()
        pin.forwardKinematics(c.model, data, self.home[arm])
        pairs = zip(spheres.joint, spheres.local, strict=True)
        centres = np.array([data.oMi[int(j) + 1].act(np.asarray(p)) for j, p in pairs])  # base frame
        world = (c.baxter.T_world_base.rotation @ centres.T).T + c.baxter.T_world_base.position
        which = np.flatnonzero(self.reachable)  # the others fail before their home is asked about
        x, y, yaw = (self.placements[which, k : k + 1] for k in range(3))
        cy, sy = np.cos(yaw), np.sin(yaw)
        dx, dy = world[:, 0] - x, world[:, 1] - y  # (M, K): into the person frame
        px, py, pz = cy * dx + sy * dy, -sy * dx + cy * dy, np.broadcast_to(world[:, 2], dx.shape)
        need = spheres.radii + grid.resolution * (0.5 * np.sqrt(3.0) + 1.0)
        voxels = surface_voxels(grid.points, grid.resolution)  # the octree's own voxels
        # A centre farther than ``need`` from the voxels' bounding box is farther from every voxel:
        # only the others are asked of the tree (the same answers, a fraction of the queries).
        lo, hi = voxels.min(axis=0), voxels.max(axis=0)
        gap2 = np.zeros(dx.shape)
        for k, p in enumerate((px, py, pz)):
            g = np.maximum(np.maximum(lo[k] - p, p - hi[k]), 0.0)
            gap2 += g * g
        near = np.flatnonzero((gap2 <= need * need).ravel())
        dist = np.full(dx.shape, np.inf)
        if len(near):
            tree = cKDTree(voxels)
            bound = float(need.max()) + 1e-6
            person = np.stack([a.ravel()[near] for a in (px, py, pz)], -1)
            dist.ravel()[near], _ = tree.query(person, distance_upper_bound=bound)
        out = np.zeros(len(self.placements), dtype=bool)
        out[which] = (dist > need).all(axis=1)
        return out

    def _home_valid(self, arm: str, i: int) -> bool:
        c = self.checkers[arm]
        if not self._home_proven[arm][i]:
            return c.is_valid(self.home[arm])
        if arm not in self._home_free:  # the same at every placement the person is proven clear at
            self._home_free[arm] = c.is_valid(self.home[arm])
        return self._home_free[arm]

    def check(self, i: int, thorough: bool, hint: list[np.ndarray] | None) -> bool:

        if not self.reachable[i]:
            return False
        x, y, yaw = self.placements[i]
        T = Pose(np.array([x, y, 0.0]), quat_from_yaw(yaw))
        first: CollisionChecker | None = None
        for arm, c in self.checkers.items():
            if first is None:
                c.set_environment_pose(T)
                first = c
            else:  # the same grid in both arms' checkers: its placement copied
                c.set_environment_pose_from(first)
            if not self._home_valid(arm, i):  # the arm could not even start: the person is in it
                return False
        solvers = self.thorough if thorough else self.quick
        qs: list[np.ndarray] = [np.empty(0)] * len(self.local_goals)
        pos, quat = self._poses
        # Each goal's solve depends on the goal, the seed and its hint only, so the order they are
        # asked in changes no answer, only how soon a placement that fails is given up on.
        for k in self._order(i, thorough):
            goal = self.local_goals[k]
            solver = solvers[goal.arm]
            target = solver.target_of(pos[k, i], quat[k, i], goal.tolerance)
            q_hint = hint[k] if hint is not None and k < len(hint) else None
            q = solver.find(target, self.params.ik_seed, q_hint, slot=k)
            if q is None:
                self._failures[thorough][k] += 1
                self._failed_at[i] = self._last_failed[thorough] = k
                return False
            qs[k] = q
        self.solutions[i] = qs
        return True

    def _order(self, i: int, thorough: bool) -> list[int]:
        """The goals in the order to ask them at placement i: the one that failed there before
        (in the quick pass), the one that failed last in this pass (at a neighbour: the lattice is
        visited in order), then those that failed most."""
        failures = self._failures[thorough]
        order = sorted(range(len(failures)), key=lambda k: -failures[k])
        for k in (self._last_failed[thorough], self._failed_at.get(i)):
            if k is not None:
                order.remove(k)
                order.insert(0, k)
        return order


def _neighbours(i: int, shape: tuple[int, int, int]) -> list[int]:
    """Cell i's lattice neighbours: along x, y, yaw in turn, the lower one first (no wrap)."""
    nx, ny, nyaw = shape
    out = []
    for k, n, stride in ((i // (ny * nyaw), nx, ny * nyaw), (i // nyaw % ny, ny, nyaw), (i % nyaw, nyaw, 1)):
        if k > 0:
            out.append(i - stride)
        if k < n - 1:
            out.append(i + stride)
    return out


def _next_to(mask: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    """(N,) cells with a lattice neighbour (as :func:`_neighbours`) in ``mask``."""
    m = mask.reshape(shape)
    out = np.zeros(shape, dtype=bool)
    for axis in range(3):
        lo: list[slice] = [slice(None)] * 3
        hi: list[slice] = [slice(None)] * 3
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        out[tuple(lo)] |= m[tuple(hi)]
        out[tuple(hi)] |= m[tuple(lo)]
    return out.ravel()


_CHECKERS: dict[tuple[Any, ...], _PlacementChecker] = {}  # per process: built once, reused for every chunk


def _checker_for(template_name: str, body: BodySize, params: FeasibleSetParams) -> _PlacementChecker:

    key = (template_name, body, params)
    if key not in _CHECKERS:
        person = PersonModel(body.height_m, body.seated)
        _CHECKERS[key] = _PlacementChecker(load_template(template_name), person, params.candidates(), params)
    return _CHECKERS[key]


def _quick_chunk(job: tuple[str, BodySize, FeasibleSetParams, np.ndarray]) -> dict[int, list[np.ndarray]]:
    """Pass 1 over some candidates (in lattice order): solutions of those found feasible."""
    template_name, body, params, indices = job
    checker = _checker_for(template_name, body, params)
    found: dict[int, list[np.ndarray]] = {}
    last: list[np.ndarray] | None = None
    for i in indices:
        if checker.check(int(i), thorough=False, hint=last):
            last = found[int(i)] = checker.solutions[int(i)]
    return found


HintedJob = tuple[str, BodySize, FeasibleSetParams, list[tuple[int, list[np.ndarray] | None]]]


def _thorough_chunk(job: HintedJob) -> list[tuple[int, list[np.ndarray] | None]]:
    """Thorough checks of some candidates, each with its own hint: (index, solutions or None)."""
    template_name, body, params, cells = job
    checker = _checker_for(template_name, body, params)
    out: list[tuple[int, list[np.ndarray] | None]] = []
    for i, hint in cells:
        out.append((i, checker.solutions[i] if checker.check(i, thorough=True, hint=hint) else None))
    return out


INLINE_CELLS = 8  # fewer thorough checks than this are done in the parent: a round trip costs more
WORKER_TIMEOUT_S = 120.0  # [s] a worker that answers no job in this long is taken as stuck


def mp_timeout() -> type[Exception]:
    import multiprocessing as mp

    return mp.TimeoutError


class _Workers:
    """The build's worker processes (forked once, after the checker is built: they inherit it), or
    none: then every job runs here. Jobs' answers do not depend on where they run."""

    def __init__(self, workers: int, timeout_s: float = WORKER_TIMEOUT_S):
        self.n = workers
        self.timeout_s = timeout_s
        """[s] how long a worker may go without answering before it is taken as stuck."""
        self._pool: Any = None

    def __enter__(self) -> _Workers:
        import threading

        # Forking a process whose other threads run (the live app: viser, the session runner)
        # copies the locks they hold, and a worker can wait on one for ever: build in this
        # process then, which gives the same answers.
        if self.n > 1 and threading.active_count() == 1:
            import multiprocessing as mp

            self._pool = mp.get_context("fork").Pool(self.n)
        return self

    def __exit__(self, exc_type: object, *exc: object) -> None:
        if self._pool is None:
            return
        if exc_type is None:  # every job answered: let the workers finish (a terminate() can race
            self._pool.close()  # the pool's own upkeep, which then forks a worker that never ends)
        else:
            self._pool.terminate()
        self._pool.join()

    def imap(self, fn: Callable[[Any], Any], jobs: list[Any], inline: bool = False) -> Any:
        if self._pool is None or len(jobs) < 2 or inline:
            return map(fn, jobs)
        return self._answers(fn, jobs)

    def _answers(self, fn: Callable[[Any], Any], jobs: list[Any]) -> Any:
        """The workers' answers in order; a worker silent for ``timeout_s`` is killed and the
        jobs left are done here (the same answers: a job's answer does not depend on where)."""
        results = self._pool.imap(fn, jobs)
        for k, job in enumerate(jobs):
            try:
                yield results.next(timeout=self.timeout_s)
            except mp_timeout():
                self._abandon()
                yield fn(job)
                yield from map(fn, jobs[k + 1 :])
                return

    def _abandon(self) -> None:
        """Kill the workers and leave the pool: no terminate(), whose join can wait for ever (a
        killed worker may die holding the task queue's lock, which terminate() takes). Its
        handler threads are told to end first: the worker handler would fork new workers in place
        of the killed ones, the result handler wait for ever for the answers they owed."""
        import multiprocessing.pool as mpp

        pool, self._pool = self._pool, None
        for handler in (pool._worker_handler, pool._result_handler):
            handler._state = mpp.TERMINATE
        pool._change_notifier.put(None)  # wakes the worker handler to see it (it then ends the rest)
        for p in list(pool._pool):
            p.kill()
        pool._cache.clear()  # the answers the killed workers owed will not come
        pool._state = mpp.TERMINATE
        pool._terminate.cancel()  # the terminate() it would run at exit


def _quick_pass(
    jobs: list[Any], pool: _Workers, progress: ProgressFn | None, done: int, n: int
) -> dict[int, list[np.ndarray]]:
    solutions: dict[int, list[np.ndarray]] = {}
    for found, job in zip(pool.imap(_quick_chunk, jobs), jobs, strict=True):
        solutions.update(found)
        done += len(job[3])
        if progress:
            progress(done, n)
    return solutions


def _frontier_round(
    frontier: np.ndarray,
    ok: np.ndarray,
    shape: tuple[int, int, int],
    checker: _PlacementChecker,
    pool: _Workers,
    job: Callable[[list[Any]], HintedJob],
) -> bool:
    """Thorough checks of ``frontier`` (ascending), each hinted by its first feasible neighbour.

    The answers of checking the cells one after the other in ascending order, where a cell found
    feasible earlier in the round can be a later cell's hint, but in parallel: a cell is checked
    as soon as its hint is known, i.e. once every neighbour before the hint's (in
    :func:`_neighbours` order) that is itself in the round has been checked and failed. Updates
    ``ok`` and ``checker.solutions``; True when a cell was found feasible.
    """
    at_start = ok.copy()
    pending = {int(i): _neighbours(int(i), shape) for i in frontier}
    in_round = set(pending)
    result: dict[int, bool] = {}
    grown = False
    while pending:
        ready: list[tuple[int, list[np.ndarray] | None]] = []
        for i, nbs in pending.items():
            hint: int | None = None
            blocked = False
            for j in nbs:
                if at_start[j]:
                    hint = j
                    break
                if j in in_round and j < i:  # checked before i in the serial order
                    if j not in result:
                        blocked = True
                        break
                    if result[j]:
                        hint = j
                        break
            if blocked:
                continue
            if hint is None:  # cannot happen: a frontier cell has a feasible neighbour at the start
                raise AssertionError(f"frontier cell {i} has no feasible neighbour")
            ready.append((i, checker.solutions[hint]))
        for i, _ in ready:
            del pending[i]
        parts = [ready[k :: pool.n] for k in range(pool.n)] if len(ready) >= INLINE_CELLS else [ready]
        jobs = [job(p) for p in parts if p]
        for answers in pool.imap(_thorough_chunk, jobs, inline=len(jobs) < 2):
            for i, sols in answers:
                result[i] = sols is not None
                if sols is not None:
                    checker.solutions[i] = sols
                    ok[i] = grown = True
    return grown


def _check_placements(
    template_name: str,
    body: BodySize,
    params: FeasibleSetParams,
    progress: ProgressFn | None,
    workers: int,
    candidates: np.ndarray | None = None,
    worker_timeout_s: float = WORKER_TIMEOUT_S,
) -> np.ndarray:
    """Coarse to fine, then the frontier, over ``candidates`` (a mask; default all).

    1. a quick IK (few restarts, hinted by the last solution) on every other cell
       in x and y; 2. the same on the remaining cells next to a feasible one of
       step 1 (feasible regions are blobs: cells whose coarse neighbours all fail
       are not checked); 3. thorough retries (more restarts, hinted by a feasible
       neighbour's solution) on failed cells next to feasible ones, until the
       set stops growing. Every step runs in ``workers`` processes, with the
       answers of running it in one (:func:`_frontier_round`). A worker silent for
       ``worker_timeout_s`` is killed and the jobs left run here (:class:`_Workers`).
    """
    n, shape = params.n_candidates, (params.n_x, params.n_y, params.n_yaw)
    ix, iy, _ = np.unravel_index(np.arange(n), shape)
    allowed = np.ones(n, dtype=bool) if candidates is None else candidates
    coarse = np.flatnonzero((ix % 2 == 0) & (iy % 2 == 0) & allowed)

    def jobs(indices: np.ndarray) -> list[Any]:
        parts = np.array_split(indices, max(1, min(40, len(indices) // 100)))
        return [(template_name, body, params, p) for p in parts if len(p)]

    def hinted(cells: list[Any]) -> HintedJob:
        return (template_name, body, params, cells)

    checker = _checker_for(template_name, body, params)  # before the pool forks: its workers inherit it
    try:
        with _Workers(workers, worker_timeout_s) as pool:
            solutions = _quick_pass(jobs(coarse), pool, progress, 0, n)
            ok_coarse = np.zeros(shape, dtype=bool)
            ok_coarse.ravel()[list(solutions)] = True
            near = np.zeros(shape, dtype=bool)  # within one cell in x and y of a feasible coarse cell
            for dx in (-1, 0, 1):
                for dy in (-1, 0, 1):
                    near |= np.roll(np.roll(ok_coarse, dx, axis=0), dy, axis=1)
            fine = np.setdiff1d(np.flatnonzero(near.ravel() & allowed), coarse)
            solutions.update(_quick_pass(jobs(fine), pool, progress, len(coarse), n))
            if progress:
                progress(n, n)
            ok = np.zeros(n, dtype=bool)
            ok[list(solutions)] = True
            checker.solutions.update(solutions)
            if not ok.any():  # many goals can all fail a quick IK by chance: seed the frontier thoroughly
                for i in coarse:
                    if checker.check(int(i), thorough=True, hint=None):
                        ok[i] = True
            tried = np.zeros(n, dtype=bool)
            for _ in range(4):
                frontier = np.flatnonzero(~ok & allowed & ~tried & _next_to(ok, shape) & checker.reachable)
                tried[frontier] = True
                if not _frontier_round(frontier, ok, shape, checker, pool, hinted):
                    break
    finally:
        _CHECKERS.clear()
    return ok


def feasible_set(
    template_name: str,
    body: BodySize,
    params: FeasibleSetParams | None = None,
    *,
    use_cache: bool = True,
    show_progress: bool = True,
) -> FeasibleSet:
    """P for a template and body size: from the disk cache, or built (with a progress bar) and cached."""
    if not (0.3 <= body.height_m <= 2.5):
        raise InvalidInputError(f"body height must be in [0.3, 2.5] m; got {body.height_m}")
    params = params or FeasibleSetParams()
    key = set_key(_template_text(template_name), body, params)
    path = cache_dir() / "feasible" / f"{Path(template_name).stem}-{key}.npz"  # a name or a file
    if use_cache and path.is_file():
        try:
            return FeasibleSet.load(path)
        except (OSError, ValueError, KeyError):
            pass  # a corrupt cache entry is rebuilt
    progress: ProgressFn | None = None
    close: Callable[[], None] = _no_bar
    if show_progress:
        progress, close = _tqdm_progress(
            params.n_candidates, f"feasible set {template_name} {body.height_m} m"
        )
    try:
        fs = build_feasible_set(template_name, body, params, progress)
    finally:
        close()
    if use_cache:
        fs.save(path)
    return fs


def estimate_body_size(frame_world: SkeletonFrame) -> BodySize:
    """Height (binned) and posture of a tracked person from one world-frame skeleton frame
    (:func:`estimate_height`)."""
    height, seated = estimate_height(frame_world)
    return BodySize.binned(height, seated)


def estimate_height(frame_world: SkeletonFrame) -> tuple[float, bool]:
    """Height [m] (not binned) and whether seated, of a tracked person from one world frame.

    Seated when the thighs are closer to horizontal than vertical; height from
    the head joint's height (standing) or from the trunk's length (seated),
    with the ratios of ``app.body.person``.
    """

    j = frame_world.as_dict()
    hip = (j["left_hip"] + j["right_hip"]) / 2.0
    knee = (j["left_knee"] + j["right_knee"]) / 2.0
    thigh = knee - hip
    seated = bool(abs(thigh[2]) < np.linalg.norm(thigh[:2]))
    if seated:
        height = (j["head"][2] - hip[2]) / (person_ratios.HEAD_CENTRE - person_ratios.HIP)
    else:
        height = j["head"][2] / person_ratios.HEAD_CENTRE
    return float(np.clip(height, 1.0, 2.3)), seated
