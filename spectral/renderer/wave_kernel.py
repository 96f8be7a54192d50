"""The path kernel's fast path for diffuse scenes, compiled (numba): the same paths as
:func:`spectral.renderer.path_kernel.path_kernel`, traced in waves of lanes.

The path kernel traces one path at a time per core: each bounce's scalar work (the
sampler's hashes, the light's sample and its weight, the cosine-weighted direction and its
pdf) is one long chain of dependent operations. Here a wave of :data:`LANES` paths goes
bounce by bounce: the live lanes' nearest hits; a loop over their hits (escapes, normals,
materials, the light a hit sees); their scalar work as short loops over rows of arrays,
one value per lane, which LLVM's loop vectoriser turns into SIMD code (AVX-512 here); the
shadow rays; and each lane's band loops. ``scripts/exp_wavefront.py`` measured what this
buys, docs/benchmarks.md the result.

It takes the scenes :func:`spectral.renderer.path_compiled.wave_fits` admits: every
material Phong's and diffuse only (no lobe, no mirror term, no fluorescence), no film, no
point, spot or directional light, area lights that are rectangles or spheres. Every
formula is a device function the path kernel calls too, with the same sampler dimensions,
so each path is the path kernel's path to rounding: a pixel's paths are added in another
order (tests/test_wavefront.py holds the two forms together).

A lane's light goes straight to its pixel's row; where a progressive pass asks for each
path's Y and Y², to the lane's own row (``path``) first, added to its pixel's when the
path ends (as path_kernel's ``path_row``).
"""

from __future__ import annotations

import numpy as np

from ..backend import DEVICE, JIT, njit
from ..rays.kernels import lanes_nearest, lanes_occluded, nearest_hit
from ..scene.lights_kernel import rectangle_point, sphere_point, to_world
from ..scene.shapes_kernel import RECTANGLE
from .bsdf_kernel import phong_factors, phong_pdf, power_heuristic, sample_cosine
from .path_kernel import dot, emitter_direction, hit_material, shadowed, surface_normal
from .sampler import INDEPENDENT, SOBOL
from .sampler_kernel import sample_1d, sample_2d

LANES = 1024
"""Paths per wave (``exp_wavefront.py --lanes`` times others)."""


# rows of the lanes' state: L (float) and LI (int), by lane
OX, OY, OZ, DX, DY, DZ, PDF_PREV, T = range(8)
SAMPLE, PIXEL, OBJECT, PRIM, RAY = range(5)
# rows of the wave's hits, compacted: H (float), by hit
PX, PY, PZ, NX, NY, NZ, PD = range(7)
# rows of the hits' shading S, by hit
(SX, SY, SZ, WX, WY, WZ, REACH, NEE_W, NEE_OK, NDX, NDY, NDZ, BOUNCE_W, PDF_NEW, SURVIVE,
 Q) = range(16)  # fmt: skip
S_ROWS = 16
# rows of the hits' light points and random numbers U, by hit: an array apart from S, which
# the loops that read them write (rows of one array read and written in a loop kept LLVM
# from vectorising it)
YX, YY, YZ, EX, EY, EZ, V1, V2, U_RR = range(9)
U_ROWS = 9
# rows of the live lanes' rays gathered (G, by live index) for the tests in lanes
GOX, GOY, GOZ, GDX, GDY, GDZ = range(6)


@njit(forceinline=True, **DEVICE)
def _sampler(independent):
    """The sampler's code, a constant of each compiled form (``independent`` None or
    True): a code read from the tables at run time keeps LLVM from vectorising the lanes'
    loops (the sampler's branch inside them)."""
    if independent is None:
        return SOBOL
    return INDEPENDENT


@njit(**DEVICE)
def origins(count, offset, H, S):
    """Each hit's point just above its surface (``S[SX..SZ]``), where its shadow rays and
    its next ray start. A loop of its own: a loop that stores more than six rows of S is
    not vectorised by LLVM (its checks that the rows do not overlap grow too many)."""
    for j in range(count):
        S[SX, j] = H[PX, j] + H[NX, j] * offset
        S[SY, j] = H[PY, j] + H[NY, j] * offset
        S[SZ, j] = H[PZ, j] + H[NZ, j] * offset


