"""Baxter's display meshes for the browsers: one GLB per URDF link, one kind of material.

ViserUrdf sends each of the URDF's 59 visual meshes as its own GLB, in the form it was
loaded: the decimated ones without normals (drawn flat-shaded), the URDF's boxes and
spheres in vertex colours. Each form is a shader program of its own in the browser (a
flat one, a vertex-colour one), and without a GPU every program is compiled in software
before the first frame that shows it: in a page load timed in Chromium (software GL) the
first frame with Baxter and the person compiled 10 programs, and Baxter's red appeared
1.2 s after that frame began. Here every mesh of a link is merged into one GLB in the
link's frame, each part in its own colour as a plain PBR material (no vertex colours),
with vertex normals (smooth within 45 degrees, edges kept sharp: the DAE meshes' own
look), the same material kind as the person's capsules: Baxter costs the browser no
program of its own. The meshes are the display's only; the planner's models are not
touched.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import trimesh
    import yourdfpy

CREASE = np.deg2rad(45.0)  # faces meeting at less than this are shaded smooth, else an edge


@dataclass(frozen=True)
class LinkMesh:
    """One link's display: its parts merged into one binary glTF, drawn in the link's frame."""

    link: str
    glb: bytes
    parts: int
    faces: int


def _linear(c: int) -> int:
    """An sRGB 0-255 value as a linear one (the browser reads vertex colours as sRGB, a
    material's base colour as linear)."""
    x = c / 255.0
    return round(255.0 * (x / 12.92 if x <= 0.04045 else ((x + 0.055) / 1.055) ** 2.4))


def _colour(visual: object) -> tuple[int, int, int, int]:
    """The part's one colour as a material's base colour (RGBA 0-255, linear): its material's,
    or a vertex-colour mesh's made linear, so that it is drawn in the colour it was."""
    material = getattr(visual, "material", None)
    c = getattr(visual, "main_color", None) if material is None else getattr(material, "main_color", None)
    if c is None:
        return (128, 128, 128, 255)
    r, g, b, a = (int(v) for v in np.asarray(c).ravel()[:4])
    if material is None:
        return (_linear(r), _linear(g), _linear(b), a)
    return (r, g, b, a)


def display_part(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """A mesh with its vertex normals (smooth within ``CREASE``) in its one colour, as a PBR
    material with the part's metalness and roughness (translucent when the colour is)."""
    import trimesh
    from trimesh.visual import TextureVisuals
    from trimesh.visual.material import PBRMaterial

    r, g, b, a = _colour(mesh.visual)
    old = getattr(mesh.visual, "material", None)  # the DAE's shine; a vertex-colour part's as glTF had it
    metallic = getattr(old, "metallicFactor", None) or 0.0
    roughness = getattr(old, "roughnessFactor", None) or 0.0
    plain = trimesh.Trimesh(np.asarray(mesh.vertices), np.asarray(mesh.faces), process=True)
    smooth: trimesh.Trimesh = trimesh.graph.smooth_shade(plain, angle=CREASE, facet_minarea=None)
    material = PBRMaterial(  # type: ignore[no-untyped-call]  # trimesh leaves it untyped
        baseColorFactor=(r, g, b, a),
        metallicFactor=float(metallic),
        roughnessFactor=float(roughness),
        alphaMode="BLEND" if a < 255 else "OPAQUE",
    )
    smooth.visual = TextureVisuals(material=material)  # type: ignore[no-untyped-call]  # as above
    _ = smooth.vertex_normals  # computed now: the GLB carries the normals in the cache
    return smooth


def link_meshes(urdf: yourdfpy.URDF) -> tuple[LinkMesh, ...]:
    """Every link of ``urdf``'s visual scene that has meshes, merged into one GLB in its frame."""
    import trimesh

    scene = urdf.scene
    parents = scene.graph.transforms.parents
    by_link: dict[str, list[trimesh.Trimesh]] = {}
    for name, mesh in scene.geometry.items():
        link = parents[name]
        part = display_part(mesh)
        part.apply_transform(urdf.get_transform(name, link))  # the part's origin in its link
        by_link.setdefault(link, []).append(part)
    out = []
    for link, parts in by_link.items():
        glb = trimesh.Scene(parts).export(file_type="glb", include_normals=True)  # type: ignore[no-untyped-call]
        out.append(LinkMesh(link, glb, len(parts), sum(len(p.faces) for p in parts)))
    return tuple(out)
