"""The path integrator's compiled samples: a render's tables packed for the kernel
(:mod:`spectral.renderer.path_kernel`) and the kernel run on a thread per core.

On the compiled backend (:mod:`spectral.backend`) :func:`spectral.renderer.path.trace_samples`
hands the samples to :func:`trace_samples_compiled`: the same paths, random numbers and
decisions as :func:`spectral.renderer.path.trace_paths`, so the same image to rounding
(tests/test_path_kernel.py), without Python per depth.

Packed layout (named tuples of C-contiguous arrays, lengths in world units):

- ``Bvh``: the ray engine's BVH over every shape (:meth:`spectral.rays.RayEngine.bvh_tables`;
  the one the engine falls back on when Embree holds the meshes).
- ``Geometry`` per object k: ``kinds``, ``shapes`` (the engine's rows: transform and
  parameters, which also give transformed spheres' and boxes' normals), ``flat_normal``
  a plane's or rectangle's world normal, ``mesh_first`` /
  ``mesh_count`` a mesh's rows in the per-triangle tables ``face_normal``, ``corners``,
  ``corner_normal`` (vertex normals of each face's corners), ``face_cdf`` (the area CDF
  within its mesh), ``mesh_smooth``; ``material``; ``uv_axes``, ``uv_point`` a plane's
  surface coordinates (checker textures); ``light_pdf`` 1/area (m⁻²) of an area light.
- ``Surfaces`` per material: the joined :class:`~spectral.renderer.tables.ChannelTables`
  (channel axis last) and :class:`~spectral.renderer.path.Choices`, ``emits``,
  ``two_sided``, ``checker_twin`` (−1: no checker), ``checker_scale``, ``has_lobe``
  (ks ≠ 0 in some channel: without, the lobe's terms are skipped), ``fluorescent`` (the
  index of a material's matrix, −1: none), ``reradiation`` (F, C, C) the matrices
  D[out, in] over the joined channels (the RGB groups' diagonal), ``reradiation_span``
  (F, C, 2) each row's span of non-zero entries and ``emission_reradiated`` (F, M, C)
  each matrix applied to each material's emission (D @ Le); thin films: each channel's
  ``wavelength`` (nm), ``film_thickness`` (M,) nm (NaN: none; at the gradient's origin),
  the gradient's ``film_change`` (M,) nm, ``film_origin`` (M, 3) and ``film_axis`` (M, 3)
  (zeros: constant; :func:`spectral.scene.materials_kernel.film_thickness_at`),
  ``film_n`` (M, C), and the
  branch probability's ``film_n_bands`` (M, Nλ) at the spectral ``band_wavelength`` (Nλ,);
  a rough conductor's or dielectric's GGX ``roughness`` (M,) (0: smooth) and the point,
  spot and directional lights' amounts per channel ``light`` (L, C), which its BRDF
  multiplies.
- ``DirectLights``: the point, spot and directional lights, the direct tiles' table too
  (:class:`spectral.renderer.tables.DirectLights`, built by
  :func:`~spectral.renderer.tables.direct_light_record`).
- ``Emitters`` per area light: object, material, area (m²), two_sided, shape kind,
  identity, object→world ``matrix`` (3×4), ``inverse3``, rectangle ``point``, ``u``,
  ``v``, ``half``, ``normal``; sphere ``center``, ``radius``.
- ``Params``: the seed's ``key``, ``eps``, ``offset`` (in eps), ``max_depth``,
  ``rr_depth``, hero ``tolerance`` (radians), ``stack_size``, the ``sampler``'s code
  (:func:`spectral.renderer.sampler.sampler_code`), a thin film's ``min_film_choice``
  (:attr:`spectral.renderer.path.Choices.min_film_choice`).

The kernel's argument ``films`` is True where some object is a thin film
(:func:`spectral.renderer.shadows.has_films`: only then do shadow rays walk through
objects, :func:`spectral.renderer.path_kernel.shadow_transmittance`) and None elsewhere: a
type, so numba compiles a scene without films a kernel without the walk (as fast as
before films passed light), and the first scene with films its own specialisation. The
next, ``non_phong``, is True where some material is not Phong's or fluoresces
(:func:`has_non_phong`) and None where every one is Phong's alone: a specialisation with
the Phong branches alone, as fast per sample and less than half the compile. Diffuse
scenes (:func:`wave_fits`, the Cornell box) take the kernel's fast path instead, the same
paths in waves of lanes (:mod:`spectral.renderer.wave_kernel`). Whether a scene's form is
compiled is asked of that form (:func:`kernels`).
"""

