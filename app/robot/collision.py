"""Collision model of one Baxter arm: self-collision and the person's occupancy grid.

The arm moves; everything else is fixed while it does: the torso, pedestal and
head (head_pan neutral), the other arm at ``other_arm_q``, the person (a coal
octree built from the occupancy grid's voxel centres) and optional primitives
(a table, a wheelchair) in world. Only the pairs whose relative placement can
change when the arm moves are checked: arm link vs fixed object, and arm link
vs arm link where the SRDF (``baxter_manipulation.srdf``) does not disable the
pair. Checking runs entirely in C++: pinocchio's ``TreeBroadPhaseManager``
(one dynamic AABB tree per joint, trees collided pairwise, so rigidly attached
objects are never tested against each other).

The occupancy grid is already inflated by its builder (the safety margin):
this module adds none.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from app.body.occupancy import OccupancyGrid
from app.errors import InvalidInputError
from app.geometry import Pose
from app.robot.model import BaxterModel, check_arm

PERSON = "person"  # name of the occupancy-grid object in collision reports
GRID_FRAMES = ("world", "person")


_ALLOWED_PAIRS: weakref.WeakKeyDictionary[BaxterModel, frozenset[tuple[str, str]]] = (
    weakref.WeakKeyDictionary()
)


def _allowed_pairs(baxter: BaxterModel) -> frozenset[tuple[str, str]]:
    """Name pairs of the full robot left after the SRDF's disabled pairs are removed."""
    if baxter not in _ALLOWED_PAIRS:
        geom = pin.GeometryModel()
        for go in baxter.collision_model.geometryObjects:
            geom.addGeometryObject(go)
        geom.addAllCollisionPairs()
        pin.removeCollisionPairs(baxter.model, geom, str(baxter.assets.srdf))
        names = [go.name for go in geom.geometryObjects]
        pairs = frozenset((names[cp.first], names[cp.second]) for cp in geom.collisionPairs)
        _ALLOWED_PAIRS[baxter] = pairs | frozenset((b, a) for a, b in pairs)
    return _ALLOWED_PAIRS[baxter]


def _se3(pose: Pose) -> pin.SE3:
    return pin.SE3(pin.Quaternion(np.asarray(pose.quat)).matrix(), np.asarray(pose.position))


def _lattice_offset(points: np.ndarray, resolution: float) -> np.ndarray:
    """Shift that puts lattice-aligned voxel centres on the octree's own voxel centres.

    coal/octomap voxels are centred at (k + 1/2) * resolution; grid builders may
    use centres at k * resolution. Without this shift each voxel would be
    quantised half a voxel off.
    """
    phase = np.mod(points[0], resolution)
    return phase - 0.5 * resolution