@njit(**DEVICE)
def light_samples(count, depth, i, key, offset, independent, H, S, U, hit_samples, emit):
    """Next-event estimation's sample on area light ``i`` for each of ``count`` hits: the
    shadow ray's origin, direction and reach, the sample's MIS weight over its pdf times
    f·cos per unit kd (``NEE_W``), and whether the light is above both surfaces
    (``NEE_OK``), as path_kernel._next_event computes them; in loops LLVM vectorises."""
    sampler = _sampler(independent)
    dim = 8 + 3 * i
    if emit.shape[i] == RECTANGLE:
        p, eu, ev, half = emit.point[i], emit.u[i], emit.v[i], emit.half[i]
        p0, p1, p2, h0, h1 = p[0], p[1], p[2], half[0], half[1]
        u0, u1, u2, v0, v1, v2 = eu[0], eu[1], eu[2], ev[0], ev[1], ev[2]
        e0, e1, e2 = emit.normal[i, 0], emit.normal[i, 1], emit.normal[i, 2]
        for j in range(count):
            a, b = sample_2d(sampler, key, hit_samples[j], depth, dim)
            x, y, z = rectangle_point(p0, p1, p2, u0, u1, u2, v0, v1, v2, h0, h1, a, b)
            U[YX, j], U[YY, j], U[YZ, j], U[EX, j], U[EY, j], U[EZ, j] = x, y, z, e0, e1, e2
    else:  # a sphere (wave_fits admits no mesh)
        c0, c1, c2, radius = emit.center[i, 0], emit.center[i, 1], emit.center[i, 2], emit.radius[i]
        for j in range(count):
            a, b = sample_2d(sampler, key, hit_samples[j], depth, dim)
            x, y, z, nx, ny, nz = sphere_point(c0, c1, c2, radius, a, b)
            U[YX, j], U[YY, j], U[YZ, j], U[EX, j], U[EY, j], U[EZ, j] = x, y, z, nx, ny, nz
    if not emit.identity[i]:
        m, inverse3 = emit.matrix[i], emit.inverse3[i]
        for j in range(count):
            U[YX, j], U[YY, j], U[YZ, j], U[EX, j], U[EY, j], U[EZ, j] = to_world(
                m, inverse3, U[YX, j], U[YY, j], U[YZ, j], U[EX, j], U[EY, j], U[EZ, j]
            )
    two_sided, area = emit.two_sided[i], emit.area[i]
    for j in range(count):
        nx, ny, nz = H[NX, j], H[NY, j], H[NZ, j]
        sx, sy, sz = H[PX, j] + nx * offset, H[PY, j] + ny * offset, H[PZ, j] + nz * offset
        wx, wy, wz, dist, cos_l, pdf_light = emitter_direction(
            U[YX, j], U[YY, j], U[YZ, j], U[EX, j], U[EY, j], U[EZ, j], two_sided, area,
            sx, sy, sz,
        )  # fmt: skip
        fd, _ = phong_factors(nx, ny, nz, 0.0, 0.0, 0.0, wx, wy, wz, 1.0, False)
        pdf_bsdf = phong_pdf(nx, ny, nz, 0.0, 0.0, 0.0, wx, wy, wz, 1.0, H[PD, j], 0.0)
        S[WX, j], S[WY, j], S[WZ, j] = wx, wy, wz  # from s, origins()' sums made again here
        S[REACH, j] = dist * (1 - 1e-7) - offset
        S[NEE_W, j] = fd * (power_heuristic(pdf_light, pdf_bsdf) / pdf_light)
        S[NEE_OK, j] = 1.0 if (cos_l > 0) & (fd > 0) else 0.0