from __future__ import annotations

import weakref
from collections import namedtuple

import numpy as np
from numpy.typing import NDArray

from ..backend import kernel_record
from ..scene.lights import area_lights
from ..scene.shapes import Mesh, Plane, Rectangle, Sphere
from ..spectra.bispectral import nonzero_spans, reradiated
from .tables import direct_light_record

MIN_PIECE = 256  # camera samples per task at least: below, the hand-off costs more
PIECES_PER_THREAD = 8  # paths differ in cost: several pieces per thread balance them

Bvh = namedtuple(
    "Bvh",
    "wide_box wide_child node_first node_count prim_object prim_id tri shapes kinds planes",
)
Geometry = namedtuple(
    "Geometry",
    "kinds shapes flat_normal mesh_first mesh_count mesh_smooth face_normal "
    "corners corner_normal face_cdf material uv_axes uv_point light_pdf",
)
Surfaces = namedtuple(
    "Surfaces",
    "diffuse specular mirror n k transmittance emission light_diffuse light_specular "
    "environment background band kind exponent p_diffuse p_lobe p_mirror survival eta "
    "n_bands dispersive emits two_sided checker_twin checker_scale has_lobe fluorescent "
    "reradiation reradiation_span emission_reradiated wavelength film_thickness film_n "
    "film_n_bands band_wavelength roughness light film_change film_origin film_axis",
)
SURFACES = {
    "diffuse": "f8 2", "specular": "f8 2", "mirror": "f8 2", "n": "f8 2", "k": "f8 2",
    "transmittance": "f8 2", "emission": "f8 2", "light_diffuse": "f8 3",
    "light_specular": "f8 3", "environment": "f8 1", "background": "f8 1", "band": "i8 2",
    "kind": "i8 1", "exponent": "f8 1", "p_diffuse": "f8 1", "p_lobe": "f8 1",
    "p_mirror": "f8 1", "survival": "f8 1", "eta": "f8 1", "n_bands": "f8 2",
    "dispersive": "b1 1", "emits": "b1 1", "two_sided": "b1 1", "checker_twin": "i8 1",
    "checker_scale": "f8 1", "has_lobe": "b1 1", "fluorescent": "i8 1", "reradiation": "f8 3",
    "reradiation_span": "i8 3", "emission_reradiated": "f8 3", "wavelength": "f8 1",
    "film_thickness": "f8 1", "film_n": "f8 2", "film_n_bands": "f8 2", "band_wavelength": "f8 1",
    "roughness": "f8 1", "light": "f8 2", "film_change": "f8 1", "film_origin": "f8 2",
    "film_axis": "f8 2",
}  # fmt: skip
"""The dtype and dimensions of every field of :data:`Surfaces` (checked by name when
packed: :func:`spectral.backend.kernel_record`)."""
BVH = {
    "wide_box": "f8 3", "wide_child": "i4 2", "node_first": "i4 1", "node_count": "i4 1",
    "prim_object": "i4 1", "prim_id": "i4 1", "tri": "f8 2", "shapes": "f8 2", "kinds": "i4 1",
    "planes": "i4 1",
}  # fmt: skip
GEOMETRY = {
    "kinds": "i8 1", "shapes": "f8 2", "flat_normal": "f8 2", "mesh_first": "i8 1",
    "mesh_count": "i8 1", "mesh_smooth": "b1 1", "face_normal": "f8 2", "corners": "f8 3",
    "corner_normal": "f8 3", "face_cdf": "f8 1", "material": "i8 1", "uv_axes": "f8 3",
    "uv_point": "f8 2", "light_pdf": "f8 1",
}  # fmt: skip
EMITTERS = {
    "object": "i8 1", "material": "i8 1", "area": "f8 1", "two_sided": "b1 1", "shape": "i8 1",
    "identity": "b1 1", "matrix": "f8 3", "inverse3": "f8 3", "point": "f8 2", "u": "f8 2",
    "v": "f8 2", "half": "f8 2", "normal": "f8 2", "center": "f8 2", "radius": "f8 1",
}  # fmt: skip
PARAMS = {
    "key": "u8", "eps": "f8", "offset": "f8", "max_depth": "i8", "rr_depth": "i8",
    "tolerance": "f8", "stack_size": "i8", "sampler": "i8", "min_film_choice": "f8",
}  # fmt: skip
"""The dtype and dimensions of every field of the other tables, as :data:`SURFACES`."""
Emitters = namedtuple(
    "Emitters",
    "object material area two_sided shape identity matrix inverse3 point u v half normal "
    "center radius",
)
Params = namedtuple(
    "Params", "key eps offset max_depth rr_depth tolerance stack_size sampler min_film_choice"
)


