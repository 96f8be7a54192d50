"""Mesh normals: a file's own normals kept, a mesh without them smoothed only across edges
below the crease angle (a prism refracts by Snell's law, a sphere stays smooth, a cube flat),
``flat`` / ``smooth`` / ``crease_angle`` and their located errors, and the load note."""

from __future__ import annotations

import math

import numpy as np
import pytest
from conftest import prism_deviation, run_cli

import spectral as sp
from spectral.errors import SpectralError
from spectral.optics import parse_ior
from spectral.scene.loader import scene_from_dict
from spectral.scene.shapes import crease_corner_normals

trimesh = pytest.importorskip("trimesh")

APEX = math.radians(60.0)
PRISM = sp.example_scene_path("colorchecker").parent / "prism_60.obj"


def write_obj(path, mesh, normals=None) -> str:
    """``mesh`` as OBJ text at ``path`` (shared vertices; with ``normals``, (n, 3) per
    vertex, as ``vn`` lines)."""
    lines = [f"v {x!r} {y!r} {z!r}" for x, y, z in mesh.vertices]
    if normals is not None:
        lines += [f"vn {x!r} {y!r} {z!r}" for x, y, z in normals]
        lines += [f"f {a + 1}//{a + 1} {b + 1}//{b + 1} {c + 1}//{c + 1}" for a, b, c in mesh.faces]
    else:
        lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in mesh.faces]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


def load(file: str, material=None, **keys):
    """A scene of one mesh object (``keys`` on its table), its material white or given."""
    material = material or {"name": "m", "diffuse": 0.8, "specular": 0.0}
    return scene_from_dict(
        {
            "settings": {"integrator": "whitted"},
            "materials": [material],
            "objects": [{"kind": "mesh", "file": file, "material": material["name"], **keys}],
        },
        "mesh.toml",
    )


def prism_deviation_deg(scene, incidence_deg: float, wavelength_nm: float) -> float:
    """Deviation (degrees) of a ray meeting the prism's left face at ``incidence_deg``."""
    return math.degrees(prism_deviation(scene, incidence_deg, wavelength_nm))


def snell_deviation_deg(n: float, incidence_deg: float) -> float:
    """A 60° prism's deviation by hand: in at θ₁, sin θ₁ = n sin θ₂; θ₃ = A − θ₂ at the
    second face; out at sin θ₄ = n sin θ₃; deviation θ₁ + θ₄ − A."""
    t1 = math.radians(incidence_deg)
    t2 = math.asin(math.sin(t1) / n)
    t4 = math.asin(n * math.sin(APEX - t2))
    return math.degrees(t1 + t4 - APEX)


def test_a_prism_without_normals_refracts_by_snells_law(tmp_path):
    file = tmp_path / "prism.obj"
    file.write_text(PRISM.read_text(encoding="utf-8"), encoding="utf-8")
    assert "vn" not in file.read_text()
    glass = {"name": "glass", "kind": "dielectric", "ior": "N-BK7"}
    n = float(parse_ior("N-BK7").n(400.0))
    expected = snell_deviation_deg(n, 49.323)
    assert expected == pytest.approx(39.896, abs=1e-3)
    scene = load(str(file), glass)
    assert prism_deviation_deg(scene, 49.323, 400.0) == pytest.approx(expected, abs=1e-9)
    assert scene.notes == (
        "mesh.toml: [[objects]] #1: mesh prism.obj: no normals in the file; smoothed below a "
        "30° crease (9 of 12 edges kept sharp; crease_angle = A, flat = true or smooth = true "
        "chooses)",
    )
    # Smoothed across every edge, the interpolated normals bend the ray by 0.65° less.
    smooth = load(str(file), glass, smooth=True)
    assert smooth.notes == ()
    assert prism_deviation_deg(smooth, 49.323, 400.0) == pytest.approx(39.250, abs=1e-3)


