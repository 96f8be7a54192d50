"""Scene objects and ray intersection: spheres, planes, rectangles, boxes and triangle meshes.

``[[objects]]`` keys::

    kind = "sphere";    center = [x, y, z]; radius = r
    kind = "plane";     point = [x, y, z]; normal = [x, y, z]
    kind = "rectangle"; center = [x, y, z]; normal = [x, y, z]; up = [0, 1, 0] (in-plane
                        direction of the height; any vector not parallel to the normal);
                        size = [width, height]
    kind = "box";       min = [x, y, z]; max = [x, y, z]   (axis-aligned before transform)
    kind = "mesh";      file = "model.obj" | "model.ply" (relative to the scene's folder);
                        triangles shaded with the file's vertex normals; without them
                        smoothed only across edges below crease_angle = 30 (degrees,
                        0 to 180; given, it replaces the file's normals too);
                        flat = true shades facets, smooth = true smooths every edge
    material = "name"   (every object)
    transform = {scale = s | [sx, sy, sz], rotate = [rx, ry, rz] (degrees, about x then y
                 then z), translate = [x, y, z]}   (applied in that order; optional)

Analytic shapes are intersected exactly in their own frame (rays go through the inverse
transform); meshes are transformed once and cast with trimesh (Embree when ``embreex`` is
installed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..validate import COORDINATE_LIMIT, MIN_SIZE, Table, boolean, numbers

NO_HIT = np.inf
OBJECT_KINDS = ("sphere", "plane", "rectangle", "box", "mesh")


def normalise(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-300)


@dataclass(eq=False)
class SceneObject:
    """An object: a shape in its own frame, a material index, an object→world transform."""

    material: int
    label: str
    matrix: NDArray[np.float64] = field(default_factory=lambda: np.eye(4))

    def __post_init__(self) -> None:
        self.inverse = np.linalg.inv(self.matrix)
        self.identity = bool(np.allclose(self.matrix, np.eye(4)))
        # (M⁻¹)ᵀ's linear part, C-contiguous: ``x @ to_local`` goes through BLAS, whereas the
        # strided view ``inverse[:3, :3].T`` takes numpy's generic matmul loop (~10-100×
        # slower on a tile of rays). Same values.
        self.to_local = np.ascontiguousarray(self.inverse[:3, :3].T)

    def intersect(
        self, o: NDArray[np.float64], d: NDArray[np.float64], t_min: float
    ) -> tuple[NDArray[np.float64], NDArray[np.int64] | None]:
        """For rays o + t·d: the t of the nearest hit beyond ``t_min`` (inf where none), and
        per-ray data :meth:`normals` needs (a mesh's triangle ids; None for analytic
        shapes)."""
        if self.identity:
            return self.local_t(o, d, t_min)
        lo = o @ self.to_local + self.inverse[:3, 3]
        ld = d @ self.to_local
        return self.local_t(lo, ld, t_min)

    def normals(self, o, d, t, aux=None) -> NDArray[np.float64]:
        """World-space unit normals at the hits o + t·d (t finite; ``aux`` from
        :meth:`intersect`, for the same rays). Analytic shapes' normals are repeated in the
        direct integrator's compiled tiles (``direct_kernel._analytic_normal``) and, with
        meshes', in the path kernel (``path_kernel.surface_normal``); tests hold them equal."""
        if self.identity:
            return self.local_normals(o + t[:, None] * d)
        lo = o @ self.to_local + self.inverse[:3, 3]
        ld = d @ self.to_local
        local = self.local_normals(lo + t[:, None] * ld)
        return normalise(local @ self.inverse[:3, :3])  # (M⁻¹)ᵀ n, row-vector form

    def local_t(self, o, d, t_min):  # pragma: no cover - abstract
        raise NotImplementedError

    def local_normals(self, p):  # pragma: no cover - abstract
        raise NotImplementedError


@dataclass(eq=False)
class Sphere(SceneObject):
    center: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    radius: float = 1.0

    def local_t(self, o, d, t_min):
        oc = o - self.center
        a = np.einsum("ij,ij->i", d, d)
        half_b = np.einsum("ij,ij->i", oc, d)
        c = np.einsum("ij,ij->i", oc, oc) - self.radius * self.radius
        disc = half_b * half_b - a * c
        hit = disc >= 0
        root = np.sqrt(np.where(hit, disc, 0.0))
        t_near = (-half_b - root) / a
        t_far = (-half_b + root) / a
        t = np.where(t_near > t_min, t_near, t_far)
        return np.where(hit & (t > t_min), t, NO_HIT), None

    def local_normals(self, p):
        return (p - self.center) / self.radius