def kernels(scene=None) -> tuple:
    """The path kernel's numba dispatchers (what a compiled path render runs besides the
    ray engine's); for a ``scene``, the kernel's form that scene runs
    (:class:`spectral.backend.KernelForm`: :func:`kernel_form`'s argument types)."""
    from ..backend import KernelForm
    from .path_kernel import path_kernel

    if scene is None:
        return (path_kernel,)
    if wave_fits(scene):
        from .sampler import INDEPENDENT, sampler_code
        from .wave_kernel import wave_kernel

        sobol = sampler_code(scene.settings.sampler) != INDEPENDENT  # its form: None-typed
        lanes = lanes_fit(scene)
        return (KernelForm(wave_kernel, (("independent", sobol), ("walk", lanes))),)
    films, non_phong = kernel_form(scene)
    return (KernelForm(path_kernel, (("films", films is None), ("non_phong", non_phong is None))),)


def wave_fits(scene) -> bool:
    """Whether the path kernel's fast path for diffuse scenes
    (:mod:`spectral.renderer.wave_kernel`) traces ``scene``: every material Phong's,
    diffuse only (no lobe, no mirror term) and not fluorescent, no thin film, no point,
    spot or directional light, and area lights that are rectangles or spheres."""
    from ..rgbmodel.inputs import prepare
    from .shadows import has_films

    scene = prepare(scene)  # colours given as RGB made spectra (once per scene), as a render does
    if has_non_phong(scene) or has_films(scene) or direct_light_record(scene).kind.shape[0]:
        return False
    if not all(isinstance(light.shape, (Rectangle, Sphere)) for light in area_lights(scene)):
        return False
    return all(_diffuse_only(m) for m in scene.materials)


def _diffuse_only(material) -> bool:
    """Whether a Phong material (of a prepared scene) has no lobe and no mirror term (its
    specular spectrum, or its kr, 0 everywhere); False where its specular colour is the
    diffuse one (``metal``)."""
    if material.specular is None or material.metal or np.any(material.specular.values):
        return False
    return material.mirror is None or not np.any(material.mirror.values)


def compile_cpu_s(scene=None) -> float:
    """About how long a first path render's kernels take to compile for ``scene``, CPU s
    (``bench_startup.py --compile``, ``spectral compile``'s groups, on this project's 2-core
    machines): the fast path for diffuse scenes 15, the Phong-only form 8, a general one 23."""
    if scene is None or has_non_phong(scene):
        return 23.0
    return 15.0 if wave_fits(scene) else 8.0


