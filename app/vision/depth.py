"""The occupancy grid from a depth image: the path a real depth camera takes.

:func:`render_depth` draws the person (capsules and wheelchair boxes) as a
Kinect v1 sees it: 640x480, depth = the z coordinate in camera space, in
millimetres (uint16, 0 = no reading), from ``T_world_camera``, by ray casting
each capsule and box only inside its projected bounding box. Only the person
is drawn: a real pipeline would first keep the tracker's user mask (the
Kinect's per-pixel user label). :class:`DepthNoise` adds Kinect v1-like
errors: Gaussian depth noise of sigma = 1.425e-3 z^2 m (Khoshelham &
Elberink 2012, 1.4 mm at 1 m, 2 cm at 3.7 m), millimetre quantisation,
dropped pixels and random speckles.

:func:`depth_grid` turns an image into an OccupancyGrid in world: clean it
with OpenCV (3x3 median blur: removes speckles and fills pinholes; a 3x3
morphological opening of the valid mask; connected blobs under
``min_blob_px`` dropped), back-project the valid pixels (every ``stride``-th
row and column: at stride 2 and 2 m the samples are 7 mm apart, well under
a 2 cm voxel) through the camera model to world, and keep one voxel per
lattice cell (centres at integer multiples of the resolution, as the
skeleton grid's). It sees the camera-facing surface only.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from app.body.capsules import CapsuleBody
from app.body.occupancy import DEFAULT_RESOLUTION, OccupancyGrid
from app.body.person import Placement
from app.body.voxel_columns import Box
from app.errors import InvalidInputError
from app.geometry import rot_z
from app.vision.camera import CameraModel

_KERNEL = np.ones((3, 3), np.uint8)


@dataclass(frozen=True)
class DepthNoise:
    """Kinect v1-like depth errors for :func:`render_depth`."""

    sigma_per_m2: float = 1.425e-3
    """Depth noise sigma [m] per z^2 [m^2]."""
    dropout: float = 0.01
    """Fraction of the person's pixels with no reading."""
    speckles: float = 0.002
    """Fraction of all pixels given a random depth."""


def render_depth(
    camera: CameraModel,
    body: CapsuleBody | None,
    boxes: Sequence[Box] = (),
    box_frame: Placement | None = None,
    noise: DepthNoise | None = None,
    seed: int = 0,
) -> np.ndarray:
    """(height, width) uint16 depth [mm] of the capsules and boxes (world) as ``camera`` sees them."""
    depth = np.full((camera.height, camera.width), np.inf)
    R_cw = camera.T_world_camera.rotation.T
    to_cam = camera.to_camera_points
    if body is not None:
        for a, b, r in zip(to_cam(body.p0), to_cam(body.p1), body.radius, strict=True):
            hit = lambda d, a=a, b=b, r=r: _ray_capsule(d, a, b, r)  # noqa: E731
            _draw(depth, camera, np.vstack([a, b]), float(r), hit)
    yaw = box_frame.yaw if box_frame is not None else 0.0
    for centre, half in boxes:
        c_world = box_frame.to_world(np.array([centre], float))[0] if box_frame else np.asarray(centre, float)
        R_cb = R_cw @ rot_z(yaw)  # box axes in camera space
        c, h = to_cam(c_world[None])[0], np.asarray(half, float)
        hit = lambda d, c=c, h=h, R=R_cb: _ray_box(d, c, h, R)  # noqa: E731
        _draw(depth, camera, c[None], float(np.linalg.norm(h)), hit)
    if noise is not None:
        depth = _add_noise(depth, camera, noise, np.random.default_rng(seed))
    valid = np.isfinite(depth) & (depth >= camera.min_depth_m) & (depth <= camera.max_depth_m)
    return np.where(valid, np.round(depth * 1000.0), 0).astype(np.uint16)


