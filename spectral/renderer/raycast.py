"""The ray utilities every integrator uses, owned by none of them: nearest hits with their
facing normals, shadow rays and light visibility, the scene's self-intersection epsilon and
the offset of new rays, Beer–Lambert attenuation inside glass, and the check that the
camera is outside every glass object.

Lengths are world units; every function takes a batch of rays (origins and unit directions,
(n, 3) each) and goes through the scene's ray engine (:func:`spectral.rays.ray_engine`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..errors import SpectralError
from ..rays import ray_engine
from ..scene.camera import Camera
from ..scene.loader import Scene
from ..scene.shapes import Mesh
from .tables import direct_lights

OFFSET = 10.0
"""New rays start this many scene epsilons off the surface, on their own side."""


@dataclass(frozen=True, eq=False)
class Hits:
    """Nearest hits of a batch of rays: ``object`` index (−1 = miss), ``t``, and for the
    hit rays (``object >= 0``) the unit ``normal`` facing the ray's origin; ``front``
    whether the ray met the side the shape's own normal faces (an emitter's lit side)."""

    object: NDArray[np.intp]
    t: NDArray[np.float64]
    normal: NDArray[np.float64]
    front: NDArray[np.bool_] | None = None


def scene_epsilon(scene: Scene, camera: Camera | None, *points) -> float:
    """Self-intersection offset, world units: 1e-7 of the diagonal of the box around the
    scene's objects (an infinite plane by its point), the camera's position and look-at
    point, and ``points`` (a ray's origin). Relative, with no absolute floor, so a scene
    and its scaled copy render the same; every integrator and trace_ray take it."""
    from ..rays.engine import local_corners
    from ..scene.shapes import Mesh, Plane, Rectangle

    parts = [np.asarray(p, dtype=np.float64).reshape(-1, 3) for p in points]
    if camera is not None:
        parts += [camera.position.reshape(1, 3), camera.look_at.reshape(1, 3)]
    for obj in scene.objects:
        if isinstance(obj, Mesh):
            parts.append(np.asarray(obj.mesh.bounds, dtype=np.float64))
        elif isinstance(obj, Plane) and not isinstance(obj, Rectangle):
            parts.append(obj.matrix[:3, :3] @ obj.point + obj.matrix[:3, 3])
        else:
            parts.append(local_corners(obj) @ obj.matrix[:3, :3].T + obj.matrix[:3, 3])
    corners = np.concatenate([p.reshape(-1, 3) for p in parts])
    diagonal = float(np.linalg.norm(corners.max(axis=0) - corners.min(axis=0)))
    # A scene of one point (no size): offset by its distance from the origin instead.
    return 1e-7 * (diagonal if diagonal > 0 else max(float(np.abs(corners).max()), 1.0))


def trace(scene: Scene, origins, directions, eps: float) -> Hits:
    """Nearest hit of every ray beyond ``eps`` among the scene's objects (through the
    scene's ray engine, :func:`spectral.rays.ray_engine`)."""
    n = len(origins)
    best, best_t, prim = ray_engine(scene).intersect(origins, directions, eps, np.inf)
    normal = np.zeros((n, 3))
    # Only the objects this batch hit (a tile sees a few of them), by index arrays.
    hits_per_object = np.bincount(best + 1, minlength=len(scene.objects) + 1)[1:]
    for k in np.flatnonzero(hits_per_object):
        rows = np.flatnonzero(best == k)
        normal[rows] = scene.objects[k].normals(
            origins[rows], directions[rows], best_t[rows], prim[rows]
        )
    # Two-sided surfaces: shade the side the ray sees.
    facing = np.einsum("ij,ij->i", normal, directions) > 0
    normal[facing] *= -1.0
    return Hits(best, best_t, normal, ~facing)


def occluded(scene: Scene, origins, directions, t_max) -> NDArray[np.bool_]:
    """True where a ray o + t·d meets any object with 0 < t < t_max."""
    return ray_engine(scene).occluded(origins, directions, 0.0, t_max)


def shadow_rays(scene: Scene, position, normal, eps: float):
    """Each direct light's shadow rays from ``position`` (n, 3) lifted by 10·eps along
    ``normal`` (n, 3), for the rows whose normal faces the light (lights behind a surface
    contribute nothing anyway): per light, (rows, the rays' starts (rows, 3), unit
    directions (rows, 3), distances to the light (rows,), scene units; inf for directional
    lights)."""
    start = position + normal * (10 * eps)
    for light in direct_lights(scene):
        geometry = light.geometry(start)
        d, t_max = geometry.direction, geometry.distance
        if d.ndim == 1:  # directional: one direction and t_max = inf for every ray
            rows = np.flatnonzero(normal @ d > 0)
            d, t_max = np.broadcast_to(d, (rows.size, 3)), np.full(rows.size, np.inf)
        else:
            rows = np.flatnonzero(np.einsum("ij,ij->i", normal, d) > 0)
            d, t_max = d[rows], t_max[rows]
        yield rows, start[rows], d, t_max


def visibility(scene: Scene, position, normal, eps: float) -> NDArray[np.bool_]:
    """Shadow rays: (L, n) True where each direct light is visible. The reference of the
    shadow rays :func:`spectral.renderer.direct_kernel.hit_kernel` packs."""
    out = np.ones((len(direct_lights(scene)), len(position)), dtype=bool)
    for i, (rows, start, d, t_max) in enumerate(shadow_rays(scene, position, normal, eps)):
        if rows.size:
            out[i, rows] = ~occluded(scene, start, d, t_max)
    return out


def beer_lambert(
    scene: Scene, hits: Hits, medium: NDArray[np.intp], per_unit
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Beer–Lambert along the segment each ray travelled in glass: (the rows inside a
    medium, their kept share T^length per channel, unitless; a ray that left the scene
    inside glass keeps T^∞). ``per_unit(body, rows)``: the internal transmittance through
    one scene unit of those rows' glass materials ``body``, (rows, channels)."""
    inside = np.flatnonzero(medium >= 0)
    if not inside.size:
        return inside, np.ones((0, 1))
    length = np.where(hits.object[inside] >= 0, hits.t[inside], np.inf)
    body = np.array([scene.objects[k].material for k in medium[inside]])
    with np.errstate(divide="ignore", invalid="ignore", under="ignore"):
        kept = per_unit(body, inside) ** length[:, None]
    return inside, np.nan_to_num(kept, nan=0.0)


def outside(scene: Scene, objects: NDArray[np.intp], front: NDArray[np.bool_]) -> NDArray:
    """Whether hits on ``objects`` met their outer side: the side the shape's normal faces
    (``front``), reversed for a closed mesh whose faces wind inward (negative volume)."""
    inward = np.zeros(len(scene.objects), dtype=bool)
    for k in np.unique(objects):  # only the objects met: a mesh's topology costs
        obj = scene.objects[k]
        inward[k] = isinstance(obj, Mesh) and obj.closed and obj.mesh.volume < 0
    return front != inward[objects]


def refuse_camera_in_glass(scene: Scene, hits: Hits) -> None:
    """Refuse camera rays whose first hit is the inside of a glass object: the camera is in
    it, and media are tracked per ray from outside (the exit face would be taken for an
    entry), so the image would be silently wrong."""
    kinds = np.array([scene.materials[obj.material].kind for obj in scene.objects], dtype=str)
    if "dielectric" not in kinds:  # no glass: nothing to look for (every batch asks)
        return
    hit = np.flatnonzero(hits.object >= 0)
    glass = hit[kinds[hits.object[hit]] == "dielectric"]
    inside = glass[~outside(scene, hits.object[glass], hits.front[glass])]
    if inside.size:
        label = scene.objects[hits.object[inside[0]]].label
        raise SpectralError(
            f"{scene.source}: the camera is inside glass object {label!r}; media are tracked "
            "per ray and need the camera outside"
        )
