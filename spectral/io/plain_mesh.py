"""Triangle meshes of plain OBJ files, read without importing trimesh.

Importing trimesh takes 0.3–0.7 s and about 60 MiB (it brings scipy's sparse matrices,
PIL and Embree's bindings), more than a small render of the Cornell box takes to trace. Its
seven meshes are plain OBJ files: ``v x y z`` and ``f i j k`` lines and comments. A file of
only such lines is read here into a :class:`PlainMesh`, which computes what a render
needs (triangles, face normals, areas, bounds, a transform) with trimesh's own arithmetic,
so its arrays are trimesh's bit for bit (tested against trimesh). Anything else a caller
asks of it (vertex normals, adjacency, watertightness, the Embree ray intersector) comes
from a :class:`trimesh.Trimesh` of the same vertices and faces, built on first use. A file
with any other line (normals, texture coordinates, groups, materials, polygons, negative
or out-of-range indices) is left to trimesh's reader: :func:`read_plain_obj` returns None.
"""

from __future__ import annotations

import re

import numpy as np
from numpy.typing import NDArray

_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_INDEX = r"[1-9]\d{0,17}"  # within int64
_VERTEX = re.compile(rf"v +({_NUMBER}) +({_NUMBER}) +({_NUMBER}) *", re.ASCII)
_FACE = re.compile(rf"f +({_INDEX}) +({_INDEX}) +({_INDEX}) *", re.ASCII)
_MATERIALS = re.compile(r"usemtl|mtllib")
"""Words trimesh's reader acts on wherever they stand (also in a comment): such files are
left to it."""
_ZERO = float(np.finfo(np.float64).resolution * 100)
"""Shortest cross product (m²) a face normal is made from; shorter faces get a zero
normal (trimesh's threshold, so degenerate faces agree)."""


def read_plain_obj(text: str) -> PlainMesh | None:
    """The mesh of a plain OBJ text (only ``v x y z`` and ``f i j k`` lines with positive
    1-based indices, comment lines starting with ``#`` and blank lines), else None.
    Vertices in no face are left out and the rest keep their order, as trimesh's reader
    does."""
    text = text.replace("\r\n", "\n")
    if "\r" in text or "\\" in text or _MATERIALS.search(text):
        return None  # line continuations, old Mac line ends, material groups: trimesh's
    vertices: list[tuple[str, str, str]] = []
    faces: list[tuple[str, str, str]] = []
    for line in text.split("\n"):
        if line.startswith("v "):
            match = _VERTEX.fullmatch(line)
            if match is None:
                return None
            vertices.append(match.groups())
        elif line.startswith("f "):
            match = _FACE.fullmatch(line)
            if match is None:
                return None
            faces.append(match.groups())
        elif line.strip() and not line.startswith("#"):
            return None
    if not faces or not vertices:
        return None
    positions = np.array(vertices, dtype=np.float64).reshape(-1, 3)
    corners = np.array(faces, dtype=np.int64).reshape(-1, 3) - 1
    if corners.max() >= len(positions):
        return None
    used = np.zeros(len(positions), dtype=bool)
    used[corners] = True
    renumber = np.zeros(len(positions), dtype=np.int64)
    renumber[used] = np.arange(int(used.sum()))
    return PlainMesh(positions[used].copy(), renumber[corners])


