"""Baxter's display meshes: one GLB per link, one material kind, the same parts and colours."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest

pytest.importorskip("viser")
import trimesh  # noqa: E402
import yourdfpy  # noqa: E402

from app.robot.assets import baxter_assets  # noqa: E402
from app.ui.scene.display import display_part, link_meshes  # noqa: E402
from app.ui.scene.view import decimated  # noqa: E402


def _gltf(glb: bytes) -> dict:
    """The JSON chunk of a binary glTF."""
    n = struct.unpack("<I", glb[12:16])[0]
    return json.loads(glb[20 : 20 + n])


@pytest.fixture(scope="module")
def baxter():
    assets = baxter_assets()
    urdf = yourdfpy.URDF.load(
        assets.urdf,
        build_scene_graph=True,
        load_meshes=True,
        filename_handler=lambda fname: yourdfpy.filename_handler_magic(fname, dir=assets.urdf.parent),
    )
    decimated(urdf)
    colours = {tuple(int(c) for c in _main_colour(g)) for g in urdf.scene.geometry.values()}
    parts = len(urdf.scene.geometry)
    faces = sum(len(g.faces) for g in urdf.scene.geometry.values())
    return link_meshes(urdf), parts, faces, colours


def _main_colour(g: trimesh.Trimesh) -> np.ndarray:
    m = getattr(g.visual, "material", None)
    return np.asarray(g.visual.main_color if m is None else m.main_color).ravel()[:4]


def test_baxter_is_one_glb_per_link_with_every_part_and_face(baxter):
    links, parts, faces, _ = baxter
    assert len(links) == len({x.link for x in links}) == 38  # was 59 GLBs, one per part
    assert sum(x.parts for x in links) == parts
    assert sum(x.faces for x in links) == faces
    for x in links:
        gltf = _gltf(x.glb)
        assert len(gltf["meshes"]) == x.parts, x.link


def test_every_part_has_normals_and_a_plain_material_in_its_own_colour(baxter):
    """No vertex colours, no part without normals (each would be a shader program of its own)."""
    links, _, _, colours = baxter
    seen = set()
    for x in links:
        gltf = _gltf(x.glb)
        for mesh in gltf["meshes"]:
            for p in mesh["primitives"]:
                assert set(p["attributes"]) == {"POSITION", "NORMAL"}, x.link
                m = gltf["materials"][p["material"]]
                rgba = tuple(round(255 * c) for c in m["pbrMetallicRoughness"]["baseColorFactor"])
                assert m["alphaMode"] == ("BLEND" if rgba[3] < 255 else "OPAQUE"), (x.link, rgba)
                seen.add(rgba)
    assert len(seen) == len(colours)  # Baxter's red, black, greys, the translucent head spheres: all kept
    assert (163, 0, 0, 255) in seen and (163, 0, 0, 255) in colours  # the arms' red, as it was
    # The torso's vertex colour (sRGB 51 grey, the browser drew it dark) as the linear base colour
    # that draws the same dark grey, not a light grey (0.2 linear)
    assert (51, 51, 51, 255) in colours and (8, 8, 8, 255) in seen and (51, 51, 51, 255) not in seen


def test_a_box_keeps_its_sharp_edges_and_a_sphere_is_smooth():
    box = display_part(trimesh.creation.box((0.2, 0.1, 0.05)))
    assert len(box.vertices) == 24  # each face its own 4 corners: normals square to the faces
    assert np.allclose(np.abs(box.vertex_normals).max(axis=1), 1.0)
    sphere = display_part(trimesh.creation.icosphere(2))
    assert len(sphere.vertices) == len(trimesh.creation.icosphere(2).vertices)  # one smooth surface
    assert np.allclose(np.linalg.norm(sphere.vertex_normals, axis=1), 1.0)