def _draw(
    depth: np.ndarray,
    camera: CameraModel,
    centres: np.ndarray,
    radius: float,
    hit: Callable[[np.ndarray], np.ndarray],
) -> None:
    """Z-buffer ``hit(directions) -> depth`` over the pixels the bounding spheres can cover."""
    box = _pixel_box(camera, centres, radius)
    if box is None:
        return
    u0, u1, v0, v1 = box
    z = hit(camera.pixel_directions[v0:v1, u0:u1])
    np.minimum(depth[v0:v1, u0:u1], z, out=depth[v0:v1, u0:u1])


def _pixel_box(camera: CameraModel, centres: np.ndarray, radius: float) -> tuple[int, int, int, int] | None:
    """Pixel rectangle [u0, u1) x [v0, v1) covering spheres of ``radius`` at camera-space ``centres``."""
    z = centres[:, 2]
    if np.any(z - radius <= 1e-3):  # reaches behind the camera: the whole image
        return 0, camera.width, 0, camera.height
    zmin = z - radius
    u = camera.cx - camera.fx * centres[:, 0] / z
    v = camera.cy - camera.fy * centres[:, 1] / z
    du, dv = camera.fx * radius / zmin, camera.fy * radius / zmin
    u0, u1 = int(np.floor((u - du).min())), int(np.ceil((u + du).max())) + 1
    v0, v1 = int(np.floor((v - dv).min())), int(np.ceil((v + dv).max())) + 1
    u0, v0 = max(u0, 0), max(v0, 0)
    u1, v1 = min(u1, camera.width), min(v1, camera.height)
    return (u0, u1, v0, v1) if u0 < u1 and v0 < v1 else None


def _ray_sphere(d: np.ndarray, c: np.ndarray, r: float) -> np.ndarray:
    """Nearest t > 0 of rays t * d (from the origin) entering the sphere; inf if none."""
    dd = np.einsum("...i,...i->...", d, d)
    dc = d @ c
    disc = dc * dc - dd * (float(c @ c) - r * r)
    t = (dc - np.sqrt(np.maximum(disc, 0.0))) / dd
    return np.where((disc >= 0) & (t > 0), t, np.inf)


def _ray_capsule(d: np.ndarray, a: np.ndarray, b: np.ndarray, r: float) -> np.ndarray:
    """Nearest t of rays t * d entering the capsule a-b: the first of its side and end spheres."""
    t: np.ndarray = np.minimum(_ray_sphere(d, a, r), _ray_sphere(d, b, r))
    axis = b - a
    length = float(np.linalg.norm(axis))
    if length < 1e-9:
        return t
    u = axis / length
    w = -a  # ray origin (the camera) relative to a
    du = d @ u
    d_perp = d - du[..., None] * u
    w_perp = w - float(w @ u) * u
    A = np.einsum("...i,...i->...", d_perp, d_perp)
    B = d_perp @ w_perp
    disc = B * B - A * (float(w_perp @ w_perp) - r * r)
    with np.errstate(divide="ignore", invalid="ignore"):
        ts = (-B - np.sqrt(np.maximum(disc, 0.0))) / A
    s = float(w @ u) + ts * du  # where along the axis the side is hit
    side = (disc >= 0) & (A > 1e-12) & (ts > 0) & (s >= 0) & (s <= length)
    return np.asarray(np.where(side, np.minimum(t, ts), t))


