"""Plain OBJ meshes read without trimesh: the same arrays as trimesh's reader, bit for bit,
before and after transforms (mirrors, rotations, near-identities), on the shipped meshes
and on generated files; other OBJ files left to trimesh; a Cornell box render that never
imports trimesh."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import spectral as sp
from spectral.io import vertices
from spectral.io.plain_mesh import PlainMesh, read_plain_obj

trimesh = pytest.importorskip("trimesh")
hypothesis = pytest.importorskip("hypothesis")
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

SCENES = sp.example_scene_path("cornell_box").parent
SHIPPED = sorted(SCENES.glob("*.obj"))
ATTRIBUTES = ("vertices", "faces", "triangles", "face_normals", "area_faces", "bounds")


def rotation(rx: float, ry: float, rz: float) -> np.ndarray:
    cx, cy, cz, sx, sy, sz = *np.cos([rx, ry, rz]), *np.sin([rx, ry, rz])
    x = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    y = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    z = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return z @ y @ x


def affine(linear: np.ndarray, shift=(0.0, 0.0, 0.0)) -> np.ndarray:
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = linear, shift
    return m


TRANSFORMS = {
    "identity": np.eye(4),
    "translation": affine(np.eye(3), (0.3, -2.0, 5.5)),
    "near identity": affine(np.eye(3) * (1 + 3e-9)),
    "rotation and scale": affine(rotation(0.3, -1.1, 2.0) * 1.7, (1.0, 2.0, 3.0)),
    "mirror": affine(np.diag([-1.0, 2.0, 0.5]) @ rotation(0.2, 0.4, 0.6), (0.0, 1.0, 0.0)),
}


def both(path, monkeypatch):
    """The mesh of ``path`` as this package's plain reader gives it, and as trimesh's."""
    plain = vertices.load_mesh_file(path)
    with monkeypatch.context() as m:
        m.setattr(vertices, "read_plain_obj", lambda text: None)
        reference = vertices.load_mesh_file(path)
    assert isinstance(plain, PlainMesh) and isinstance(reference, trimesh.Trimesh)
    return plain, reference


def assert_same(plain, reference, names=ATTRIBUTES) -> None:
    for name in names:
        ours, theirs = np.asarray(getattr(plain, name)), np.asarray(getattr(reference, name))
        assert ours.dtype == theirs.dtype and ours.shape == theirs.shape, name
        np.testing.assert_array_equal(ours, theirs, err_msg=name, strict=True)


def assert_twin_same(plain, reference) -> None:
    """What only trimesh gives (from the twin, made after the transforms) is trimesh's."""
    assert_same(plain, reference, ("vertex_normals", "edges_unique", "is_watertight"))
    assert_same(plain.trimesh, reference, ATTRIBUTES)


@pytest.mark.parametrize("transform", TRANSFORMS, ids=str)
@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_meshes_equal_trimeshs_bit_for_bit(path, transform, monkeypatch):
    plain, reference = both(path, monkeypatch)
    assert plain.metadata["spectral_file_normals"] is False
    assert reference.metadata["spectral_file_normals"] is False
    assert_same(plain, reference)
    plain.apply_transform(TRANSFORMS[transform])
    reference.apply_transform(TRANSFORMS[transform])
    assert_same(plain, reference)
    assert_twin_same(plain, reference)


def test_what_trimesh_alone_gives_comes_from_a_twin_kept_in_step():
    cube = trimesh.creation.box()
    text = "".join(f"v {x} {y} {z}\n" for x, y, z in cube.vertices.tolist())
    text += "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in cube.faces)
    plain = read_plain_obj(text)
    assert plain.is_watertight and plain.volume == pytest.approx(1.0, abs=1e-12)
    plain.apply_transform(affine(np.diag([2.0, -1.0, 1.0])))  # a mirror reverses the faces
    assert plain.volume == pytest.approx(2.0, abs=1e-12)
    plain.apply_transform(TRANSFORMS["rotation and scale"])
    for name in ("faces", "vertices", "face_normals"):
        np.testing.assert_array_equal(getattr(plain.trimesh, name), getattr(plain, name))