def kernel_form(scene) -> tuple[bool | None, bool | None]:
    """The path kernel's ``films`` and ``non_phong`` arguments for ``scene``: True where it
    has thin-film objects (:func:`spectral.renderer.shadows.has_films`) and where some
    material is not Phong's or fluoresces (:func:`has_non_phong`), None where not — types,
    so that numba compiles each form apart."""
    from .shadows import has_films

    return (True if has_films(scene) else None), (True if has_non_phong(scene) else None)


def _c(a, dtype=np.float64) -> NDArray:
    return np.ascontiguousarray(a, dtype=dtype)


def _geometry(scene, engine, emitters) -> Geometry:
    objects = scene.objects
    k_count = len(objects)
    flat_normal = np.zeros((k_count, 3))
    mesh_first = np.zeros(k_count, dtype=np.int64)
    mesh_count = np.zeros(k_count, dtype=np.int64)
    mesh_smooth = np.zeros(k_count, dtype=np.bool_)
    uv_axes = np.zeros((k_count, 2, 3))
    uv_point = np.zeros((k_count, 3))
    face_normal, corners, corner_normal, cdf = [np.zeros((0, 3))], [np.zeros((0, 3, 3))], [
        np.zeros((0, 3, 3))], [np.zeros(0)]  # fmt: skip
    rows = 0
    for k, obj in enumerate(objects):
        if isinstance(obj, Mesh):
            tri = np.asarray(obj.mesh.triangles, dtype=np.float64)
            mesh_first[k], mesh_count[k], mesh_smooth[k] = rows, len(tri), obj.smooth
            rows += len(tri)
            corners.append(tri)
            face_normal.append(np.asarray(obj.mesh.face_normals, dtype=np.float64))
            if obj.smooth:
                corner_normal.append(obj.corner_normals)
            else:
                corner_normal.append(np.zeros((len(tri), 3, 3)))
            areas = np.asarray(obj.mesh.area_faces)
            cdf.append(np.cumsum(areas) / areas.sum())
        elif isinstance(obj, Plane):  # and rectangles: one world normal (Plane.normals)
            flat_normal[k] = obj.normals(None, None, np.zeros(1))[0]
            uv_axes[k] = np.stack(obj.axes())
            uv_point[k] = obj.point
    light_pdf = np.zeros(k_count)
    for light in emitters:
        light_pdf[light.object] = 1.0 / light.area
    return kernel_record(
        Geometry, GEOMETRY,
        kinds=_c(engine.kinds, np.int64), shapes=_c(engine.shapes), flat_normal=_c(flat_normal),
        mesh_first=mesh_first, mesh_count=mesh_count, mesh_smooth=mesh_smooth,
        face_normal=_c(np.concatenate(face_normal)), corners=_c(np.concatenate(corners)),
        corner_normal=_c(np.concatenate(corner_normal)), face_cdf=_c(np.concatenate(cdf)),
        material=_c([o.material for o in objects], np.int64), uv_axes=_c(uv_axes),
        uv_point=_c(uv_point), light_pdf=light_pdf,
    )  # fmt: skip