def test_a_sphere_without_normals_is_smoothed(tmp_path):
    ball = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    scene = load(write_obj(tmp_path / "ball.obj", ball))
    mesh = scene.objects[0]
    assert mesh.smooth and mesh.corner_normals.shape == (1280, 3, 3)
    radial = mesh.mesh.vertices[mesh.mesh.faces]
    radial /= np.linalg.norm(radial, axis=-1, keepdims=True)
    off = np.degrees(np.arccos(np.clip(np.sum(mesh.corner_normals * radial, axis=-1), -1, 1)))
    assert off.max() < 0.5  # the facets themselves are 4.9° or more off at their corners
    facet = np.sum(mesh.mesh.face_normals[:, None, :] * radial, axis=-1)
    assert np.degrees(np.arccos(facet.max())) > 4.5
    # every edge (at most 5.8°) is below the crease: trimesh's vertex normals at every corner
    np.testing.assert_allclose(mesh.corner_normals, ball.vertex_normals[ball.faces], atol=1e-12)
    assert "(0 of 1920 edges kept sharp;" in scene.notes[0]
    # a crease angle of 0 keeps every edge sharp: the face normals
    flat = load(write_obj(tmp_path / "ball.obj", ball), crease_angle=0).objects[0]
    np.testing.assert_allclose(
        flat.corner_normals, np.repeat(ball.face_normals[:, None, :], 3, axis=1), atol=1e-12
    )


def test_a_cube_without_normals_is_flat_and_a_wide_crease_rounds_it(tmp_path):
    cube = trimesh.creation.box(extents=(1, 1, 1))
    file = write_obj(tmp_path / "cube.obj", cube)
    scene = load(file, transform={"scale": [2, 1, 0.5], "rotate": [10, 20, 30]})
    mesh = scene.objects[0]
    faces = np.repeat(np.asarray(mesh.mesh.face_normals)[:, None, :], 3, axis=1)
    np.testing.assert_allclose(mesh.corner_normals, faces, atol=1e-12)  # the world facets
    assert "(12 of 18 edges kept sharp;" in scene.notes[0]
    # a hit anywhere on a face gets that face's normal
    o = np.array([[0.3, 0.2, 5.0], [-5.0, 0.1, -0.2]])
    d = -o / np.linalg.norm(o, axis=1, keepdims=True)
    cube_only = load(file)
    t, tri = cube_only.objects[0].intersect(o, d, 1e-9)
    normals = cube_only.objects[0].normals(o, d, t, tri)
    np.testing.assert_allclose(np.abs(normals), [[0, 0, 1], [1, 0, 0]], atol=1e-12)
    # above 90° the cube's edges are smoothed: a corner's normal is (±1, ±1, ±1)/√3 (each
    # face's corner angles at a vertex sum to 90°, so the three weigh alike)
    rounded = load(file, crease_angle=100).objects[0]
    assert load(file, crease_angle=100).notes == ()  # the scene chose
    np.testing.assert_allclose(np.abs(rounded.corner_normals), 1 / math.sqrt(3), atol=1e-12)


def test_crease_corner_normals_join_corners_only_through_smooth_edges():
    # Three squares folded along two edges, 20° then 50°: at a 30° crease the first fold is
    # smoothed and the second kept sharp, so the middle square's corners differ by side.
    vertices = np.array(
        [[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 1, 0],  # the flat middle square, x in [0, 1]
         [1 + math.cos(math.radians(20)), 0, math.sin(math.radians(20))],
         [1 + math.cos(math.radians(20)), 1, math.sin(math.radians(20))],
         [-math.cos(math.radians(50)), 0, math.sin(math.radians(50))],
         [-math.cos(math.radians(50)), 1, math.sin(math.radians(50))]],
        dtype=float,
    )  # fmt: skip
    faces = np.array([[0, 2, 3], [0, 3, 1], [2, 4, 5], [2, 5, 3], [6, 0, 1], [6, 1, 7]])
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    corners = crease_corner_normals(mesh, 30)
    middle = np.array([0.0, 0.0, 1.0])
    right = np.array([-math.sin(math.radians(20)), 0.0, math.cos(math.radians(20))])
    left = np.array([math.sin(math.radians(50)), 0.0, math.cos(math.radians(50))])
    # at vertex 2 (x = 1): the middle square's 90° corner and the right one's 90°, 45° + 45°
    halfway = (middle + right) / np.linalg.norm(middle + right)
    np.testing.assert_allclose(corners[0, 1], halfway, atol=1e-12)  # face 0 at vertex 2
    np.testing.assert_allclose(corners[2, 0], halfway, atol=1e-12)  # face 2 at vertex 2
    # at vertex 0 (x = 0) the 50° fold is sharp: each side its own face normal
    np.testing.assert_allclose(corners[0, 0], middle, atol=1e-12)
    np.testing.assert_allclose(corners[4, 1], left, atol=1e-12)
    # a crease of 60° smooths both folds: at vertex 0 the middle square's two 45° corners
    # and the left square's 90° one
    both = crease_corner_normals(mesh, 60)
    np.testing.assert_allclose(both[0, 0], (middle + left) / np.linalg.norm(middle + left))
    np.testing.assert_allclose(both[4, 1], both[0, 0], atol=1e-12)
    # a crease of 10° keeps both sharp
    np.testing.assert_allclose(crease_corner_normals(mesh, 10)[0, 1], middle, atol=1e-12)