NUMBER = st.builds(
    lambda x, form: form.format(x).replace("+-", "-"),
    st.floats(-50, 50, allow_nan=False).map(lambda x: round(x, 6)),
    st.sampled_from(["{!r}", "{:.6e}", "+{!r}", "{:.3f}"]),
)


@st.composite
def plain_obj(draw) -> str:
    count = draw(st.integers(3, 9))
    lines = ["# generated"]
    for _ in range(count):
        xyz = [draw(NUMBER) for _ in range(3)]
        lines.append("v " + "  ".join(xyz))
        if draw(st.booleans()):
            lines.append(draw(st.sampled_from(["", "# note", "   "])))
    index = st.integers(1, count)
    for _ in range(draw(st.integers(1, 12))):  # repeated corners make degenerate faces
        lines.append("f {} {} {}".format(*(draw(index) for _ in range(3))))
    return "\n".join(lines) + draw(st.sampled_from(["", "\n", "\r\n"]))


@settings(max_examples=60, deadline=None)
@given(text=plain_obj(), transform=st.sampled_from(sorted(TRANSFORMS)))
def test_generated_plain_files_equal_trimeshs_bit_for_bit(tmp_path_factory, text, transform):
    path = tmp_path_factory.mktemp("obj") / "mesh.obj"
    path.write_text(text, encoding="utf-8")
    with pytest.MonkeyPatch.context() as monkeypatch:
        plain, reference = both(path, monkeypatch)
    assert_same(plain, reference)
    plain.apply_transform(TRANSFORMS[transform])
    reference.apply_transform(TRANSFORMS[transform])
    assert_same(plain, reference)
    assert_twin_same(plain, reference)


@pytest.mark.parametrize(
    "text",
    [
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n",  # normals
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n",  # a quad
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",  # relative indices
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",  # out of range
        "o part\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # an object name
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3 # note\n",  # a trailing comment
        "v 0 0 0 1\nv 1 0 0 1\nv 0 1 0 1\nf 1 2 3\n",  # a w coordinate
        "v\t0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # a tab
        "v 0 0 0\nv 1 0 0\nv 0 1 0\n",  # no faces
        "v 0 0 0\nv 1 0 \\\n0\nv 0 1 0\nf 1 2 3\n",  # a continued line
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n",  # beyond int64
        "v \u0661 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",  # an Arabic-Indic digit
        "v 0 0 0\nv 1 0 0\nv 0 1 0\n# usemtl red\nf 1 2 3\n",  # trimesh splits there
    ],
)
def test_other_obj_files_are_left_to_trimesh(text):
    assert read_plain_obj(text) is None


def test_a_plain_files_bad_vertex_is_named(tmp_path):
    path = tmp_path / "far.obj"
    path.write_text("v 0 0 0\nv 2e9 0 0\nv 0 1 0\nf 1 2 3\n", encoding="utf-8")
    with pytest.raises(sp.SpectralError, match=r"far\.obj: vertex 1 is \[2000000000\.0"):
        vertices.load_mesh_file(path)


def test_a_compiled_cornell_box_render_needs_nothing_of_trimesh():
    """The box's meshes are plain OBJs and its camera sees no glass: its compiled path
    render builds no trimesh mesh (so a command rendering it never imports trimesh)."""
    from spectral.renderer.path import path_setup
    from spectral.renderer.path_compiled import trace_samples_compiled
    from spectral.scene.camera import pass_sample_ids
    from spectral.scene.shapes import Mesh

    scene = sp.load_scene("cornell_box")
    meshes = [obj.mesh for obj in scene.objects if isinstance(obj, Mesh)]
    assert len(meshes) == 7 and all(isinstance(m, PlainMesh) for m in meshes)
    camera = replace(scene.camera, resolution=(8, 8), samples=2)
    setup = path_setup(scene, ("spectral",), None, False, camera)
    o, d = camera.sample_rays(0, 64)
    _, radiance = trace_samples_compiled(setup, o, d, pass_sample_ids(np.arange(64), 0, 2).ravel())
    assert np.all(np.isfinite(radiance)) and radiance.max() > 0
    assert all(m._trimesh is None for m in meshes)
