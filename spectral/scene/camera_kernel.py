"""Camera rays, compiled (numba): :func:`camera_rays`, the compiled form of
:meth:`spectral.scene.camera.Camera._rays_through` (perspective and orthographic), which
renders on the compiled backend call (``compiled=True``). The same operations in the same order as
the numpy form, per ray rather than per coordinate plane, so the same bits
(tests/test_twins.py): one pass over the rays writes them, where numpy's makes and reads
seven (n,) temporaries (a fifth of a 1080p direct frame's time on two cores).
"""

from __future__ import annotations

import numpy as np

from ..backend import JIT, njit


@njit(**JIT)
def camera_rays(x_term, y_term, base, right, up, fixed, perspective, o, d):
    """Fill ``o`` and ``d`` (rows·cols, 3), row-major, with the rays through the points
    p = base + x·right + y·up, x = ``x_term[i, j]`` and y = ``y_term[i, j]`` for ray
    ``i·cols + j`` (each term (rows, cols) or broadcast along an axis of length 1).
    ``perspective``: ``base`` is the unit forward vector and the terms the image-plane
    offsets (the tangent of the half field of view times the −1..1 position,
    dimensionless); the ray starts at ``fixed`` (the camera position, world units) along
    p / |p|, its length summed as ((x² + y²) + z²). Else (orthographic) ``base`` is the
    position and the terms world units: the ray starts at p along ``fixed`` (forward)."""
    rows = max(x_term.shape[0], y_term.shape[0])
    cols = max(x_term.shape[1], y_term.shape[1])
    xr, xc = x_term.shape[0] > 1, x_term.shape[1] > 1
    yr, yc = y_term.shape[0] > 1, y_term.shape[1] > 1
    for i in range(rows):
        for j in range(cols):
            xt = x_term[i if xr else 0, j if xc else 0]
            yt = y_term[i if yr else 0, j if yc else 0]
            p0 = base[0] + xt * right[0] + yt * up[0]
            p1 = base[1] + xt * right[1] + yt * up[1]
            p2 = base[2] + xt * right[2] + yt * up[2]
            r = i * cols + j
            if perspective:
                length = np.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
                d[r, 0], d[r, 1], d[r, 2] = p0 / length, p1 / length, p2 / length
                o[r, 0], o[r, 1], o[r, 2] = fixed[0], fixed[1], fixed[2]
            else:
                o[r, 0], o[r, 1], o[r, 2] = p0, p1, p2
                d[r, 0], d[r, 1], d[r, 2] = fixed[0], fixed[1], fixed[2]


def kernels() -> tuple:
    """The dispatchers a compiled render runs here."""
    return (camera_rays,)
