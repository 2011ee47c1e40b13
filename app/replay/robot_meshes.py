"""Baxter's visual meshes, one binary glTF (GLB) per URDF link, for the MCAP export.

Foxglove draws a ``SceneEntity`` whose ``ModelPrimitive`` embeds a GLB in the
frame named by ``frame_id``; with ``frame_locked`` it follows that frame as
``/tf`` moves it, so Baxter appears and moves in the 3D panel with no URDF or
package path outside the file. Each link's visuals (``<visual>`` meshes of the
URDF, with their origins; boxes, cylinders and spheres as meshes) are merged
into one GLB in the link's frame. The DAE meshes (410,000 triangles, ~18 MB as
GLB) are decimated to ``KEEP_FRACTION`` of their triangles (never below
``MIN_FACES``) and drawn in their material's colour without textures: about
100,000 triangles, ~2 MB per export (~1 MB after the MCAP's compression).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from app.robot.assets import baxter_assets

if TYPE_CHECKING:
    import trimesh

KEEP_FRACTION = 1 / 8  # triangles kept of a mesh larger than MIN_FACES
MIN_FACES = 2000
MEDIA_TYPE = "model/gltf-binary"
_GREY: tuple[int, ...] = (128, 128, 128, 255)


@dataclass(frozen=True)
class LinkModel:
    link: str
    """The URDF link (and ``/tf`` frame) the model is drawn in."""
    glb: bytes
    faces: int


def _package_path(filename: str, description: Path) -> Path:
    """``package://example-robot-data/robots/baxter_description/meshes/...`` -> a file of the package."""
    marker = "baxter_description/"
    if filename.startswith("package://") and marker in filename:
        return description / filename.split(marker, 1)[1]
    return Path(filename)


def _colour(visual: Any) -> tuple[int, ...]:  # a trimesh visual: colour or texture
    material = getattr(visual, "material", None)
    c = getattr(material, "main_color", None) if material is not None else getattr(visual, "main_color", None)
    return _GREY if c is None else tuple(int(v) for v in np.asarray(c).ravel()[:4])


def _plain(vertices: np.ndarray, faces: np.ndarray, colour: tuple[int, ...]) -> trimesh.Trimesh:
    """A mesh with merged vertices, decimated, in one colour (a PBR base colour: no textures)."""
    import trimesh
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial

    mesh = trimesh.Trimesh(vertices, faces, process=True)
    if len(mesh.faces) > MIN_FACES:
        mesh = mesh.simplify_quadric_decimation(
            face_count=max(MIN_FACES, int(len(mesh.faces) * KEEP_FRACTION))
        )
    material = PBRMaterial(  # type: ignore[no-untyped-call]  # trimesh: __init__ without types
        baseColorFactor=colour, metallicFactor=0.1, roughnessFactor=0.6
    )
    mesh.visual = TextureVisuals(material=material)  # type: ignore[no-untyped-call]  # trimesh: without types
    return mesh


@cache
def link_models() -> tuple[LinkModel, ...]:
    """Every link of Baxter's URDF that has visuals, as a GLB in the link's frame (built once)."""
    import trimesh
    import yourdfpy

    assets = baxter_assets()
    urdf = yourdfpy.URDF.load(assets.urdf, build_scene_graph=False, load_meshes=False)
    out: list[LinkModel] = []
    for link in urdf.robot.links:
        scene = trimesh.Scene()
        for v in link.visuals:
            g = v.geometry
            at = np.eye(4) if v.origin is None else np.asarray(v.origin, dtype=float)
            if g.mesh is not None:
                loaded: Any = trimesh.load(_package_path(g.mesh.filename, assets.description), force="scene")
                scale = np.diag([*(g.mesh.scale if g.mesh.scale is not None else (1.0, 1.0, 1.0)), 1.0])
                for node in loaded.graph.nodes_geometry:
                    M, name = loaded.graph[node]
                    geom = loaded.geometry[name]
                    scene.add_geometry(
                        _plain(geom.vertices, geom.faces, _colour(geom.visual)), transform=at @ scale @ M
                    )
                continue
            if g.box is not None:
                prim = trimesh.creation.box(g.box.size)
            elif g.cylinder is not None:
                prim = trimesh.creation.cylinder(g.cylinder.radius, g.cylinder.length)
            elif g.sphere is not None:
                prim = trimesh.creation.icosphere(radius=g.sphere.radius)
            else:
                continue
            colour = _GREY
            if v.material is not None and v.material.color is not None:
                colour = tuple(int(round(255 * c)) for c in v.material.color.rgba)
            scene.add_geometry(_plain(prim.vertices, prim.faces, colour), transform=at)
        if scene.geometry:
            faces = sum(len(m.faces) for m in scene.geometry.values())
            glb = scene.export(file_type="glb", include_normals=True)  # type: ignore[no-untyped-call]  # trimesh
            out.append(LinkModel(link.name, glb, faces))
    return tuple(out)