@njit(**DEVICE)
def bounces(count, depth, key, rr_depth, offset, independent, H, S, U, materials, hit_samples, mat):
    """Each hit's next ray: its origin above the surface, its direction cosine-weighted
    (path_kernel's diffuse choice), f·cos/pdf per unit kd and the pdf; and whether the
    roulette lets it on; in loops LLVM vectorises (its origin is S[SX..SZ],
    :func:`origins`)."""
    sampler = _sampler(independent)
    for j in range(count):
        sample = hit_samples[j]
        U[V1, j], U[V2, j] = sample_2d(sampler, key, sample, depth, 1)
        U[U_RR, j] = sample_1d(sampler, key, sample, depth, 7)
    for j in range(count):
        nx, ny, nz = H[NX, j], H[NY, j], H[NZ, j]
        ndx, ndy, ndz = sample_cosine(nx, ny, nz, U[V1, j], U[V2, j])
        fd, _ = phong_factors(nx, ny, nz, 0.0, 0.0, 0.0, ndx, ndy, ndz, 1.0, False)
        p = phong_pdf(nx, ny, nz, 0.0, 0.0, 0.0, ndx, ndy, ndz, 1.0, H[PD, j], 0.0)
        S[NDX, j], S[NDY, j], S[NDZ, j] = ndx, ndy, ndz
        S[BOUNCE_W, j] = fd * (1.0 / p if p > 0 else 0.0)
        S[PDF_NEW, j] = p
    roulette = depth + 1 >= rr_depth
    for j in range(count):
        q = mat.survival[materials[j]]
        S[SURVIVE, j] = 0.0 if (roulette and not U[U_RR, j] < q) else 1.0
        S[Q, j] = q


@njit(forceinline=True, **DEVICE)
def _finish(lane, LI, path, rows, y_weights, y_sums):
    """A lane's path ends: where its Y is wanted, its light into its pixel's row and its
    Y, Y² into y_sums."""
    if y_weights.shape[0] == 0:
        return
    pixel = LI[PIXEL, lane]
    row = rows[pixel]
    y = 0.0
    for c in range(row.shape[0]):
        row[c] += path[lane, c]
        y += path[lane, c] * y_weights[c]
    y_sums[pixel, 0] += y
    y_sums[pixel, 1] += y * y


