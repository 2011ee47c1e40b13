"""``python -m app bench vision``: per-frame pipeline and occupancy-grid times.

Fixed, seeded inputs (no data files needed). Times are CPU time of this
process (``time.process_time``): the machine may be shared, and wall time
would count other people's work.

- ``frames_per_s``: frames per second of validate -> world -> body parts ->
  stop detection -> one expectation check, on one core, for 3,000 wire-format
  frames (camera space, 30 Hz, 3 mm joint noise) of a person who stands,
  steps back 0.3 m, and raises the right arm. Best of 3 passes (the machine
  is shared: the best pass is the least disturbed one); the median is beside it.
- ``skeleton_grid_ms``: median time of ``skeleton_grid`` (capsules, 5 cm
  margin, 2 cm voxels) of a standing person; ``seated_grid_ms`` adds the
  wheelchair's boxes.
- ``depth_grid_ms``: median time of ``depth_grid`` (clean, back-project,
  voxelise at 2 cm) of one 640x480 Kinect v1-like image (noise, dropouts,
  speckles) of a person 2 m from the camera.
"""

from __future__ import annotations

import argparse
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from app import jsonout
from app.body.capsules import capsule_body, skeleton_grid
from app.body.parts import BodyPartPose
from app.body.person import ArmPose, PersonModel, Placement, wheelchair
from app.expectation import Expectation, verify_expectation
from app.geometry import Pose
from app.skeleton import JOINT_NAMES
from app.vision.camera import CameraModel, load_camera
from app.vision.depth import DepthNoise, depth_grid, render_depth
from app.vision.pipeline import VisionPipeline


def _clock() -> float:
    """CPU seconds of this process: on a shared machine wall time would count others' work."""
    return time.process_time()


def bench_frames(camera: CameraModel, n: int, repeats: int = 3) -> dict[str, Any]:
    frames = _frames(camera, n)
    expected = [Expectation(BodyPartPose("torso", Pose(np.array([1.8, 0.0, 1.17]))), np.full(7, 0.05))]
    times, exact = [], 0
    for _ in range(repeats):
        pipeline = VisionPipeline(camera)
        start = _clock()
        for f in frames:
            upd = pipeline.process(f)
            assert upd.body is not None  # every frame is accepted (checked below)
            verify_expectation(expected, upd.body)
        times.append(_clock() - start)
        assert pipeline.accepted == n, pipeline.rejected
        exact = pipeline.stop.exact_checks
    return {
        "frames_per_s": round(n / min(times), 1),
        "frames_per_s_median": round(n / float(np.median(times)), 1),
        "frame_us": round(min(times) / n * 1e6, 1),
        "exact_stop_checks_per_frame": round(exact / n, 3),
    }


def _frames(camera: CameraModel, n: int) -> list[dict[str, Any]]:
    """Wire-format frames: stand 2 s, step back 0.3 m over 1 s, raise the right arm, repeat."""
    person = PersonModel(1.75)
    rng = np.random.default_rng(7)
    out = []
    for k in range(n):
        t = k / 30.0
        phase = t % 8.0
        x = 1.5 + 0.3 * min(max(phase - 2.0, 0.0), 1.0)
        lift = 1.4 * min(max(phase - 4.0, 0.0), 1.0) * (1.0 if phase < 7.0 else 0.0)
        world = person.skeleton(Placement(x, 0.0, 0.0), right_arm=ArmPose(flexion=lift, elbow=0.3))
        cam = camera.to_camera_points(world) + rng.normal(0.0, 0.003, (15, 3))
        joints = {name: cam[i].tolist() for i, name in enumerate(JOINT_NAMES)}
        out.append({"t": t, "frame": "camera", "units": "m", "joints": joints})
    return out


def _median_ms(fn: Callable[[], object], repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        start = _clock()
        fn()
        times.append(_clock() - start)
    return round(float(np.median(times)) * 1000.0, 3)


def bench_grids(camera: CameraModel, repeats: int) -> dict[str, Any]:
    standing = PersonModel(1.75).skeleton(Placement(1.5, 0.0, 0.0))
    place = Placement(1.2, 0.0, 0.0)
    seated = PersonModel(1.75, seated=True).skeleton(place)
    chair = wheelchair().boxes
    person = PersonModel(1.75).skeleton(Placement(2.0, 0.1, 0.2), right_arm=ArmPose(flexion=1.2))
    image = render_depth(camera, capsule_body(person, margin=0.0), noise=DepthNoise(), seed=3)
    return {
        "skeleton_grid_ms": _median_ms(lambda: skeleton_grid(standing), repeats),
        "skeleton_grid_voxels": len(skeleton_grid(standing)),
        "seated_grid_ms": _median_ms(lambda: skeleton_grid(seated, boxes=chair, box_frame=place), repeats),
        "depth_grid_ms": _median_ms(lambda: depth_grid(camera, image), max(5, repeats // 4)),
        "depth_grid_voxels": len(depth_grid(camera, image)),
        "depth_pixels": int((image > 0).sum()),
    }


def run(quick: bool = False) -> dict[str, Any]:
    camera = load_camera()
    result = {**bench_frames(camera, 600 if quick else 3000), **bench_grids(camera, 20 if quick else 200)}
    result["quick"] = quick
    return result


def main(args: argparse.Namespace) -> int:
    result = run(bool(getattr(args, "quick", False)))
    if getattr(args, "json", False):
        print(jsonout.dumps(result))
        return 0
    r = result
    print(f"vision pipeline: {r['frames_per_s']:,.0f} frames/s (median pass {r['frames_per_s_median']:,.0f})")
    print(f"  {r['frame_us']} us per frame; exact stop checks per frame {r['exact_stop_checks_per_frame']}")
    print(f"skeleton -> grid at 2 cm: {r['skeleton_grid_ms']} ms ({r['skeleton_grid_voxels']} voxels)")
    print(f"  seated with wheelchair: {r['seated_grid_ms']} ms")
    print(f"depth image -> grid: {r['depth_grid_ms']} ms ({r['depth_grid_voxels']} voxels)")
    return 0 if math.isfinite(result["frames_per_s"]) else 1