@dataclass(eq=False)
class Plane(SceneObject):
    point: NDArray[np.float64] = field(default_factory=lambda: np.zeros(3))
    normal: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 1.0, 0.0]))

    def _plane_t(self, o, d, t_min):
        denom = d @ self.normal
        with np.errstate(divide="ignore", invalid="ignore"):
            t = ((self.point - o) @ self.normal) / denom
        return np.where((np.abs(denom) > 1e-12) & (t > t_min), t, NO_HIT)

    def local_t(self, o, d, t_min):
        return self._plane_t(o, d, t_min), None

    def normals(self, o, d, t, aux=None) -> NDArray[np.float64]:
        """One normal for every hit, (M⁻¹)ᵀ n in world space (a view, read-only)."""
        world = self.normal if self.identity else normalise(self.normal @ self.inverse[:3, :3])
        return np.broadcast_to(world, (len(t), 3))

    def local_normals(self, p):
        return np.broadcast_to(self.normal, p.shape)

    def axes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Two unit vectors spanning the plane, in its own frame."""
        n = self.normal
        helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        u = normalise(np.cross(helper, n))
        return u, np.cross(n, u)

    def surface_uv(self, p: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
        """In-plane coordinates (u, v), object units, of world points ``p`` (n, 3) on the
        surface, from its ``point`` (for textures)."""
        local = p if self.identity else p @ self.to_local + self.inverse[:3, 3]
        u, v = self.axes()
        offset = local - self.point
        return offset @ u, offset @ v


@dataclass(eq=False)
class Rectangle(Plane):
    u: NDArray[np.float64] = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    v: NDArray[np.float64] = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    half_size: tuple[float, float] = (0.5, 0.5)

    def local_t(self, o, d, t_min):
        t = self._plane_t(o, d, t_min)
        finite = np.isfinite(t)
        p = o + np.where(finite, t, 0.0)[:, None] * d - self.point
        inside = (np.abs(p @ self.u) <= self.half_size[0]) & (
            np.abs(p @ self.v) <= self.half_size[1]
        )
        return np.where(finite & inside, t, NO_HIT), None

    def axes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The rectangle's width and height directions, in its own frame."""
        return self.u, self.v


@dataclass(eq=False)
class Box(SceneObject):
    lo: NDArray[np.float64] = field(default_factory=lambda: -np.ones(3))
    hi: NDArray[np.float64] = field(default_factory=lambda: np.ones(3))

    def local_t(self, o, d, t_min):
        with np.errstate(divide="ignore", invalid="ignore"):
            inv = 1.0 / d
            t0 = (self.lo - o) * inv
            t1 = (self.hi - o) * inv
        t0, t1 = np.nan_to_num(t0, nan=-np.inf), np.nan_to_num(t1, nan=np.inf)
        t_enter = np.max(np.minimum(t0, t1), axis=1)
        t_exit = np.min(np.maximum(t0, t1), axis=1)
        t = np.where(t_enter > t_min, t_enter, t_exit)
        return np.where((t_enter <= t_exit) & (t > t_min), t, NO_HIT), None

    def local_normals(self, p):
        centre = (self.lo + self.hi) / 2
        half = (self.hi - self.lo) / 2
        q = (p - centre) / half  # the hit face has |q| = 1 on its axis
        axis = np.argmax(np.abs(q), axis=1)
        n = np.zeros_like(p)
        n[np.arange(len(p)), axis] = np.sign(q[np.arange(len(p)), axis])
        return n


