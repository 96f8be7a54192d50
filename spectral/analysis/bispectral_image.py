"""A render's bispectral image: each pixel's first hit's reradiation matrix, for the
bispectral EXR (:func:`spectral.io.exr.write_bispectral_exr`).

Every material has a matrix D[out, in] on the scene's grid (Nλ × Nλ, dimensionless, the
energy form of :mod:`spectral.spectra.bispectral`: S = D @ E, no Δλ): a fluorescent
material its reradiation matrix, any other Phong material its diffuse reflectance on the
diagonal (zeros off it), a mirror, conductor or dielectric (no diffuse body) zeros. A
pixel's matrix is its first hit's material's (:func:`pixel_materials`); the background's
is zero.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.projection import Projection
from ..colorimetry.spaces import white_spectrum
from ..scene.loader import Scene

RAY_BATCH = 1 << 14
"""Camera rays traced at once when pixels are traced again (bounds the temporaries)."""


def material_matrices(scene: Scene) -> NDArray[np.float64]:
    """(M, Nλ, Nλ) every material's matrix D[out, in] (see the module notes), index order
    of ``scene.materials``; ``scene`` prepared (every diffuse a spectrum)."""
    n = scene.grid.count
    out = np.zeros((len(scene.materials), n, n))
    for m, material in enumerate(scene.materials):
        if material.fluorescence is not None:
            out[m] = material.fluorescence.matrix
        elif material.local and material.diffuse is not None:
            out[m] = np.diag(material.diffuse.values)
    return out


def matrix_colours(matrices: NDArray[np.float64], projection: Projection) -> NDArray[np.float64]:
    """(K, 3) the colour of each matrix (K, Nλ, Nλ) under the output space's white, white-
    balanced so the perfect reflector is (1, 1, 1), as the RGB model's reflectances are
    (:meth:`~spectral.colorimetry.projection.Projection.reflectance_rgb`): the light a
    fluorescent surface reradiates counts, so it may exceed 1."""
    white = white_spectrum(projection.space, projection.grid).values
    return projection(np.asarray(matrices) @ white) / projection(white)


def pixel_materials(result) -> NDArray[np.intp]:
    """(H, W) the material index of each pixel's first hit (−1: the background), from the
    render's object ids (:class:`~spectral.renderer.render.RenderResult`); on objects with
    a checker texture, the cell each pixel's centre ray meets."""
    from ..renderer.raycast import scene_epsilon, trace
    from ..scene.materials import textured_materials

    scene, ids = result.scene, result.object_id
    by_object = np.array([obj.material for obj in scene.objects] + [-1], dtype=np.intp)
    out = by_object[np.where(ids < 0, len(scene.objects), ids)].ravel()
    checkered = [k for k, obj in enumerate(scene.objects)
                 if scene.materials[obj.material].checker is not None]  # fmt: skip
    if not checkered or not np.isin(ids, checkered).any():
        return out.reshape(ids.shape)
    eps = scene_epsilon(scene, result.camera)
    for pixels, o, d in centre_rays(result.camera):
        mine = np.flatnonzero(np.isin(ids.ravel()[pixels], checkered))
        if not mine.size:
            continue
        hits = trace(scene, o[mine], d[mine], eps)
        hit = hits.object >= 0
        position = o[mine][hit] + hits.t[hit, None] * d[mine][hit]
        out[pixels[mine][hit]] = textured_materials(scene.materials, scene.objects,
                                                    hits.object[hit], position)  # fmt: skip
    return out.reshape(ids.shape)


def centre_rays(camera, batch: int = RAY_BATCH):
    """Yield (pixels, origins, unit directions) over the camera's row-major pixels,
    ``batch`` at a time: each pixel's centre ray ((n,) indices; (n, 3) each)."""
    w, h = camera.resolution
    centre = camera.with_samples(1)
    for start in range(0, w * h, batch):
        stop = min(start + batch, w * h)
        o, d = centre.sample_rays(start, stop)
        yield np.arange(start, stop), o, d


def bispectral_image(result) -> tuple[NDArray[np.float64], NDArray[np.intp], NDArray]:
    """What :func:`spectral.io.exr.write_bispectral_exr` writes for ``result``: the
    materials' matrices (M, Nλ, Nλ), each pixel's material (H, W) (−1: background) and
    the preview (H, W, 3), each pixel's matrix's colour under the output space's white
    (:func:`matrix_colours`; the background black)."""
    scene = result.scene
    matrices = material_matrices(scene)
    index = pixel_materials(result)
    colours = matrix_colours(matrices, scene.projection(result.space.name))
    preview = np.concatenate([colours, np.zeros((1, 3))])[np.where(index < 0, len(matrices), index)]
    return matrices, index, preview


__all__ = [
    "bispectral_image",
    "centre_rays",
    "material_matrices",
    "matrix_colours",
    "pixel_materials",
]
