"""The direct integrator's tile shading, compiled (numba): hits → normals → light geometry
→ Phong factors → the Phong sum of every model at once, without numpy's per-step arrays.

It computes, operation for operation, what the numpy shading computes (those numpy
versions stay the reference, and tests/test_tile_kernel.py holds this module's images to
them, to ~1e-12 relative, on scenes with every light kind, attenuation, textures, shadows
and both flavours). The per-ray physics is not written here: its one compiled form sits
beside its numpy reference (tests/test_twins.py holds each formula to it):

- surface normals of the analytic shapes (:func:`spectral.scene.shapes_kernel.analytic_normal`):
  :meth:`spectral.scene.shapes.SceneObject.normals` (meshes keep theirs:
  :meth:`spectral.scene.shapes.Mesh.normals` fills their rows first; checker textures:
  :func:`spectral.scene.materials.textured_materials`, in numpy before the kernel);
- light direction, distance and fall-off: :mod:`spectral.scene.lights_kernel`, beside
  :meth:`spectral.scene.lights.Light.geometry`;
- the wavelength-independent factors of :func:`spectral.renderer.phong.geometric_factors`
  (the physical flavour's BRDF, :func:`spectral.renderer.bsdf.phong_factors`, and the
  classic flavour's factors): :mod:`spectral.renderer.bsdf_kernel`, with the mirror of
  the view from :mod:`spectral.optics.fresnel_kernel`;
- shadow rays: :func:`spectral.renderer.direct.visibility` (cast by the scene's ray engine,
  :meth:`spectral.rays.engine.RayEngine.occluded`);
- the colour sum: :func:`spectral.renderer.phong.phong_sum`, over the (material, light)
  tables of every model side by side on one channel axis (3 per model, and Nλ for kept
  spectra), so one pass shades them all.

It serves the fast path on the compiled backend (:mod:`spectral.backend`); the
numpy engine (the oracle) and the per-wavelength reference path shade through numpy.
Kernels are serial, ``cache=True`` and ``nogil``, like :mod:`spectral.rays.kernels`: the
direct integrator renders tiles on a thread per core, each tile's kernels on its own
thread (``run_chunks`` splits them only over the cores the other tiles leave:
:func:`spectral.backend.kernel_threads`). A tile is: the camera rays' nearest hits (the
engine), then :func:`hit_kernel` (normals, factors, shadow rays packed), the engine's
``occluded`` on those rays in one call, and :func:`sum_kernel`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..backend import JIT, njit
from ..optics.fresnel_kernel import reflect
from ..rays import kernels as K
from ..rays.engine import RayEngine, run_chunks
from ..scene.lights_kernel import record_geometry
from ..scene.loader import Scene
from ..scene.shapes import Mesh
from ..scene.shapes_kernel import analytic_normal
from .bsdf_kernel import classic_factors, phong_factors
from .film import Samples
from .tables import PhongProducts, direct_light_record

# --- kernels -----------------------------------------------------------------------------


@njit(**JIT)
def hit_kernel(
    o, d, obj, t, kinds, shapes, mesh_normal, material, exponents, lights, physical, lobes,
    shadows, offset, diffuse, specular, shadow_o, shadow_d, shadow_t, shadow_slot,
):  # fmt: skip
    """Per camera ray that hit (``obj >= 0``) and light: the ``diffuse`` and ``specular``
    factors (n, L) before shadows, and the shadow rays to cast.

    The hit point o + t·d and its normal (:func:`_analytic_normal`; a mesh's from
    ``mesh_normal``), turned to face the ray (as ``direct.trace``); the factors as
    ``geometric_factors`` (the viewer at −d, the exponent of ``material``; ``physical``:
    Lambert and the normalised lobe; without ``lobes``, every specular table entry 0, the
    specular factor is left 0: it would only be multiplied by 0); the shadow rays as
    ``visibility`` (from the point lifted by ``offset`` along the normal, towards each
    light the normal faces), packed into ``shadow_o``, ``shadow_d``, ``shadow_t`` with
    their slot r·L + i in (n, L). Returns the number of shadow rays."""
    count = 0
    for r in range(obj.shape[0]):
        k = obj[r]
        if k < 0:
            continue
        ox, oy, oz = o[r, 0], o[r, 1], o[r, 2]
        dx, dy, dz = d[r, 0], d[r, 1], d[r, 2]
        tr = t[r]
        px, py, pz = ox + tr * dx, oy + tr * dy, oz + tr * dz
        if kinds[k] == K.MESH:
            nx, ny, nz = mesh_normal[r, 0], mesh_normal[r, 1], mesh_normal[r, 2]
        else:
            nx, ny, nz = analytic_normal(
                kinds[k], shapes[k], ox, oy, oz, dx, dy, dz, tr, px, py, pz
            )
        if nx * dx + ny * dy + nz * dz > 0:  # two-sided: shade the side the ray sees
            nx, ny, nz = -nx, -ny, -nz
        vx, vy, vz = -dx, -dy, -dz
        rx, ry, rz = reflect(dx, dy, dz, nx, ny, nz)  # the mirror of the view, reflect(−wo, n)
        p = exponents[material[r]]
        sx, sy, sz = px + nx * offset, py + ny * offset, pz + nz * offset
        for i in range(lights.kind.shape[0]):
            lx, ly, lz, _, falloff = record_geometry(lights, i, px, py, pz)
            if physical:  # the BRDF: bsdf.phong_factors
                dv, sv = phong_factors(nx, ny, nz, rx, ry, rz, lx, ly, lz, p, lobes)
            else:  # geometric_factors' classic branch
                dv, sv = classic_factors(nx, ny, nz, vx, vy, vz, lx, ly, lz, p, lobes)
            diffuse[r, i] = dv * falloff
            specular[r, i] = sv * falloff
            if shadows:
                tx, ty, tz, reach, _ = record_geometry(lights, i, sx, sy, sz)
                if nx * tx + ny * ty + nz * tz > 0:  # lights behind the surface: no ray
                    shadow_o[count, 0], shadow_o[count, 1], shadow_o[count, 2] = sx, sy, sz
                    shadow_d[count, 0], shadow_d[count, 1], shadow_d[count, 2] = tx, ty, tz
                    shadow_t[count] = reach
                    shadow_slot[count] = r * lights.kind.shape[0] + i
                    count += 1
    return count


@njit(**JIT)
def sum_kernel(
    obj, material, diffuse, specular, ambient_t, diffuse_t, specular_t, lobes, background, out
):
    """The colour sum ka·La + Σ_i (kd·E_i·D_i + ks·E_i·S_i) of every hit ray, over the
    channels of the tables (M, C) and (M, L, C) (as phong_sum, in its order; without
    ``lobes``, every ks·E_i 0, the specular terms, which add 0, are left out);
    ``background`` (C,) where the ray hit nothing."""
    channels = out.shape[1]
    for r in range(obj.shape[0]):
        if obj[r] < 0:
            for c in range(channels):
                out[r, c] = background[c]
            continue
        m = material[r]
        for c in range(channels):
            out[r, c] = ambient_t[m, c]
        for i in range(diffuse.shape[1]):
            dv, sv = diffuse[r, i], specular[r, i]
            if lobes:
                for c in range(channels):
                    out[r, c] += dv * diffuse_t[m, i, c]
                    out[r, c] += sv * specular_t[m, i, c]
            else:
                for c in range(channels):
                    out[r, c] += dv * diffuse_t[m, i, c]


# --- the tile shader ---------------------------------------------------------------------


def kernels() -> tuple:
    """The tile kernels' numba dispatchers (what a compiled direct render runs besides the
    ray engine's)."""
    return (hit_kernel, sum_kernel)