class PlainMesh:
    """A triangle mesh: ``vertices`` (n, 3) in metres and ``faces`` (m, 3) vertex indices,
    with the attributes of :class:`trimesh.Trimesh` a render reads computed the way trimesh
    computes them; every other attribute is that of a trimesh mesh of the same file and
    transforms (:attr:`trimesh`, built on first use, then kept in step with
    :meth:`apply_transform`)."""

    def __init__(self, vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> None:
        self.vertices = np.ascontiguousarray(vertices, dtype=np.float64)
        self.faces = np.ascontiguousarray(faces, dtype=np.int64)
        self.metadata: dict = {}
        self._cache: dict[str, NDArray] = {}
        self._trimesh = None
        self._read = (self.vertices, self.faces)  # as read: the twin starts from these
        self._transforms: list[NDArray[np.float64]] = []
        # trimesh's reader path computes the normals as it reads (load_mesh_file checks
        # them), and transforms then carry them: so here (quietly: vertices beyond the
        # coordinate limit are refused after this, by name)
        with np.errstate(all="ignore"):
            self.face_normals  # noqa: B018

    def __getattr__(self, name: str):
        if name.startswith("__") or name in ("_cache", "_trimesh"):
            raise AttributeError(name)
        return getattr(self.trimesh, name)

    @property
    def trimesh(self):
        """The same mesh as a :class:`trimesh.Trimesh` (imports trimesh once): made as
        trimesh's reader would have made it, its normals computed (as
        :func:`~spectral.io.vertices.load_mesh_file` computes them), then carried through
        the transforms applied since, so its normals are those trimesh's path gives."""
        if self._trimesh is None:
            import warnings

            import trimesh

            vertices, faces = self._read
            twin = trimesh.Trimesh(
                vertices.copy(), faces.copy(), process=False, metadata=self.metadata
            )
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                twin.vertex_normals  # noqa: B018 (computes the face normals too)
            for matrix in self._transforms:
                twin.apply_transform(matrix)
            self._trimesh = twin
        return self._trimesh

    def _cached(self, name: str, make):
        if name not in self._cache:
            self._cache[name] = make()
        return self._cache[name]

    @property
    def triangles(self) -> NDArray[np.float64]:
        """(m, 3, 3) corner positions of each face, metres."""
        return self._cached("triangles", lambda: self.vertices[self.faces])

    @property
    def triangles_cross(self) -> NDArray[np.float64]:
        """(m, 3) cross products (b − a) × (c − b) of each face, m²."""

        def cross():
            edges = self.triangles[:, 1:, :] - self.triangles[:, :2, :]
            return np.cross(edges[:, 0], edges[:, 1])

        return self._cached("triangles_cross", cross)

    @property
    def area_faces(self) -> NDArray[np.float64]:
        """(m,) area of each face, m²."""
        return self._cached(
            "area_faces", lambda: np.sqrt((self.triangles_cross**2).sum(axis=1)) / 2.0
        )

    @property
    def face_normals(self) -> NDArray[np.float64]:
        """(m, 3) unit normal of each face by its winding (zero for a degenerate face)."""
        return self._cached("face_normals", lambda: _unit(self.triangles_cross, _ZERO))

    @property
    def bounds(self) -> NDArray[np.float64]:
        """(2, 3) the lowest and highest corner of the mesh's box, metres."""
        return self._cached(
            "bounds", lambda: np.array([self.vertices.min(axis=0), self.vertices.max(axis=0)])
        )

    def apply_transform(self, matrix: NDArray[np.float64]) -> PlainMesh:
        """Map the mesh by a 4 × 4 homogeneous matrix, in place, as trimesh does: faces
        reversed where the matrix mirrors, the face normals kept (a translation) or
        carried by the matrix's adjugate, everything else computed again."""
        matrix = np.asarray(matrix, order="C", dtype=np.float64)
        # trimesh's tests of "near the identity", kept so that the same matrices count
        if _near(matrix, np.eye(4), 1e-8):
            return self
        self._transforms.append(matrix.copy())
        if self._trimesh is not None:  # keep the trimesh twin's own caches in step
            self._trimesh.apply_transform(matrix)
        if np.abs(matrix - np.eye(4)).max() < 1e-8:
            vertices = self.vertices.copy()
        else:
            stack = np.column_stack((self.vertices, np.ones(len(self.vertices))))
            vertices = np.dot(matrix, stack.T).T[:, :3]
        rotates = not _near(matrix[:3, :3], np.eye(3), 1e-6)
        flip = rotates and bool(np.linalg.det(matrix[:3, :3]) < 0.0)
        normals = self.face_normals  # computed as the mesh was read
        if rotates:  # a translation keeps them as they are
            linear = matrix[:3, :3]
            # det(M)·M⁻¹ maps a × b to (M a) × (M b), also for a singular M
            adjugate = np.cross(linear.T[[1, 2, 0]], linear.T[[2, 0, 1]])
            normals = _unit(np.dot(normals, -adjugate if flip else adjugate), 0.0)
        self._cache = {"face_normals": normals}
        if flip:
            self.faces = np.ascontiguousarray(np.fliplr(self.faces))
        self.vertices = np.ascontiguousarray(vertices)
        return self


def _near(a: NDArray[np.float64], b: NDArray[np.float64], within: float) -> bool:
    """Whether a − b spans less than ``within`` (trimesh's ``util.allclose``)."""
    return bool(float(np.ptp(a - b)) < within)


def _unit(vectors: NDArray[np.float64], shortest: float) -> NDArray[np.float64]:
    """Rows scaled to unit length; rows no longer than ``shortest`` become zeros."""
    norm = np.sqrt(np.dot(vectors * vectors, [1.0, 1.0, 1.0]))
    valid = norm > shortest
    norm[valid] **= -1
    unit = vectors * norm.reshape((-1, 1))
    if valid.all():
        return unit
    padded = np.zeros_like(vectors)
    padded[valid] = unit[valid]
    return padded