def test_a_files_normals_are_kept_unless_a_crease_angle_is_given(tmp_path):
    # the prism with level normals pointing away from its axis (unlike those trimesh makes
    # from the faces): kept as given
    prism = trimesh.load(str(PRISM), process=False)
    given = (prism.vertices - [0.0, 1 / math.sqrt(3), 0.0]) * [1.0, 1.0, 0.0]  # level
    given /= np.linalg.norm(given, axis=1, keepdims=True)
    assert np.abs(given - prism.vertex_normals).max() > 0.5
    file = write_obj(tmp_path / "smoothed.obj", prism, given)
    scene = load(file)
    np.testing.assert_allclose(scene.objects[0].corner_normals, given[prism.faces], atol=1e-12)
    assert scene.notes == ()
    # a PLY's too
    ply = tmp_path / "smoothed.ply"
    prism.vertex_normals = given
    ply.write_bytes(prism.export(file_type="ply", vertex_normal=True))
    kept = load(str(ply)).objects[0].corner_normals
    np.testing.assert_allclose(kept, given[prism.faces], atol=1e-6)  # float32 in the file
    # crease_angle set aside the file's normals: the prism's facets again
    creased = load(file, crease_angle=30).objects[0]
    facets = np.repeat(np.asarray(creased.mesh.face_normals)[:, None, :], 3, axis=1)
    np.testing.assert_allclose(creased.corner_normals, facets, atol=1e-12)
    assert not load(file, flat=True).objects[0].smooth


@pytest.mark.parametrize(
    "keys, message",
    [
        ({"crease_angle": -1}, "key 'crease_angle': expected a number >= 0, found -1"),
        ({"crease_angle": 181}, "key 'crease_angle': expected a number <= 180, found 181"),
        ({"crease_angle": "30"}, "key 'crease_angle': expected a number, found '30'"),
        ({"crease_angle": 30, "flat": True}, "key 'crease_angle': and flat = true both choose"),
        ({"crease_angle": 30, "smooth": True}, "key 'crease_angle': and smooth = true both"),
        ({"flat": True, "smooth": True}, "key 'smooth': and flat = true ask for opposite"),
        ({"smooth": 1}, "key 'smooth': expected true or false"),
    ],
)
def test_the_shading_keys_errors_are_located(keys, message):
    with pytest.raises(SpectralError) as info:
        load(str(PRISM), **keys)
    assert str(info.value).startswith("mesh.toml: [[objects]] #1")
    assert message in str(info.value)


def test_a_bad_crease_angle_exits_2_and_writes_nothing(tmp_path):
    (tmp_path / "prism.obj").write_text(PRISM.read_text(encoding="utf-8"), encoding="utf-8")
    text = sp.example_scene_path("prism").read_text(encoding="utf-8")
    text = text.replace("flat = true", "crease_angle = 200")
    (tmp_path / "bad.toml").write_text(text.replace('"prism_60.obj"', '"prism.obj"'))
    result = run_cli("render", tmp_path / "bad.toml", "--out", tmp_path / "out.exr", "--quiet")
    assert result.returncode == 2
    assert "bad.toml: [[objects]] #1: key 'crease_angle': expected a number <= 180" in (
        result.stderr
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "prism.obj"]