class CompiledTileShader:
    """The direct integrator's fast-path tile shading through the kernels above, for a
    scene whose ray engine is the compiled one. Built once per render from the same
    tables as the numpy path (``tables[model]`` for each model and the camera's channel,
    ``spectral_ref``, ``background``)."""

    def __init__(
        self,
        scene: Scene,
        engine: RayEngine,
        tables: dict[str, PhongProducts],
        spectral_ref: PhongProducts | None,
        background: dict[str, NDArray[np.float64]],
        eps: float,
    ) -> None:
        from ..scene.materials import textured_materials

        self._textured = textured_materials
        self.scene, self.engine, self.eps = scene, engine, eps
        parts = list(tables.values()) + ([spectral_ref] if spectral_ref else [])
        # Every model's tables side by side on the channel axis: one sum shades them all.
        self.ambient = np.ascontiguousarray(np.concatenate([p.ambient for p in parts], axis=-1))
        self.diffuse = np.ascontiguousarray(np.concatenate([p.diffuse for p in parts], axis=-1))
        self.specular = np.ascontiguousarray(np.concatenate([p.specular for p in parts], axis=-1))
        self.channels: dict[str, slice] = {}  # each model's channels on that axis
        start = 0
        for model, part in tables.items():
            width = part.ambient.shape[-1]
            self.channels[model] = slice(start, start + width)
            start += width
        back = [np.asarray(background[m], dtype=np.float64) for m in tables]
        if spectral_ref is not None:
            bands = spectral_ref.ambient.shape[-1]
            back.append(np.zeros(bands) if scene.background is None else scene.background.values)
        self.background = np.ascontiguousarray(np.concatenate(back))
        self.spectra_start = start
        self.lobes = bool(np.any(self.specular != 0))
        self.keep_spectra = spectral_ref is not None
        self.object_material = np.array([o.material for o in scene.objects], dtype=np.intp)
        self.exponents = np.array([m.exponent for m in scene.materials], dtype=np.float64)
        self.lights = direct_light_record(scene)
        self.physical = scene.settings.shading == "physical"
        self.shadows = bool(scene.settings.shadows)
        self.meshes = [k for k, o in enumerate(scene.objects) if isinstance(o, Mesh)]
        self.checkered = any(m.checker is not None for m in scene.materials)

    def __call__(self, o: NDArray[np.float64], d: NDArray[np.float64]) -> Samples:
        """Shade the camera rays ``o + t·d`` (n, 3) each (unit ``d``)."""
        scene, n = self.scene, len(o)
        o, d = np.ascontiguousarray(o), np.ascontiguousarray(d)
        obj, t, prim = self.engine.intersect(o, d, self.eps, np.inf)
        mesh_normal = np.empty((n if self.meshes else 0, 3))
        for k in self.meshes:  # a mesh's normals are its own (smooth or flat)
            rows = np.flatnonzero(obj == k)
            if len(rows):
                mesh_normal[rows] = scene.objects[k].normals(o[rows], d[rows], t[rows], prim[rows])
        material = self.object_material[np.maximum(obj, 0)]
        if self.checkered:  # textures look up the hit point: as the kernel makes it
            hit = np.flatnonzero(obj >= 0)
            position = o[hit] + t[hit, None] * d[hit]
            material[hit] = self._textured(scene.materials, scene.objects, obj[hit], position)
        lights = len(self.lights.kind)
        diffuse, specular = np.empty((n, lights)), np.empty((n, lights))
        cast = lights * n if self.shadows else 0
        shadow_o, shadow_d = np.empty((cast, 3)), np.empty((cast, 3))
        shadow_t, slot = np.empty(cast), np.empty(cast, dtype=np.intp)
        count = hit_kernel(
            o, d, obj, t, self.engine.kinds, self.engine.shapes, mesh_normal, material,
            self.exponents, self.lights, self.physical, self.lobes, self.shadows,
            10 * self.eps, diffuse, specular, shadow_o, shadow_d, shadow_t, slot,
        )  # fmt: skip
        if count:
            blocked = self.engine.occluded(
                shadow_o[:count], shadow_d[:count], 0.0, shadow_t[:count]
            )
            dark = slot[:count][blocked]  # (ray, light) slots in shadow
            diffuse.reshape(-1)[dark] = 0.0
            specular.reshape(-1)[dark] = 0.0
        out = np.empty((n, len(self.background)))
        run_chunks(
            sum_kernel, n, (obj, material, diffuse, specular),
            (self.ambient, self.diffuse, self.specular, self.lobes, self.background),
            (out,),
        )  # fmt: skip
        colours = {m: out[:, part] for m, part in self.channels.items()}
        spectra = out[:, self.spectra_start :] if self.keep_spectra else None
        return Samples(obj, colours, spectra)