def _surfaces(scene, tables, choices) -> Surfaces:
    m_count = len(scene.materials)
    twin = np.full(m_count, -1, dtype=np.int64)
    scale = np.ones(m_count)
    for m, material in enumerate(scene.materials):
        if material.checker is not None:
            twin[m], scale[m] = material.checker.twin, material.checker.scale
    n_bands = choices.n_bands if choices.n_bands is not None else np.ones((m_count, 1))
    dispersive = choices.dispersive if choices.dispersive is not None else np.zeros(m_count)
    return kernel_record(
        Surfaces, SURFACES,
        diffuse=_c(tables.diffuse), specular=_c(tables.specular), mirror=_c(tables.mirror),
        n=_c(tables.n), k=_c(tables.k), transmittance=_c(tables.transmittance),
        emission=_c(tables.emission), light_diffuse=_c(tables.phong.diffuse),
        light_specular=_c(tables.phong.specular), environment=_c(tables.environment),
        background=_c(tables.background), band=_c(tables.band, np.int64),
        kind=_c(choices.kind, np.int64), exponent=_c(choices.exponent),
        p_diffuse=_c(choices.p_diffuse), p_lobe=_c(choices.p_lobe),
        p_mirror=_c(choices.p_mirror), survival=_c(choices.survival), eta=_c(choices.eta),
        n_bands=_c(n_bands), dispersive=_c(dispersive, np.bool_),
        emits=_c(tables.emission.max(axis=1) > 0, np.bool_),
        two_sided=_c([m.two_sided for m in scene.materials], np.bool_),
        checker_twin=twin, checker_scale=scale,
        has_lobe=_c(np.any(tables.specular != 0, axis=1), np.bool_),
        fluorescent=_c(tables.fluorescent, np.int64), reradiation=_c(tables.reradiation),
        reradiation_span=nonzero_spans(tables.reradiation),
        emission_reradiated=_c(emission_reradiated(tables)), wavelength=_c(tables.wavelength),
        film_thickness=_c(tables.film_thickness), film_n=_c(tables.film_n),
        film_n_bands=_c(choices.film_n_bands), band_wavelength=_c(choices.band_wavelength),
        roughness=_c(tables.roughness), light=_c(tables.light),
        film_change=_c(tables.film_change), film_origin=_c(tables.film_origin),
        film_axis=_c(tables.film_axis),
    )  # fmt: skip


def emission_reradiated(tables) -> NDArray[np.float64]:
    """D_f @ Le_m, (F, M, C): each fluorescent matrix applied to each material's emission
    (the diffuse part of next-event estimation to an area light at a fluorescent hit), by
    the one product, row by row as the numpy integrator makes it."""
    f_count, m_count = tables.reradiation.shape[0], tables.emission.shape[0]
    out = np.zeros((f_count, m_count, tables.emission.shape[1]))
    for f in range(f_count):
        for m in range(m_count):
            if tables.emission[m].any():
                out[f, m] = reradiated(tables.emission[m], tables.reradiation[f])
    return out


def _emitters(emitters) -> Emitters:
    from ..rays import kernels as K

    e = len(emitters)
    shape = np.zeros(e, dtype=np.int64)
    identity = np.ones(e, dtype=np.bool_)
    matrix, inverse3 = np.zeros((e, 3, 4)), np.zeros((e, 3, 3))
    point, u, v, normal, center = (np.zeros((e, 3)) for _ in range(5))
    half, radius = np.zeros((e, 2)), np.zeros(e)
    for i, light in enumerate(emitters):
        obj = light.shape
        identity[i] = obj.identity
        matrix[i], inverse3[i] = obj.matrix[:3, :4], obj.inverse[:3, :3]
        if isinstance(obj, Rectangle):
            shape[i] = K.RECTANGLE
            point[i], u[i], v[i] = obj.point, obj.u, obj.v
            half[i], normal[i] = obj.half_size, obj.normal
        elif isinstance(obj, Sphere):
            shape[i] = K.SPHERE
            center[i], radius[i] = obj.center, obj.radius
        else:
            shape[i] = K.MESH
    return kernel_record(
        Emitters, EMITTERS,
        object=_c([li.object for li in emitters], np.int64),
        material=_c([li.material for li in emitters], np.int64),
        area=_c([li.area for li in emitters]),
        two_sided=_c([li.two_sided for li in emitters], np.bool_), shape=shape,
        identity=identity, matrix=_c(matrix), inverse3=_c(inverse3), point=_c(point), u=_c(u),
        v=_c(v), half=_c(half), normal=_c(normal), center=_c(center), radius=_c(radius),
    )  # fmt: skip