@njit(**{**JIT, "_nrt": False})
def wave_kernel(
    o, d, samples, bvh, geo, mat, lights, emit, prm, rows, per_pixel, y_weights, y_sums,
    first_objects, first_fronts, independent, walk, order, stack, stack_t, L, LI, beta, path,
    live, H, S, U, materials, hit_samples, hit_lane, G, gt, gk, gp, lit, scratch,
):  # fmt: skip
    """path_kernel's paths of the camera rays ``o``, ``d`` (n, 3), sample ids ``samples``,
    for a scene :func:`~spectral.renderer.path_compiled.wave_fits` admits, in waves of
    ``L.shape[1]`` lanes: radiance added to ``rows`` (n / per_pixel, C), each run of
    ``per_pixel`` rays into one row; the first object hit and whether its front was met to
    ``first_objects``, ``first_fronts``; where ``y_weights`` (C,) is not empty each path's
    Y, Y² to ``y_sums``. ``independent``: None for the sobol sampler, True for the
    independent one; ``walk``: None where the rays are tested in lanes against every
    primitive, in ``order`` (:func:`spectral.rays.kernels.lane_order`; a small scene's),
    True where they walk the BVH (a form each: the other's code is not compiled in). The
    rest are :func:`wave_scratch`'s arrays."""
    key, eps = prm.key, prm.eps
    offset = prm.offset * eps
    lanes = L.shape[1]
    n_channels = rows.shape[1]
    n_emitters = emit.object.shape[0]
    luminance = y_weights.shape[0] > 0
    for start in range(0, o.shape[0], lanes):
        n_live = min(lanes, o.shape[0] - start)
        for lane in range(n_live):
            r = start + lane
            L[OX, lane], L[OY, lane], L[OZ, lane] = o[r, 0], o[r, 1], o[r, 2]
            L[DX, lane], L[DY, lane], L[DZ, lane] = d[r, 0], d[r, 1], d[r, 2]
            L[PDF_PREV, lane] = np.inf
            LI[SAMPLE, lane], LI[PIXEL, lane], LI[RAY, lane] = samples[r], r // per_pixel, r
            for c in range(n_channels):
                beta[lane, c] = 1.0
            if luminance:  # its light gathered apart, for its Y
                for c in range(n_channels):
                    path[lane, c] = 0.0
            live[lane] = lane
        for depth in range(prm.max_depth + 1):
            if walk is None:  # nearest hits: every primitive, in lanes
                for j in range(n_live):
                    lane = live[j]
                    G[GOX, j], G[GOY, j], G[GOZ, j] = L[OX, lane], L[OY, lane], L[OZ, lane]
                    G[GDX, j], G[GDY, j], G[GDZ, j] = L[DX, lane], L[DY, lane], L[DZ, lane]
                lanes_nearest(
                    n_live, G, eps, order, bvh.prim_object, bvh.prim_id, bvh.tri, bvh.shapes,
                    bvh.kinds, gt, gk, gp, scratch,
                )  # fmt: skip
                for j in range(n_live):
                    lane = live[j]
                    LI[OBJECT, lane], LI[PRIM, lane], L[T, lane] = gk[j], gp[j], gt[j]
            else:  # through the BVH, a ray at a time
                for j in range(n_live):
                    lane = live[j]
                    k, t, prim = nearest_hit(
                        L[OX, lane], L[OY, lane], L[OZ, lane], L[DX, lane], L[DY, lane],
                        L[DZ, lane], eps, np.inf, bvh.wide_box, bvh.wide_child,
                        bvh.node_first, bvh.node_count, bvh.prim_object, bvh.prim_id,
                        bvh.tri, bvh.shapes, bvh.kinds, bvh.planes, stack, stack_t,
                    )  # fmt: skip
                    LI[OBJECT, lane], LI[PRIM, lane], L[T, lane] = k, prim, t
            count = 0
            for j in range(n_live):  # escapes, emission; the hits that go on, compacted
                lane = live[j]
                k = LI[OBJECT, lane]
                if depth == 0:
                    first_objects[LI[RAY, lane]] = k
                    first_fronts[LI[RAY, lane]] = False
                if k < 0:
                    seen = mat.background if depth == 0 else mat.environment
                    sink = path[lane] if luminance else rows[LI[PIXEL, lane]]
                    for c in range(n_channels):
                        sink[c] += beta[lane, c] * seen[c]
                    _finish(lane, LI, path, rows, y_weights, y_sums)
                    continue
                ox, oy, oz = L[OX, lane], L[OY, lane], L[OZ, lane]
                dx, dy, dz, t = L[DX, lane], L[DY, lane], L[DZ, lane], L[T, lane]
                px, py, pz = ox + t * dx, oy + t * dy, oz + t * dz
                nx, ny, nz = surface_normal(geo, k, LI[PRIM, lane], ox, oy, oz, dx, dy, dz, t)
                front = True
                if dot(nx, ny, nz, dx, dy, dz) > 0:  # shade the side the ray sees
                    nx, ny, nz = -nx, -ny, -nz
                    front = False
                if depth == 0:
                    first_fronts[LI[RAY, lane]] = front
                m = hit_material(geo, mat, k, px, py, pz)
                if mat.emits[m] and (front or mat.two_sided[m]):
                    cos_l = abs(dot(dx, dy, dz, nx, ny, nz))
                    pdf_light = geo.light_pdf[k] * t**2 / max(cos_l, 1e-300)
                    w = power_heuristic(L[PDF_PREV, lane], pdf_light)
                    sink = path[lane] if luminance else rows[LI[PIXEL, lane]]
                    for c in range(n_channels):
                        sink[c] += beta[lane, c] * mat.emission[m, c] * w
                if depth == prm.max_depth:
                    _finish(lane, LI, path, rows, y_weights, y_sums)
                    continue
                H[PX, count], H[PY, count], H[PZ, count] = px, py, pz
                H[NX, count], H[NY, count], H[NZ, count] = nx, ny, nz
                H[PD, count] = mat.p_diffuse[m]
                materials[count], hit_samples[count] = m, LI[SAMPLE, lane]
                hit_lane[count] = lane
                count += 1
            origins(count, offset, H, S)
            for i in range(n_emitters):  # next-event estimation, light by light
                light_samples(count, depth, i, key, offset, independent, H, S, U, hit_samples, emit)
                e = emit.material[i]
                if walk is None:  # shadow rays: every primitive, in lanes
                    # only the hits the light is above: gathered into G (its row 6 the
                    # reach), their indices in gk, their answers in gt
                    n_ok = 0
                    for j in range(count):
                        lit[j] = 0.0
                        if S[NEE_OK, j] > 0:
                            gk[n_ok] = j
                            n_ok += 1
                    for r in range(REACH + 1):  # S's rows SX … WZ, REACH are 0 … 6
                        for jj in range(n_ok):
                            G[r, jj] = S[r, gk[jj]]
                    for jj in range(n_ok):
                        gt[jj] = 1.0
                    lanes_occluded(
                        n_ok, G, REACH, 0.0, order, bvh.prim_object, bvh.prim_id, bvh.tri,
                        bvh.shapes, bvh.kinds, gt, scratch,
                    )  # fmt: skip
                    for jj in range(n_ok):
                        lit[gk[jj]] = gt[jj]
                else:
                    for j in range(count):
                        lit_j = S[NEE_OK, j] > 0 and not shadowed(
                            bvh, stack, S[SX, j], S[SY, j], S[SZ, j], S[WX, j], S[WY, j],
                            S[WZ, j], S[REACH, j],
                        )  # fmt: skip
                        lit[j] = 1.0 if lit_j else 0.0
                for j in range(count):
                    if lit[j] > 0:
                        lane, m, fdw = hit_lane[j], materials[j], S[NEE_W, j]
                        sink = path[lane] if luminance else rows[LI[PIXEL, lane]]
                        for c in range(n_channels):
                            le = mat.emission[e, c]
                            sink[c] += beta[lane, c] * (mat.diffuse[m, c] * fdw) * le
            bounces(count, depth, key, prm.rr_depth, offset, independent, H, S, U, materials,
                    hit_samples, mat)  # fmt: skip
            n_live = 0
            roulette = depth + 1 >= prm.rr_depth
            for j in range(count):  # the throughput on; the paths that go on
                lane, m = hit_lane[j], materials[j]
                if S[SURVIVE, j] == 0.0:
                    _finish(lane, LI, path, rows, y_weights, y_sums)
                    continue
                fds, q = S[BOUNCE_W, j], S[Q, j]
                broken, carried = False, False
                for c in range(n_channels):
                    b = beta[lane, c] * (mat.diffuse[m, c] * fds)
                    b = b / q if roulette else b
                    beta[lane, c] = b
                    broken |= b != b
                    carried |= b > 0.0
                if broken or not carried:
                    _finish(lane, LI, path, rows, y_weights, y_sums)
                    continue
                L[OX, lane], L[OY, lane], L[OZ, lane] = S[SX, j], S[SY, j], S[SZ, j]
                L[DX, lane], L[DY, lane], L[DZ, lane] = S[NDX, j], S[NDY, j], S[NDZ, j]
                L[PDF_PREV, lane] = S[PDF_NEW, j]
                live[n_live] = lane
                n_live += 1
            if n_live == 0:
                break


def wave_scratch(n_channels: int, stack_size: int, lanes: int = LANES) -> tuple:
    """:func:`wave_kernel`'s arrays after ``order`` (it allocates nothing)."""
    i8 = np.int64
    return (
        np.empty(stack_size, dtype=np.int32), np.empty(stack_size),  # stack, stack_t
        np.empty((8, lanes)), np.empty((5, lanes), dtype=i8),  # L, LI
        np.empty((lanes, n_channels)), np.empty((lanes, n_channels)),  # beta, path
        np.empty(lanes, dtype=i8), np.empty((7, lanes)),  # live, H
        np.empty((S_ROWS, lanes)), np.empty((U_ROWS, lanes)),  # S, U
        np.empty(lanes, dtype=i8), np.empty(lanes, dtype=i8),  # materials, hit_samples
        np.empty(lanes, dtype=i8), np.empty((7, lanes)),  # hit_lane, G
        np.empty(lanes), np.empty(lanes, dtype=i8),  # gt, gk
        np.empty(lanes, dtype=i8), np.empty(lanes), np.empty(lanes),  # gp, lit, scratch
    )  # fmt: skip