def _ray_box(d: np.ndarray, c: np.ndarray, h: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Nearest t of rays t * d entering the box (centre c, half extents h, axes R) by slabs."""
    o = -c @ R  # the camera in box coordinates
    dl = d @ R
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (-h - o) / dl, (h - o) / dl
    tmin = np.nanmax(np.minimum(t1, t2), axis=-1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=-1)
    return np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)


def _add_noise(
    depth: np.ndarray, camera: CameraModel, noise: DepthNoise, rng: np.random.Generator
) -> np.ndarray:
    hit = np.isfinite(depth)
    out = depth.copy()
    out[hit] += rng.normal(0.0, 1.0, int(hit.sum())) * noise.sigma_per_m2 * depth[hit] ** 2
    out[hit & (rng.random(depth.shape) < noise.dropout)] = np.inf
    speck = rng.random(depth.shape) < noise.speckles
    out[speck] = rng.uniform(camera.min_depth_m, camera.max_depth_m, int(speck.sum()))
    return out


def clean_depth(depth_mm: np.ndarray, min_blob_px: int = 150) -> np.ndarray:
    """Median blur, open the valid mask, drop small blobs; a new uint16 image [mm].

    After the median only the person's region is worked on (its bounding
    rectangle), so the cost hardly grows with the image.
    """
    img = cv2.medianBlur(_check_image(depth_mm), 3)
    x, y, w, h = cv2.boundingRect((img > 0).astype(np.uint8))
    if w == 0 or h == 0:
        return img
    roi = img[y : y + h, x : x + w]
    mask = cv2.morphologyEx((roi > 0).astype(np.uint8), cv2.MORPH_OPEN, _KERNEL)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    keep = stats[:, cv2.CC_STAT_AREA] >= min_blob_px
    keep[0] = False  # the background label
    roi[~keep[labels]] = 0
    out = np.zeros_like(img)
    out[y : y + h, x : x + w] = roi
    return out


def depth_points(camera: CameraModel, depth_mm: np.ndarray, stride: int = 2) -> np.ndarray:
    """(N, 3) world points of the valid pixels (every ``stride``-th row and column)."""
    img = _check_image(depth_mm, camera)
    if stride < 1:
        raise InvalidInputError(f"stride must be >= 1; got {stride}")
    sub = img[::stride, ::stride]
    v, u = np.nonzero(sub)
    z = sub[v, u] * 1e-3
    cam = np.column_stack(
        [-(u * stride - camera.cx) * (z / camera.fx), -(v * stride - camera.cy) * (z / camera.fy), z]
    )
    return camera.to_world_points(cam)


def depth_grid(
    camera: CameraModel,
    depth_mm: np.ndarray,
    resolution: float = DEFAULT_RESOLUTION,
    clean: bool = True,
    stride: int = 2,
    min_blob_px: int = 150,
) -> OccupancyGrid:
    """The occupancy grid (world) of a depth image: clean, back-project, voxelise."""
    if not (np.isfinite(resolution) and 0.001 <= resolution <= 0.5):
        raise InvalidInputError(f"voxel resolution must be in [0.001, 0.5] m; got {resolution!r}")
    img = clean_depth(depth_mm, min_blob_px) if clean else _check_image(depth_mm, camera)
    pts = depth_points(camera, img, stride)
    if pts.shape[0] == 0:
        return OccupancyGrid(np.zeros((0, 3)), resolution)
    return OccupancyGrid(unique_voxels(pts, resolution) * resolution, resolution)


def unique_voxels(points: np.ndarray, resolution: float) -> np.ndarray:
    """(M, 3) distinct lattice indices round(p / resolution) of (N, 3) points, as floats."""
    k = np.rint(points / resolution).astype(np.int64)
    lo = k.min(axis=0)
    k -= lo
    dims = k.max(axis=0) + 1
    if int(np.prod(dims)) <= 8_000_000:  # a dense bitmap beats sorting
        flat = (k[:, 0] * dims[1] + k[:, 1]) * dims[2] + k[:, 2]
        seen = np.zeros(int(np.prod(dims)), dtype=bool)
        seen[flat] = True
        idx = np.flatnonzero(seen)
        ijk = np.column_stack([idx // (dims[1] * dims[2]), (idx // dims[2]) % dims[1], idx % dims[2]])
    else:
        ijk = np.unique(k, axis=0)
    return np.asarray(ijk + lo, dtype=float)


def _check_image(depth_mm: np.ndarray, camera: CameraModel | None = None) -> np.ndarray:
    img = np.asarray(depth_mm)
    if img.ndim != 2 or img.dtype != np.uint16:
        raise InvalidInputError(f"a depth image is a 2D uint16 array [mm]; got {img.dtype} {img.shape}")
    if camera is not None and img.shape != (camera.height, camera.width):
        raise InvalidInputError(
            f"depth image is {img.shape[1]}x{img.shape[0]}; the camera is {camera.width}x{camera.height}"
        )
    return np.ascontiguousarray(img)