@dataclass(eq=False)
class Mesh(SceneObject):
    """A triangle mesh (already in world space). Flat: each triangle's face normal; smooth:
    ``corner_normals`` interpolated across each triangle (default the mesh's vertex normals
    at its faces)."""

    mesh: object = None
    smooth: bool = False
    corner_normals: NDArray[np.float64] | None = None
    """(triangles, 3, 3) world unit normals at each triangle's three corners (smooth)."""
    note: str = ""
    """How the normals were chosen, when the scene did not say (a load note)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        self._intersector = None
        if self.smooth and self.corner_normals is None:
            faces = np.asarray(self.mesh.faces)
            self.corner_normals = np.asarray(self.mesh.vertex_normals, dtype=np.float64)[faces]

    @property
    def intersector(self):
        """trimesh's ray intersector of the mesh (Embree-backed when embreex is importable),
        made on first use: the compiled ray engine has its own BVH."""
        if self._intersector is None:
            self._intersector = self.mesh.ray
        return self._intersector

    @property
    def closed(self) -> bool:
        """Whether the mesh is watertight (encloses a volume: refraction needs one)."""
        return bool(self.mesh.is_watertight)

    def intersect(self, o, d, t_min):
        t = np.full(len(o), NO_HIT)
        triangle = np.full(len(o), -1, dtype=np.int64)
        if len(o) == 0:
            return t, triangle
        tri, ray, loc = self.intersector.intersects_id(
            o + np.reshape(t_min, (-1, 1)) * d, d, multiple_hits=False, return_locations=True
        )
        t[ray] = np.einsum("ij,ij->i", loc - o[ray], d[ray]) / np.einsum("ij,ij->i", d[ray], d[ray])
        triangle[ray] = tri
        return t, triangle

    def normals(self, o, d, t, aux=None):
        if not self.smooth:
            return np.asarray(self.mesh.face_normals)[aux]
        import trimesh

        corners = np.asarray(self.mesh.triangles)[aux]
        bary = trimesh.triangles.points_to_barycentric(corners, o + t[:, None] * d)
        return normalise(np.einsum("ij,ijk->ik", bary, self.corner_normals[aux]))


CREASE_ANGLE_DEG = 30.0
"""Default crease angle (degrees) of a mesh without normals: an edge whose two faces'
normals differ by more stays sharp (Blender's auto-smooth default is 30°), so a prism or a
cube keeps its facets and a finely tessellated sphere is smooth."""


def crease_corner_normals(mesh, crease_deg: float) -> NDArray[np.float64]:
    """
    Unit normals at every triangle corner of a mesh, smoothed only across edges below a
    crease angle (as Blender's auto-smooth and 3ds Max's smoothing groups do).

    An edge is smooth where its two triangles' normals differ by at most ``crease_deg``.
    Around each vertex, the corners joined through smooth edges form one smoothing group;
    a corner's normal is its group's mean face normal, weighted by each triangle's angle at
    the vertex (Thürrner & Wüthrich 1998, trimesh's vertex-normal weights). With every edge
    smooth (180°) this is trimesh's vertex normal at every corner of a manifold vertex; with
    every edge sharp each corner gets its face normal. Triangles of zero area add nothing,
    and a corner left with no weight takes its face normal.

    Parameters
    ----------
    mesh : trimesh.Trimesh
        The triangles (vertices shared between faces: only shared edges can be smooth).
    crease_deg : float
        Largest angle between two faces' normals, degrees, smoothed across.

    Returns
    -------
    numpy.ndarray
        (triangles, 3, 3) unit normals: [f, i] at corner i of triangle f.

    Examples
    --------
    >>> import trimesh
    >>> cube = trimesh.creation.box()
    >>> corners = crease_corner_normals(cube, 30)  # every corner keeps its face's normal
    >>> bool(np.allclose(corners, cube.face_normals[:, None, :]))
    True
    >>> corners = crease_corner_normals(cube, 120)  # 90° edges smoothed: (±1, ±1, ±1)/√3
    >>> np.abs(corners[0, 0]).round(4).tolist()
    [0.5774, 0.5774, 0.5774]
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    faces = np.asarray(mesh.faces, dtype=np.int64)
    normals = np.asarray(mesh.face_normals, dtype=np.float64)
    count = 3 * len(faces)
    corner_face = np.repeat(np.arange(len(faces)), 3)
    valid = np.einsum("ij,ij->i", normals, normals) > 0.5  # degenerate faces: zero normals
    weight = np.where(valid[corner_face], np.nan_to_num(np.ravel(mesh.face_angles)), 0.0)
    # Join the two corners at each end of every smooth edge (same vertex, the two faces).
    pairs = np.asarray(mesh.face_adjacency, dtype=np.int64).reshape(-1, 2)
    edges = np.asarray(mesh.face_adjacency_edges, dtype=np.int64).reshape(-1, 2)
    smooth = _smooth_edges(normals, pairs, crease_deg)
    pairs, edges = pairs[smooth], edges[smooth]
    a, b = [], []
    for end in range(2):  # the edge's two vertices; a corner is 3 · face + its place
        vertex = edges[:, end, None]
        a.append(3 * pairs[:, 0] + np.argmax(faces[pairs[:, 0]] == vertex, axis=1))
        b.append(3 * pairs[:, 1] + np.argmax(faces[pairs[:, 1]] == vertex, axis=1))
    a, b = np.concatenate(a), np.concatenate(b)
    graph = coo_matrix((np.ones(len(a)), (a, b)), shape=(count, count))
    _, group = connected_components(graph, directed=False)
    summed = np.stack(
        [np.bincount(group, weight * normals[corner_face, k], minlength=count) for k in range(3)],
        axis=1,
    )[group]
    length = np.linalg.norm(summed, axis=1)
    empty = length == 0
    summed[empty], length[empty] = normals[corner_face[empty]], 1.0
    return (summed / length[:, None]).reshape(-1, 3, 3)


def _smooth_edges(
    normals: NDArray[np.float64], pairs: NDArray[np.int64], crease_deg: float
) -> NDArray[np.bool_]:
    """Which adjacent face pairs (E, 2) meet at a smooth edge: their normals differ by at
    most ``crease_deg`` degrees."""
    cos = np.einsum("ij,ij->i", normals[pairs[:, 0]], normals[pairs[:, 1]])
    return cos >= math.cos(math.radians(crease_deg))


def sharp_edges(mesh, crease_deg: float) -> tuple[int, int]:
    """(edges kept sharp, edges shared by two triangles) of a trimesh.Trimesh at a crease
    angle of ``crease_deg`` degrees (:func:`crease_corner_normals`)."""
    pairs = np.asarray(mesh.face_adjacency, dtype=np.int64).reshape(-1, 2)
    smooth = _smooth_edges(np.asarray(mesh.face_normals), pairs, crease_deg)
    return int(np.count_nonzero(~smooth)), len(pairs)


# --- parsing -----------------------------------------------------------------------------


def transform_matrix(t: Table) -> NDArray[np.float64]:
    """The object→world matrix of an optional ``transform`` sub-table."""
    raw = t.raw("transform", None)
    if raw is None:
        return np.eye(4)
    tt = Table(raw, f"{t.where} transform")
    scale_value = tt.raw("scale", 1.0)
    if isinstance(scale_value, int | float) and not isinstance(scale_value, bool):
        scale = np.full(3, float(scale_value))
    else:
        tt.used.discard("scale")
        scale = np.array(numbers(tt, "scale", 3))
    magnitude = np.abs(scale)
    if not (np.all(np.isfinite(scale)) and np.all((magnitude >= 1e-6) & (magnitude <= 1e6))):
        raise tt.error(
            "scale", f"expected scale factors with 1e-06 <= |s| <= 1e+06, found {scale_value!r}"
        )
    rx, ry, rz = (math.radians(a) for a in numbers(tt, "rotate", 3, [0, 0, 0]))
    translate = numbers(tt, "translate", 3, [0, 0, 0])
    if max(map(abs, translate)) > COORDINATE_LIMIT:
        raise tt.error(
            "translate", f"expected coordinates within ±{COORDINATE_LIMIT:g}, found {translate}"
        )
    tt.finish()

    def rot(axis: int, angle: float) -> NDArray[np.float64]:
        c, s = math.cos(angle), math.sin(angle)
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        m = np.eye(3)
        m[i, i], m[i, j], m[j, i], m[j, j] = c, -s, s, c
        return m

    linear = rot(2, rz) @ rot(1, ry) @ rot(0, rx) @ np.diag(scale)
    matrix = np.eye(4)
    matrix[:3, :3] = linear
    matrix[:3, 3] = translate
    return matrix


def parse_object(
    data: object, where: str, material_names: list[str], base_dir: Path | None
) -> SceneObject:
    """A validated scene object from an ``[[objects]]`` table."""
    from ..errors import suggest

    t = Table(data, where)
    if not t.has("kind"):
        raise t.missing("kind", f"one of {', '.join(OBJECT_KINDS)}")
    kind = t.string("kind", choices=OBJECT_KINDS)
    if not t.has("material"):
        raise t.missing("material", "the name of a [[materials]] entry")
    name = t.string("material")
    if name not in material_names:
        raise t.error(
            "material",
            f"unknown material {name!r}{suggest(name, material_names)}; the scene has "
            f"{', '.join(map(repr, material_names)) or 'none'}",
        )
    material = material_names.index(name)
    matrix = transform_matrix(t)
    label = t.string("name") if t.has("name") else f"{kind} {where.rsplit('#', 1)[-1]} ({name})"
    if kind == "sphere":
        obj = Sphere(
            material,
            label,
            matrix,
            t.vector("center", [0, 0, 0]),
            t.number("radius", None, minimum=MIN_SIZE, maximum=COORDINATE_LIMIT),
        )
    elif kind == "plane":
        obj = Plane(
            material,
            label,
            matrix,
            t.vector("point", [0, 0, 0]),
            t.vector("normal", [0, 1, 0], unit=True),
        )
    elif kind == "rectangle":
        normal = t.vector("normal", [0, 0, 1], unit=True)
        up = t.vector("up", [0, 1, 0], unit=True)
        v = up - (up @ normal) * normal
        if np.linalg.norm(v) < 1e-9:
            raise t.error("up", "must not be parallel to the normal")
        v /= np.linalg.norm(v)
        size = numbers(t, "size", 2, None)
        if min(size) < MIN_SIZE or max(size) > COORDINATE_LIMIT:
            raise t.error(
                "size",
                f"expected a width and height in [{MIN_SIZE:g}, {COORDINATE_LIMIT:g}], found "
                f"{list(size)}",
            )
        obj = Rectangle(
            material,
            label,
            matrix,
            t.vector("center", [0, 0, 0]),
            normal,
            np.cross(v, normal),
            v,
            (size[0] / 2, size[1] / 2),
        )
    elif kind == "box":
        lo, hi = t.vector("min", None), t.vector("max", None)
        if np.any(hi - lo < MIN_SIZE):
            raise t.error(
                "max",
                f"expected max > min on every axis (by {MIN_SIZE:g} at least), found min "
                f"{list(lo)} max {list(hi)}",
            )
        obj = Box(material, label, matrix, lo, hi)
    else:
        obj = _load_mesh(t, material, label, matrix, base_dir)
    t.finish()
    return obj


def _load_mesh(t: Table, material: int, label: str, matrix, base_dir: Path | None) -> Mesh:
    from ..errors import SpectralError
    from ..io.vertices import load_mesh_file
    from ..progress import activity

    file = t.string("file") if t.has("file") else None
    if file is None:
        raise t.missing("file", "an .obj or .ply triangle mesh")
    flat, smooth = boolean(t, "flat", False), boolean(t, "smooth", False)
    if flat and smooth:
        raise t.error("smooth", "and flat = true ask for opposite shading; give one of them")
    crease = None
    if t.has("crease_angle"):
        if flat or smooth:
            other = "flat" if flat else "smooth"
            raise t.error(
                "crease_angle", f"and {other} = true both choose the shading; give one of them"
            )
        crease = t.number("crease_angle", minimum=0.0, maximum=180.0)
    path = Path(file).expanduser()
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    if path.suffix.lower() not in (".obj", ".ply"):
        raise t.error("file", f"expected an .obj or .ply file, found {file!r}")
    if not path.exists():
        raise t.error("file", f"mesh file {str(path)!r} does not exist")
    try:
        with activity(f"loading {path.name}"):
            mesh = load_mesh_file(path)
    except SpectralError as exc:
        raise t.error("file", str(exc)) from None
    areas = np.asarray(mesh.area_faces)
    if np.all(areas <= 0):
        raise t.error("file", f"{str(path)!r}: every triangle is degenerate (zero area)")
    faces = np.asarray(mesh.faces)
    note = ""
    # Normals are chosen before the transform, which maps them by (M⁻¹)ᵀ.
    if flat:
        corners = None
    elif smooth or (crease is None and mesh.metadata.get("spectral_file_normals")):
        # The file's vertex normals, or (smooth = true without them) trimesh's from every
        # face around each vertex.
        corners = np.asarray(mesh.vertex_normals, dtype=np.float64)[faces]
    else:  # the file's normals, if any, set aside when crease_angle is given
        chosen = crease is not None
        crease = CREASE_ANGLE_DEG if crease is None else crease
        corners = crease_corner_normals(mesh, crease)
        if not chosen:
            sharp, edges = sharp_edges(mesh, crease)
            note = (
                f"mesh {path.name}: no normals in the file; smoothed below a {crease:g}° crease "
                f"({sharp} of {edges} edges kept sharp; crease_angle = A, flat = true or "
                "smooth = true chooses)"
            )
    mesh.apply_transform(matrix)
    if corners is not None:
        corners = normalise(corners @ np.linalg.inv(matrix[:3, :3]))
    return Mesh(material, label, np.eye(4), mesh, corners is not None, corners, note)