def pack(setup) -> tuple:
    """The kernel's tables of a :class:`~spectral.renderer.path.PathSetup` (see the
    module notes): (Bvh, Geometry, Surfaces, DirectLights, Emitters, Params)."""
    from ..rays.selection import choose_engine
    from .raycast import OFFSET
    from .sampler import sampler_code, seed_key

    scene = setup.scene
    engine = choose_engine(scene, "compiled")  # the compiled engine: the kernel walks its BVH
    bvh_tables = engine.bvh_tables()
    # bvh_tables' documented order (RayEngine.bvh_tables), each field checked by name
    bvh = kernel_record(Bvh, BVH, **dict(zip(Bvh._fields, bvh_tables[:-1], strict=True)))
    emitters = area_lights(scene)
    key = seed_key(setup.seed)
    params = kernel_record(
        Params, PARAMS,
        key=np.uint64(key), eps=float(setup.eps), offset=float(OFFSET),
        max_depth=int(scene.settings.max_depth), rr_depth=int(setup.rr_depth),
        tolerance=float(setup.choices.tolerance), stack_size=int(bvh_tables[-1]),
        sampler=int(sampler_code(setup.sampler)),
        min_film_choice=float(setup.choices.min_film_choice),
    )  # fmt: skip
    return (
        bvh,
        _geometry(scene, engine, emitters),
        _surfaces(scene, setup.tables, setup.choices),
        direct_light_record(scene),
        _emitters(emitters),
        params,
    )


_PACKED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_FORMS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
_LANES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def has_non_phong(scene) -> bool:
    """Whether some material of ``scene`` is not Phong's (a mirror, metal, glass or thin
    film: its packed ``kind``) or fluoresces (its packed ``fluorescent``): where none is, the
    path kernel runs its specialisation without those branches."""
    return any(m.kind != "phong" or m.fluorescence is not None for m in scene.materials)


def setup_form(setup) -> tuple[bool | None, bool | None, bool]:
    """(:func:`kernel_form`'s ``films``, ``non_phong``; whether :func:`wave_fits`) of a
    setup's scene, decided once per setup (a render's batches each ask)."""
    form = _FORMS.get(setup)
    if form is None:
        form = _FORMS[setup] = (*kernel_form(setup.scene), wave_fits(setup.scene))
    return form


def lanes_fit(scene) -> bool:
    """Whether the wave form tests ``scene``'s rays in lanes against every primitive (its
    triangles and analytic shapes, planes included, at most
    :data:`~spectral.rays.kernels.LANE_PRIMS`) rather than walking them through the BVH."""
    from ..rays import kernels as K

    count = sum(len(o.mesh.faces) if isinstance(o, Mesh) else 1 for o in scene.objects)
    return count <= K.LANE_PRIMS


def lanes_order(bvh) -> NDArray[np.int64]:
    """The order the wave form tests a packed ``bvh``'s primitives in, its rays in lanes
    (:func:`spectral.rays.kernels.lane_order`)."""
    from ..rays import kernels as K

    return K.lane_order(bvh.prim_object, bvh.prim_id, bvh.planes)


def wave_walk(setup) -> tuple[bool | None, NDArray[np.int64]]:
    """The wave form's ``walk`` and ``order`` for a setup's scene, decided once per setup:
    (None, :func:`lanes_order`) where :func:`lanes_fit` (its rays in lanes), else (True,
    an empty order: its rays walk the BVH)."""
    form = _LANES.get(setup)
    if form is None:
        if lanes_fit(setup.scene):
            form = None, lanes_order(packed(setup)[0])
        else:
            form = True, np.zeros(0, dtype=np.int64)
        _LANES[setup] = form
    return form


def packed(setup) -> tuple:
    """:func:`pack` of ``setup``, made once per setup (a render, or a Dask worker's copy)."""
    tables = _PACKED.get(setup)
    if tables is None:
        tables = _PACKED[setup] = pack(setup)
    return tables


