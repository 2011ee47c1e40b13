"""The collision scene without the parts a configuration is proven clear of: the checker's fast path.

A broadphase check costs about in proportion to the objects in the scene:
pinocchio's manager places every object and compares every pair of boxes at
every check (Baxter with the person: 37 objects, ~9 us; without the person and
the other arm: 19, ~5 us). For a configuration that the collision checker has
proven, in numpy, to be clear of the person (:mod:`app.robot.above_person`) and
of whole groups of fixed robot parts (:func:`app.robot.arm_spheres.outside_box`),
those objects can be left out: the answer is the same, since none of their
pairs can collide. This module builds the scene without the person and
without each subset of the groups, once per scene change.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import pinocchio as pin


@dataclass(frozen=True)
class Scene:
    """A geometry model with its data, naive broadphase and first-collision callback."""

    geom: pin.GeometryModel
    data: pin.GeometryData
    manager: pin.BroadPhaseManager_NaiveCollisionManager
    """pinocchio's broadphase over the scene's pairs (pinocchio has no types: Any)."""
    callback: pin.CollisionCallBackDefault

    @staticmethod
    def of(model: pin.Model, geom: pin.GeometryModel, data: pin.GeometryData | None = None) -> Scene:
        """The scene of ``geom`` (fresh data unless given); no contacts computed, no security margin."""
        data = pin.GeometryData(geom) if data is None else data
        for req in data.collisionRequests:
            req.enable_contact = False
            req.num_max_contacts = 1
            req.security_margin = 0.0
        manager = pin.BroadPhaseManager_NaiveCollisionManager(model, geom, data)
        return Scene(geom, data, manager, pin.CollisionCallBackDefault(geom, data, True))


def scene_without(model: pin.Model, geom: pin.GeometryModel, drop: set[int]) -> Scene:
    """The scene of ``geom`` without the objects ``drop`` (indices) and their pairs; every pair active."""
    keep = [k for k in range(len(geom.geometryObjects)) if k not in drop]
    index = {k: n for n, k in enumerate(keep)}
    light = pin.GeometryModel()
    for k in keep:
        light.addGeometryObject(geom.geometryObjects[k])
    for cp in geom.collisionPairs:
        if cp.first in index and cp.second in index:
            light.addCollisionPair(pin.CollisionPair(index[cp.first], index[cp.second]))
    return Scene.of(model, light)


def light_scenes(
    model: pin.Model, geom: pin.GeometryModel, person: int, groups: Sequence[Sequence[int]]
) -> list[Scene]:
    """Scenes without the person, one per subset of ``groups`` (scene ``mask`` lacks groups with bit set)."""
    scenes = []
    for mask in range(1 << len(groups)):
        drop = {person}.union(*(set(g) for i, g in enumerate(groups) if mask >> i & 1))
        scenes.append(scene_without(model, geom, drop))
    return scenes