class CollisionChecker:
    """Validity of configurations of one arm: joint limits, self-collision, environment."""

    def __init__(self, baxter: BaxterModel, arm: str, other_arm_q: np.ndarray | None = None):
        self.baxter = baxter
        self.arm_name = check_arm(arm)
        self.arm = baxter.arm(arm)
        self.other_arm = "left" if arm == "right" else "right"
        self.lower = self.arm.lower.copy()  # [rad]
        self.upper = self.arm.upper.copy()  # [rad]
        self.checks = 0
        """Number of :meth:`is_valid` calls so far."""
        self._octree: coal.OcTree | None = None
        self._grid_offset = np.zeros(3)  # [m] octree frame relative to the grid frame
        self._T_world_grid = Pose()
        self._boxes: list[tuple[pin.SE3, np.ndarray]] = []
        self._spheres: list[tuple[np.ndarray, float]] = []
        self.set_other_arm(baxter.config.home[self.other_arm] if other_arm_q is None else other_arm_q)

    # --- building -----------------------------------------------------------------------------

    def set_other_arm(self, q: np.ndarray) -> None:
        """Fix the other arm at q (7,) [rad] and rebuild the robot's collision model."""
        q = self._check_q(q, f"{self.other_arm} arm configuration")
        b = self.baxter
        full_q = b.full_configuration({self.other_arm: q})
        keep = {b.model.getJointId(n) for n in self.arm.joint_names}
        lock = [j for j in range(1, b.model.njoints) if j not in keep]
        self.model, self._robot_geom = pin.buildReducedModel(b.model, b.collision_model, lock, full_q)
        self.data = self.model.createData()
        self.other_arm_q = q
        names = [go.name for go in self._robot_geom.geometryObjects]
        self._moving = [i for i, go in enumerate(self._robot_geom.geometryObjects) if go.parentJoint != 0]
        allowed = _allowed_pairs(b)
        moving = set(self._moving)
        self._robot_pairs = [
            (i, j)
            for i in range(len(names))
            for j in range(i + 1, len(names))
            if (i in moving or j in moving)
            and self._robot_geom.geometryObjects[i].parentJoint
            != self._robot_geom.geometryObjects[j].parentJoint
            and (names[i], names[j]) in allowed
        ]
        self._rebuild()

    def set_environment(self, grid: OccupancyGrid | None, T_world_grid: Pose | None = None) -> None:
        """Replace the person's occupancy grid (None or an empty grid: no person).

        ``T_world_grid`` places the grid's points in world; required for a grid in
        the ``"person"`` frame, identity by default for a ``"world"`` grid.
        """
        if grid is not None and not isinstance(grid, OccupancyGrid):
            raise InvalidInputError(
                f"environment must be an OccupancyGrid or None; got {type(grid).__name__}"
            )
        if T_world_grid is not None and not isinstance(T_world_grid, Pose):
            raise InvalidInputError(f"T_world_grid must be a Pose; got {type(T_world_grid).__name__}")
        if grid is not None and grid.frame not in GRID_FRAMES:
            raise InvalidInputError(f"occupancy grid frame {grid.frame!r} is unknown (valid: world, person)")
        if grid is not None and grid.frame == "person" and T_world_grid is None:
            raise InvalidInputError(
                "a grid in the 'person' frame needs T_world_grid (its placement in world)"
            )
        self._T_world_grid = T_world_grid or Pose()
        if grid is None or grid.is_empty:
            self._octree = None
        else:
            self._grid_offset = _lattice_offset(grid.points, grid.resolution)
            self._octree = coal.makeOctree(
                np.ascontiguousarray(grid.points - self._grid_offset), grid.resolution
            )
        self._rebuild()

    def set_environment_pose(self, T_world_grid: Pose) -> None:
        """Move the current grid rigidly (no rebuild: microseconds)."""
        if not isinstance(T_world_grid, Pose):
            raise InvalidInputError(f"T_world_grid must be a Pose; got {type(T_world_grid).__name__}")
        self._T_world_grid = T_world_grid
        if self._octree is not None:
            self.geom.geometryObjects[self._person_index].placement = self._person_placement()

    def set_primitives(
        self,
        boxes: Sequence[tuple[Pose, np.ndarray]] = (),
        spheres: Sequence[tuple[np.ndarray, float]] = (),
    ) -> None:
        """Replace the fixed primitives: boxes (T_world_box, half extents (3,) [m]), spheres (centre, r)."""
        parsed_boxes = []
        for k, item in enumerate(boxes):
            try:
                pose, half = item
            except (TypeError, ValueError):
                raise InvalidInputError(f"box {k} must be (Pose, half_extents)") from None
            half = np.asarray(half, dtype=float)
            if (
                not isinstance(pose, Pose)
                or half.shape != (3,)
                or not np.all(np.isfinite(half))
                or np.any(half <= 0)
            ):
                raise InvalidInputError(f"box {k} needs a Pose and 3 positive half extents [m]; got {item!r}")
            parsed_boxes.append((_se3(pose), half))
        parsed_spheres = []
        for k, item in enumerate(spheres):
            try:
                centre, radius = item
                centre, radius = np.asarray(centre, dtype=float), float(radius)
            except (TypeError, ValueError):
                raise InvalidInputError(f"sphere {k} must be (centre (3,), radius)") from None
            if (
                centre.shape != (3,)
                or not np.all(np.isfinite(centre))
                or not (np.isfinite(radius) and radius > 0)
            ):
                raise InvalidInputError(
                    f"sphere {k} needs a finite centre (3,) and a positive radius; got {item!r}"
                )
            parsed_spheres.append((centre, radius))
        self._boxes, self._spheres = parsed_boxes, parsed_spheres
        self._rebuild()

    def _person_placement(self) -> pin.SE3:
        return _se3(self._T_world_grid) * pin.SE3(np.eye(3), self._grid_offset)

    def _rebuild(self) -> None:
        """Geometry model = robot objects + environment objects; fresh data and broadphase."""
        g = pin.GeometryModel()
        for go in self._robot_geom.geometryObjects:
            g.addGeometryObject(go)
        env = []
        if self._octree is not None:
            self._person_index = g.addGeometryObject(
                pin.GeometryObject(PERSON, 0, self._person_placement(), self._octree)
            )
            env.append(self._person_index)
        for k, (M, half) in enumerate(self._boxes):
            env.append(g.addGeometryObject(pin.GeometryObject(f"box_{k}", 0, M, coal.Box(*(2 * half)))))
        for k, (c, r) in enumerate(self._spheres):
            M = pin.SE3(np.eye(3), c)
            env.append(g.addGeometryObject(pin.GeometryObject(f"sphere_{k}", 0, M, coal.Sphere(r))))
        pairs = self._robot_pairs + [(i, e) for e in env for i in self._moving]
        for i, j in pairs:
            g.addCollisionPair(pin.CollisionPair(i, j))
        self._env_pairs = list(range(len(self._robot_pairs), len(pairs)))
        self.geom = g
        self.geom_data = pin.GeometryData(g)
        for req in self.geom_data.collisionRequests:
            req.enable_contact = False
            req.num_max_contacts = 1
            req.security_margin = 0.0
        self._manager = pin.TreeBroadPhaseManager_DynamicAABBTreeCollisionManager(
            self.model, g, self.geom_data
        )

    # --- queries ------------------------------------------------------------------------------

    def _check_q(self, q: np.ndarray, what: str = "arm configuration") -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (7,):
            raise InvalidInputError(
                f"{what} must have 7 joint values (s0 s1 e0 e1 w0 w1 w2); got shape {q.shape}"
            )
        if not np.all(np.isfinite(q)):
            raise InvalidInputError(f"{what} must be finite; got {q!r}")
        return q

    def within_limits(self, q: np.ndarray) -> bool:
        return bool(np.all(q >= self.lower) and np.all(q <= self.upper))

    def is_valid(self, q: np.ndarray) -> bool:
        """Within joint limits and free of self- and environment collision. The planner's hot path."""
        self.checks += 1
        if q.shape != (7,):
            self._check_q(q)
        if not (np.all(q >= self.lower) and np.all(q <= self.upper)):
            if not np.all(np.isfinite(q)):
                self._check_q(q)
            return False
        return not pin.computeCollisions(self.model, self.data, self._manager, q, True)

    def collisions(self, q: np.ndarray) -> list[tuple[str, str]]:
        """Every colliding pair (names) at q; the person's grid is named ``"person"``."""
        q = self._check_q(q)
        pin.computeCollisions(self.model, self.data, self.geom, self.geom_data, q, False)
        out = []
        for k, cp in enumerate(self.geom.collisionPairs):
            if self.geom_data.collisionResults[k].isCollision():
                out.append(
                    (self.geom.geometryObjects[cp.first].name, self.geom.geometryObjects[cp.second].name)
                )
        return out

    def clearance(self, q: np.ndarray) -> float:
        """Smallest distance [m] between the arm and the environment (inf without one; <= 0 in contact)."""
        q = self._check_q(q)
        if not self._env_pairs:
            return float("inf")
        pin.updateGeometryPlacements(self.model, self.data, self.geom, self.geom_data, q)
        return float(
            min(pin.computeDistance(self.geom, self.geom_data, k).min_distance for k in self._env_pairs)
        )