def trace_samples_compiled(
    setup,
    o: NDArray[np.float64],
    d: NDArray[np.float64],
    sample: NDArray[np.intp],
    per_pixel: int = 1,
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """:func:`spectral.renderer.path.trace_samples` by the compiled kernel: (object id each
    camera ray hits first, −1: none; radiance (n, C) of its path, W·sr⁻¹·m⁻²·nm⁻¹ per
    channel, or with ``per_pixel`` > 1 the sum of each run of that many, (n / per_pixel,
    C)), in pieces of whole runs on a thread per core (the kernel releases the GIL)."""
    ids, radiance, _ = trace_pixel_sums_compiled(setup, o, d, sample, per_pixel, None)
    return ids, radiance


def trace_pixel_sums_compiled(
    setup,
    o: NDArray[np.float64],
    d: NDArray[np.float64],
    sample: NDArray[np.intp],
    per_pixel: int,
    y_weights: NDArray[np.float64] | None,
) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`spectral.renderer.path.trace_pixel_sums` by the compiled kernel (and, with
    ``y_weights`` None, :func:`trace_samples_compiled`: its third item is then empty)."""
    from ..backend import kernel_pool, kernel_threads
    from .path_kernel import path_kernel, path_scratch
    from .raycast import refuse_camera_in_glass
    from .sampler import INDEPENDENT
    from .wave_kernel import wave_kernel, wave_scratch

    tables = packed(setup)
    films, non_phong, wave = setup_form(setup)  # the kernel's specialisation
    n = len(o)
    if n % per_pixel:
        raise ValueError(f"{n} camera samples are not runs of {per_pixel} per pixel")
    o, d = _c(o), _c(d)
    sample = _c(sample, np.int64)
    radiance = np.zeros((n // per_pixel, setup.tables.background.shape[-1]))
    weights = np.zeros(0) if y_weights is None else _c(y_weights)
    y_sums = np.zeros((n // per_pixel if y_weights is not None else 0, 2))
    ids = np.empty(n, dtype=np.int64)
    front = np.empty(n, dtype=np.bool_)
    count = min(kernel_threads(), max(1, n // MIN_PIECE))

    _, _, mat, _, _, prm = tables
    independent = True if prm.sampler == INDEPENDENT else None  # the wave form's sampler
    walk, order = wave_walk(setup) if wave else (None, None)  # the wave form's walk

    def piece(s: int, e: int) -> None:
        rows = radiance[s // per_pixel : e // per_pixel]
        y_rows = y_sums[s // per_pixel : e // per_pixel] if len(y_sums) else y_sums
        if wave:  # the fast path for diffuse scenes: the same paths in waves of lanes
            wave_kernel(
                o[s:e], d[s:e], sample[s:e], *tables, rows, per_pixel, weights, y_rows,
                ids[s:e], front[s:e], independent, walk, order,
                *wave_scratch(radiance.shape[1], prm.stack_size),
            )  # fmt: skip
            return
        scratch = path_scratch(radiance, mat, prm)
        path_kernel(
            o[s:e], d[s:e], sample[s:e], *tables, rows, per_pixel, weights, y_rows, ids[s:e],
            front[s:e], films, non_phong, *scratch,
        )  # fmt: skip

    if count == 1:
        piece(0, n)
    else:
        pieces = min(PIECES_PER_THREAD * count, max(1, n // MIN_PIECE))
        # whole pixels in each piece: two threads never add into one row
        runs = np.linspace(0, n // per_pixel, pieces + 1).astype(np.int64)
        bounds = runs * per_pixel
        pool = kernel_pool()  # shared: the other tile thread's pieces run there too
        futures = [pool.submit(piece, bounds[i], bounds[i + 1]) for i in range(pieces)]
        for future in futures:
            future.result()
    from .raycast import Hits

    refuse_camera_in_glass(setup.scene, Hits(ids, None, None, front))
    return ids.astype(np.intp), radiance, y_sums
