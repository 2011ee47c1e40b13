"""Collision model of one Baxter arm: self-collision, the person's occupancy grid, primitives.

The arm moves; everything else is fixed while it does: the torso, pedestal and
head (head_pan neutral), the other arm at ``other_arm_q``, the person (a coal
octree of the occupancy grid's surface voxels, :mod:`app.robot.octree`) and
optional primitives (a table, a wheelchair) given in world. The moving
gripper's six finger parts are one bounding box (``collision_pairs``). Only
pairs whose relative placement changes when the arm moves are checked: arm
object vs fixed object, and arm object vs arm object on different joints where
the SRDF (``baxter_manipulation.srdf``) does not disable the pair.

Checking runs in C++: pinocchio's ``BroadPhaseManager`` over coal's
``NaiveCollisionManager`` (every pair of object AABBs compared, then the
narrowphase for the registered, active pairs whose boxes overlap), called
with a reused callback. With 37 objects, 12 of them moving, the all-pairs box
test is cheaper than maintaining AABB trees: ~9-12 us a check against ~17-20
us for pinocchio's ``TreeBroadPhaseManager`` (one tree per joint), even when
that one is looped in C++ (``computeCollisionsInParallel``). The broadphase
only filters: the answers are those of checking every pair exactly (tests
compare them). ``pin.computeCollisions(model, data, manager, q)`` would add
~15 us of overload resolution, hence the longer form below.

Batches (:meth:`CollisionChecker.first_invalid`, the dense segment check) first
prove, in compiled code (:mod:`app.robot.batch_proofs`, ~1 us a configuration)
from spheres covering the arm (:mod:`app.robot.arm_spheres`), which
configurations keep every arm object that may touch the person above the
person's grid (:mod:`app.robot.above_person`) and which keep the whole arm
clear of the other arm's box and of the head's. Those are checked in a scene
without the parts they are proven clear of (:mod:`app.robot.light_scenes`;
~4-5 us instead of ~9), the others in the full scene. The answers are the
same (tests compare every proof with coal's answer, pair by pair).

The model lives in the URDF's base frame; world inputs are mapped with
``T_world_base``. The occupancy grid is already inflated by its builder (the
safety margin): nothing is added here. The person's octree is one geometry
object whose geometry is swapped by :meth:`CollisionChecker.set_environment`
(pinocchio re-reads the pointer on every query) and whose placement is moved
by :meth:`CollisionChecker.set_environment_pose`: neither rebuilds the model.
A checker holds mutable pinocchio data: use one per thread or process.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import coal
import numpy as np
import pinocchio as pin

from app.arms import check_arm
from app.body.occupancy import OccupancyGrid
from app.errors import InvalidInputError
from app.geometry import Pose
from app.robot.above_person import Heightmap
from app.robot.arm_spheres import ArmSpheres, world_box
from app.robot.batch_fk import chain_arrays
from app.robot.batch_proofs import scene_indices
from app.robot.collision_pairs import arm_collision_geometry, fingers_name
from app.robot.light_scenes import Scene, light_scenes
from app.robot.model import BaxterModel
from app.robot.octree import lattice_offset, make_octree, surface_voxels

PERSON = "person"  # name of the occupancy grid's object in collision reports
GRID_FRAMES = ("world", "person")
_FAR = pin.SE3(np.eye(3), np.array([0.0, 0.0, -1e3]))  # where the placeholder octree waits
PROOF_MIN_BATCH = 4  # smaller batches skip the proofs (a call costs ~10 us) and use the full scene
PROOF_FIRST_CHUNK = 32  # rows of a batch proven at once: 32 first, then 4x as many each time
HEAD_PARTS = ("collision_head_link", "head", "screen", "sonar_ring")  # fixed objects of the "head" group
_NO_MAP = np.full((1, 1), -np.inf)  # the height map's stand-in without a person


def gripper_touch_links(arm: str) -> tuple[str, ...]:
    """The gripper's base and fingers: what holds a garment and may touch the person at a goal."""
    a = check_arm(arm)
    return (f"{a}_gripper_base_link_0", fingers_name(a))


def _se3(pose: Pose) -> pin.SE3:
    return pin.SE3(pin.Quaternion(np.asarray(pose.quat)).matrix(), np.asarray(pose.position))


class CollisionChecker:
    """Validity of configurations of one arm: joint limits, self-collision, environment."""

    def __init__(self, baxter: BaxterModel, arm: str, other_arm_q: np.ndarray | None = None):
        self.baxter = baxter
        self.arm_name = check_arm(arm)
        self.arm = baxter.arm(arm)
        self.other_arm = "left" if arm == "right" else "right"
        self.lower = self.arm.lower.copy()  # [rad]
        self.upper = self.arm.upper.copy()  # [rad]
        self._mid = 0.5 * (self.lower + self.upper)
        self._half = 0.5 * (self.upper - self.lower)
        self.checks = 0
        """Number of :meth:`is_valid` calls so far."""
        self.contact_first = False
        """:meth:`is_valid` asks first about the pair that collided in its last refusal (-1: none):
        for a caller whose next configurations are near it, as the IK's retries along the elbow's
        swivel, where the gripper (often in the person) barely moves. The same answers: a pair
        in contact makes the configuration invalid whatever else does."""
        self._contact = -1
        self._M_base_world = _se3(baxter.T_world_base).inverse()
        self._octree: coal.OcTree | None = None
        self._heightmap: Heightmap | None = None
        self._R_oct_base, self._t_oct_base = np.eye(3), np.zeros(3)  # base frame -> octree frame
        self._placeholder = make_octree(np.zeros((1, 3)), 0.02)
        self._grid_offset = np.zeros(3)  # [m] octree frame in the grid frame
        self._M_grid_octree = pin.SE3(np.eye(3), self._grid_offset)
        self._same_frame_as: tuple[coal.OcTree, coal.OcTree] | None = None  # see set_environment_pose_from
        self._T_world_grid = Pose()
        self._touch: frozenset[str] = frozenset()
        self._boxes: list[tuple[pin.SE3, np.ndarray]] = []
        self._spheres: list[tuple[pin.SE3, float]] = []
        self.set_other_arm(baxter.config.home[self.other_arm] if other_arm_q is None else other_arm_q)

    # --- the scene ----------------------------------------------------------------------------

    def set_other_arm(self, q: np.ndarray) -> None:
        """Fix the other arm at q (7,) [rad] and rebuild the collision model (milliseconds)."""
        q = self._check_q(q, f"{self.other_arm} arm configuration")
        built = arm_collision_geometry(self.baxter, self.arm_name, q)
        self.model, self._robot_geom, self._robot_pairs = built
        self.data = self.model.createData()
        self.other_arm_q = q
        self._rebuild()

    def set_environment(
        self, grid: OccupancyGrid | None, T_world_grid: Pose | None = None, *, keep_interior: bool = False
    ) -> None:
        """Replace the person's occupancy grid (None or an empty grid: no person).

        ``T_world_grid`` places the grid's points in world: required for a grid in
        the ``"person"`` frame, identity by default for a ``"world"`` grid. Only
        the grid's surface voxels go into the octree (:func:`surface_voxels`)
        unless ``keep_interior``.
        """
        if grid is not None and not isinstance(grid, OccupancyGrid):
            raise InvalidInputError(f"environment: OccupancyGrid or None expected, not {type(grid).__name__}")
        if T_world_grid is not None and not isinstance(T_world_grid, Pose):
            raise InvalidInputError(f"T_world_grid must be a Pose; got {type(T_world_grid).__name__}")
        if grid is not None and grid.frame not in GRID_FRAMES:
            raise InvalidInputError(f"occupancy grid frame {grid.frame!r} is unknown (valid: world, person)")
        if grid is not None and grid.frame == "person" and T_world_grid is None:
            raise InvalidInputError("a grid in the 'person' frame needs T_world_grid (its world placement)")
        self._T_world_grid = T_world_grid or Pose()
        self._same_frame_as = None
        if grid is None or grid.is_empty:
            self._octree = self._heightmap = None
        else:
            pts = grid.points if keep_interior else surface_voxels(grid.points, grid.resolution)
            self._grid_offset = lattice_offset(pts, grid.resolution)
            self._M_grid_octree = pin.SE3(np.eye(3), self._grid_offset)
            self._octree = make_octree(pts - self._grid_offset, grid.resolution)
            self._heightmap = Heightmap(pts - self._grid_offset, grid.resolution, self._max_sphere)
        person = self.geom.geometryObjects[self._person]
        person.geometry = self._octree if self._octree is not None else self._placeholder
        self._place_person()
        self._apply_active_pairs()
        # Let the broadphase drop the old octree now (freeing ~30k nodes takes ~1-2 ms),
        # not inside the next is_valid.
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.geom_data, self.arm.home)
        self._manager.update(False)

    def set_environment_pose(self, T_world_grid: Pose) -> None:
        """Move the current grid rigidly to ``T_world_grid`` (no rebuild: microseconds)."""
        if not isinstance(T_world_grid, Pose):
            raise InvalidInputError(f"T_world_grid must be a Pose; got {type(T_world_grid).__name__}")
        self._T_world_grid = T_world_grid
        self._place_person()

    def set_environment_pose_from(self, other: CollisionChecker) -> None:
        """Move the grid to where ``other`` (the other arm's checker, say) has its own: the same
        as ``set_environment_pose(other's pose)``, copied instead of computed again when both
        checkers hold the same grid (octrees of equal offset) on the same robot base."""
        known = self._same_frame_as
        if known is None or known[0] is not other._octree or known[1] is not self._octree:
            same = (
                self._octree is not None
                and other._octree is not None
                and np.array_equal(self._grid_offset, other._grid_offset)
                and self._M_base_world.isApprox(other._M_base_world, 0.0)
            )
            if not same:
                self.set_environment_pose(other._T_world_grid)
                return
            self._same_frame_as = (other._octree, self._octree)
        self._T_world_grid = other._T_world_grid
        placement = other.geom.geometryObjects[other._person].placement
        self.geom.geometryObjects[self._person].placement = placement
        self._R_oct_base, self._t_oct_base = other._R_oct_base, other._t_oct_base

    def set_primitives(
        self,
        boxes: Sequence[tuple[Pose, np.ndarray]] = (),
        spheres: Sequence[tuple[np.ndarray, float]] = (),
    ) -> None:
        """Replace the fixed primitives: boxes (T_world_box, half extents (3,) [m]), spheres (centre, r)."""
        parsed_boxes: list[tuple[pin.SE3, np.ndarray]] = []
        for k, item in enumerate(boxes):
            try:
                pose, half_raw = item
                half = np.asarray(half_raw, dtype=float)
            except (TypeError, ValueError):
                raise InvalidInputError(f"box {k} must be (Pose, half_extents (3,)); got {item!r}") from None
            if not isinstance(pose, Pose) or half.shape != (3,) or not np.all(np.isfinite(half) & (half > 0)):
                raise InvalidInputError(f"box {k} needs a Pose and 3 positive half extents [m]; got {item!r}")
            parsed_boxes.append((self._M_base_world * _se3(pose), half))
        parsed_spheres: list[tuple[pin.SE3, float]] = []
        for k, sphere in enumerate(spheres):
            try:
                centre_raw, radius_raw = sphere
                centre, radius = np.asarray(centre_raw, dtype=float), float(radius_raw)
            except (TypeError, ValueError):
                raise InvalidInputError(f"sphere {k} must be (centre (3,), radius); got {sphere!r}") from None
            bad_radius = not (np.isfinite(radius) and radius > 0)
            if centre.shape != (3,) or not np.isfinite(centre).all() or bad_radius:
                raise InvalidInputError(
                    f"sphere {k} needs a finite centre (3,), a radius > 0; got {sphere!r}"
                )
            parsed_spheres.append((self._M_base_world * pin.SE3(np.eye(3), centre), radius))
        self._boxes, self._spheres = parsed_boxes, parsed_spheres
        self._rebuild()

    def set_touch_links(self, names: Iterable[str]) -> None:
        """Arm objects allowed to touch the person's grid (e.g. the gripper putting a hat on).

        Their pairs with the grid are switched off (self-collision and primitives
        stay checked). ``()`` checks everything again.
        """
        names = frozenset(names)
        unknown = names - {self.geom.geometryObjects[i].name for i in self._moving}
        if unknown:
            valid = sorted(self.geom.geometryObjects[i].name for i in self._moving)
            raise InvalidInputError(f"unknown arm objects {sorted(unknown)} (valid: {', '.join(valid)})")
        self._touch = names
        self._apply_active_pairs()

    @property
    def arm_objects(self) -> tuple[str, ...]:
        """Names of the arm's collision objects (for :meth:`set_touch_links`)."""
        return tuple(self.geom.geometryObjects[i].name for i in self._moving)

    def _person_placement(self) -> pin.SE3:
        if self._octree is None:
            return _FAR
        return self._M_base_world * _se3(self._T_world_grid) * self._M_grid_octree

    def _place_person(self) -> None:
        M = self._person_placement()
        self.geom.geometryObjects[self._person].placement = M
        M_oct_base = M.inverse()
        self._R_oct_base, self._t_oct_base = M_oct_base.rotation.copy(), M_oct_base.translation.copy()

    def _rebuild(self) -> None:
        """Geometry model = robot objects + person + primitives; fresh data, broadphase, callback."""
        g = pin.GeometryModel()
        for go in self._robot_geom.geometryObjects:
            g.addGeometryObject(go)
        self._moving = [i for i, go in enumerate(g.geometryObjects) if go.parentJoint != 0]
        tree = self._octree if self._octree is not None else self._placeholder
        self._person = g.addGeometryObject(pin.GeometryObject(PERSON, 0, _FAR, tree))
        env = [self._person]
        for k, (M, half) in enumerate(self._boxes):
            env.append(g.addGeometryObject(pin.GeometryObject(f"box_{k}", 0, M, coal.Box(*(2 * half)))))
        for k, (M, r) in enumerate(self._spheres):
            env.append(g.addGeometryObject(pin.GeometryObject(f"sphere_{k}", 0, M, coal.Sphere(r))))
        pairs = self._robot_pairs + [(i, e) for e in env for i in self._moving]
        for i, j in pairs:
            g.addCollisionPair(pin.CollisionPair(i, j))
        n_robot = len(self._robot_pairs)
        self._person_pairs = [k for k in range(n_robot, len(pairs)) if pairs[k][1] == self._person]
        self._env_pairs = list(range(n_robot, len(pairs)))
        self.geom = g
        self.geom_data = pin.GeometryData(g)
        self._place_person()
        full = Scene.of(self.model, g, self.geom_data)
        self._manager, self._callback = full.manager, full.callback
        # Groups of fixed objects a whole configuration may be proven clear of, with their boxes.
        names = [go.name for go in g.geometryObjects]
        other = (f"{self.other_arm}_", f"{self.other_arm[0]}_gripper")
        groups = [
            [k for k in range(len(names)) if k not in self._moving and names[k].startswith(prefixes)]
            for prefixes in (other, HEAD_PARTS)
        ]
        groups = [members for members in groups if members]
        corners = [
            zip(*(world_box(g.geometryObjects[k]) for k in members), strict=True) for members in groups
        ]
        boxes = [(np.min(lo, axis=0), np.max(hi, axis=0)) for lo, hi in corners]
        self._box_lo = np.array([lo for lo, _ in boxes]).reshape(-1, 3)
        self._box_hi = np.array([hi for _, hi in boxes]).reshape(-1, 3)
        # Scene 0 is the full one; 1 + mask: without the person and the groups set in mask.
        self._scenes = [full, *light_scenes(self.model, g, self._person, groups)]
        self._arm_spheres = ArmSpheres([g.geometryObjects[i] for i in self._moving])
        self._chain = chain_arrays(self.model)
        self._max_sphere = float(self._arm_spheres.radii.max())
        self._apply_active_pairs()
        self.scenes_for(np.zeros((1, 7)))  # loads the compiled kernel now, not inside a timed request

    def _apply_active_pairs(self) -> None:
        self._contact = -1  # it may be inactive now
        gd, objs, pairs = self.geom_data, self.geom.geometryObjects, self.geom.collisionPairs
        for k in self._person_pairs:
            active = self._octree is not None and objs[pairs[k].first].name not in self._touch
            if active:
                gd.activateCollisionPair(k)
            else:
                gd.deactivateCollisionPair(k)
        # The spheres that must be above the person for a configuration to skip the person's pairs.
        touching = [k for k, i in enumerate(self._moving) if objs[i].name in self._touch]
        self._person_spheres = ~np.isin(self._arm_spheres.owner, touching)

    @property
    def arm_spheres(self) -> ArmSpheres:
        """Spheres covering the moving arm's objects (every point of the arm lies in one)."""
        return self._arm_spheres

    # --- queries ------------------------------------------------------------------------------

    def _check_q(self, q: np.ndarray, what: str = "arm configuration") -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (7,):
            raise InvalidInputError(f"{what} needs 7 joint values (s0..w2), not shape {q.shape}")
        if not np.all(np.isfinite(q)):
            raise InvalidInputError(f"{what} must be finite; got {q!r}")
        return q

    def within_limits(self, q: np.ndarray) -> bool:
        return bool((abs(np.asarray(q, dtype=float) - self._mid) <= self._half).all())

    def is_valid(self, q: np.ndarray) -> bool:
        """Within joint limits and free of self- and environment collision. The planner's hot path."""
        self.checks += 1
        if type(q) is not np.ndarray or q.shape != (7,) or q.dtype != np.float64:
            q = self._check_q(q)
        if not (abs(q - self._mid) <= self._half).all():
            if not np.isfinite(q).all():
                self._check_q(q)
            return False
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.geom_data, q)
        if self._contact >= 0 and pin.computeCollision(self.geom, self.geom_data, self._contact):
            return False
        self._manager.update(False)
        self._manager.collide(self._callback)
        if self._callback.collision:
            if self.contact_first:
                self._contact = self._callback.collisionPairIndex
            return False
        self._contact = -1
        return True

    def first_invalid(self, Q: np.ndarray) -> int:
        """Index of the first row of Q (N, 7) [rad] that :meth:`is_valid` would refuse, -1 if none.

        The same answers as :meth:`is_valid`, rows in order, stopping at the first invalid one:
        joint limits, then the broadphase, in the scene :meth:`scenes_for` allows for the row
        (without the parts proven clear; batches of ``PROOF_MIN_BATCH`` rows or more).
        :attr:`checks` counts the rows checked.
        """
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != 7:
            raise InvalidInputError(f"configurations need shape (N, 7) (s0..w2), not {Q.shape}")
        if not np.isfinite(Q).all():
            raise InvalidInputError("configurations must be finite (NaN or inf found)")
        outside = np.flatnonzero(~(np.abs(Q - self._mid) <= self._half).all(axis=1))
        n = int(outside[0]) if len(outside) else len(Q)
        model, data, place = self.model, self.data, pin.updateGeometryPlacements
        scenes = [(sc.geom, sc.data, sc.manager, sc.callback) for sc in self._scenes]
        start, chunk = 0, PROOF_FIRST_CHUNK
        while start < n:  # in growing chunks: a batch that fails early pays little for the proofs
            end = min(n, start + chunk)
            rows = Q[start:end]
            which = self.scenes_for(rows).tolist() if len(rows) >= PROOF_MIN_BATCH else [0] * len(rows)
            for i, q in enumerate(rows):
                geom, gd, manager, callback = scenes[which[i]]
                place(model, data, geom, gd, q)
                manager.update(False)
                manager.collide(callback)
                if callback.collision:
                    n = start + i
                    break
            start, chunk = end, 4 * chunk
        self.checks += min(n + 1, len(Q))
        return n if n < len(Q) else -1

    def scenes_for(self, Q: np.ndarray) -> np.ndarray:
        """(N,) which scene may check each row of Q (N, 7): 0 the full one, else 1 + group mask.

        Row i gets scene 1 + m when the arm is proven clear of the person's grid (above it:
        :mod:`app.robot.above_person`; always so without a person) and of the groups whose
        bits are set in m (the other arm, the head: every sphere outside the group's box); 0
        when nothing is proven about the person.
        :mod:`app.robot.batch_proofs` has the kernel.
        """
        Q = np.ascontiguousarray(Q, dtype=float)
        if not Q.flags.writeable:  # the kernel is compiled for writable arrays only
            Q = Q.copy()
        out = np.empty(len(Q), dtype=np.int64)
        hm = self._heightmap if self._octree is not None else None
        top, origin, inv = (_NO_MAP, np.zeros(2), 1.0) if hm is None else (hm.top, hm.origin, 1.0 / hm.res)
        s = self._arm_spheres
        scene_indices(
            Q, *self._chain, s.joint, s.local, s.radii, self._person_spheres, hm is not None,
            self._R_oct_base, self._t_oct_base, top, origin, inv, self._box_lo, self._box_hi, out,
        )  # fmt: skip
        return out

    def collisions(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Every colliding pair (names) at q; the person's grid is named ``"person"``."""
        q = self._check_q(q)
        pin.computeCollisions(self.model, self.data, self.geom, self.geom_data, q, False)
        names = [go.name for go in self.geom.geometryObjects]
        return [
            (names[cp.first], names[cp.second])
            for k, cp in enumerate(self.geom.collisionPairs)
            if self.geom_data.activeCollisionPairs[k] and self.geom_data.collisionResults[k].isCollision()
        ]

    def clearance(self, q: np.ndarray) -> float:
        """Smallest distance [m] from any arm object to the person's grid (inf without a person).

        Touch links count too: this is for a safety monitor, not for validity.
        """
        q = self._check_q(q)
        if self._octree is None:
            return float("inf")
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.geom_data, q)
        g, gd = self.geom, self.geom_data
        return float(min(pin.computeDistance(g, gd, k).min_distance for k in self._person_pairs))
