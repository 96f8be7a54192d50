"""The ``whitted`` integrator: Whitted's recursive ray tracing, iteratively over batches.

At a Phong hit the local term is today's (:func:`spectral.renderer.phong.phong_sum`, with
shadows as set), plus kr times the reflected ray where the material has a ``mirror`` term;
a mirror reflects with kr, a conductor with its Fresnel reflectance R(λ) from n + ik, and a
dielectric sends on both the reflected ray (weight R) and the refracted ray (T = 1 − R),
through :mod:`spectral.optics` (the one place of Snell's law and Fresnel's equations).

A rough conductor (``roughness`` α ≥ :data:`~spectral.renderer.microfacet.MIN_ROUGHNESS`)
gathers, as its local term, the light of every point, spot and directional light through
its GGX microfacet BRDF (its glossy highlights, exact: :func:`_rough_highlights`), and
sends on the mirror ray weighted by R(λ) at the view's angle, as a smooth conductor: an
approximation, which shows the scene reflected sharp where the path integrator blurs it
by the lobe (Whitted traces one ray per reflection; a blurred reflection needs many). As
α → 0 it is the ideal conductor, highlights of the delta lights apart (an ideal
conductor shows none).
Paths end after ``max_depth`` surface hits; a ray that hits nothing sees the background.
Shadow rays are blocked by glass too: light reaches a surface through glass only along
the camera's paths, never from a light (no caustics). A free-standing thin film passes
them, each crossing filtering the light by its 1 − R per channel
(:mod:`spectral.renderer.shadows`); a camera sample whose light is blocked in such a scene
is shaded per channel along its path, not by the projected fast path.

One loop serves both models, over colour arrays with a trailing channel axis: each ray
carries its throughput per channel (3 for the RGB model, Nλ for the spectral model). Only
where the index depends on the channel (dispersive glass, spectral model) do bands part
ways: the refracted ray splits into one ray per run of contiguous bands whose refracted
directions lie within ``split_tolerance`` (degrees; default 0.05°) of the run's first
band, travelling along the direction of the run's middle band (each band keeps its own
Fresnel weight) and carrying only its own window of bands; a tolerance of 0 gives every
band its own ray. Rays of every other surface stay whole. Camera rays whose path ends at
their first hit take the spectral model's exact fast path (projected tables).

A fluorescent Phong surface (a reradiation matrix D[out, in]) enters only through its local
term: its Phong products are D @ E_i per light (and D @ La for a default ambient), made
once over the whole grid (:func:`spectral.renderer.tables.channel_tables`). A ray that
carries only a window of bands (a dispersive split's group) takes those products at its
own bands: the light a surface point receives does not depend on which camera path reaches
it, so its reradiated light at the window's bands draws on every band of the light,
including those other groups carry. Whitted has no diffuse bounces, so the matrix never
acts on a ray's throughput.

Media are tracked per ray: a ray refracted into a dielectric object is inside it until
it meets that object again (so glass objects must be closed and must not overlap);
inside, the throughput falls by the internal transmittance per unit length (Beer–Lambert).
Rays whose throughput falls below :data:`MIN_THROUGHPUT` in every channel are dropped.
"""

from __future__ import annotations

import math
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..colorimetry.projection import Projection
from ..errors import SpectralError
from ..optics import fresnel_conductor, fresnel_dielectric, reflect, refract
from ..optics.thin_film import thin_film_reflectance
from ..rays.selection import choose_engine
from ..rgbmodel.inputs import prepare
from ..scene.loader import MAX_DEPTH_LIMIT, Scene
from ..scene.materials import textured_materials
from . import film
from .microfacet import MIN_ROUGHNESS
from .phong import (
    GeometricFactors,
    Model,
    SurfacePoints,
    geometric_factors,
    phong_sum,
    rough_light_factors,
    rough_light_sum,
)
from .raycast import (
    OFFSET,
    Hits,
    beer_lambert,
    outside,
    refuse_camera_in_glass,
    scene_epsilon,
    trace,
    visibility,
)
from .shadows import film_products, has_films, light_transmittance
from .tables import ChannelTables, PhongProducts, channel_tables, film_thickness

if TYPE_CHECKING:
    from .render import RenderRequest

BATCH_VALUES = 1 << 20
"""Most throughput values (rays × channels) in one batch of rays (8 MiB of float64)."""
SPLIT_FAN = 32
"""Dispersive splits are made for 1/SPLIT_FAN of a batch's rays at a time (each may
become many rays, of fewer bands)."""
MIN_THROUGHPUT = 1e-7
"""Rays carrying less than this share of the camera ray's light in every channel stop."""
RAY_BUDGET = 1 << 14
"""Most rays one camera ray's tree traces (itself, its reflections, refractions and band
groups): at glass both rays go on, so between mirrors the tree grows as 2^depth (a glass
sphere with R ≈ T ≈ 0.5 in a mirror box at max_depth 1000 meets the throughput floor only
after 2^23 rays). The example scenes (max_depth 4, dispersive glass split into band
groups) trace up to about a thousand (glass_spheres); beyond the budget a tree's later
rays are left out, and the render says so."""


@dataclass(eq=False)
class Rays:
    """A batch of rays in flight: ``origin``, unit ``direction`` (R, 3); ``throughput``
    (R, W) the share of light they carry to their ``sample`` (R,) in the W channels from
    ``band0`` (R,) on (all C channels from 0 until a dispersive split narrows them; a
    window reaching past the last channel carries 0 there); ``medium`` (R,) the
    dielectric object they travel in (−1: outside every object)."""

    origin: NDArray[np.float64]
    direction: NDArray[np.float64]
    throughput: NDArray[np.float64]
    sample: NDArray[np.intp]
    medium: NDArray[np.intp]
    band0: NDArray[np.intp]

    def __len__(self) -> int:
        return len(self.sample)

    def take(self, rows) -> Rays:
        """The rays ``rows`` (a slice, mask or index array) select."""
        return Rays(*(getattr(self, f)[rows] for f in FIELDS))

    def channels(self, count: int) -> NDArray[np.intp]:
        """Channel index (R, W) of every throughput column, within [0, ``count``)."""
        width = self.throughput.shape[1]
        return np.minimum(self.band0[:, None] + np.arange(width), count - 1)


FIELDS = ("origin", "direction", "throughput", "sample", "medium", "band0")


def model_channels(scene: Scene, model: Model, projection: Projection) -> ChannelTables:
    """The RGB model's channels (3, projected inputs) or the spectral model's (Nλ), with
    the background rays that hit nothing see (black without one); the render has checked
    the model (:func:`spectral.renderer.render.check_models`)."""
    tables = channel_tables(scene, model, projection)
    return replace(tables, background=tables.seen_background())


def trace_paths(
    scene: Scene,
    origins: NDArray[np.float64],
    directions: NDArray[np.float64],
    channels: ChannelTables,
    eps: float,
    first: Hits | None = None,
    ray_budget: int | None = None,
    on_budget: Callable[[int], None] | None = None,
) -> NDArray[np.float64]:
    """Radiance (n, C) of the camera rays ``origins``, ``directions`` (n, 3): Whitted's
    sum over every path to ``max_depth`` hits, in the scene flavour's unit. ``first``:
    the camera rays' hits when already traced.

    The rays in flight are a stack of batches, taken depth first, each of at most
    :data:`BATCH_VALUES` throughput values, and dispersive splits are made a few rays at
    a time when their batch is taken: memory stays bounded whatever the bands or splits.
    Each camera ray's tree traces at most ``ray_budget`` rays (None: :data:`RAY_BUDGET`),
    in the order they are taken: the rays beyond it are left out, with their light;
    ``on_budget(count)`` is told how many camera rays reached it, when any did."""
    ray_budget = RAY_BUDGET if ray_budget is None else ray_budget
    n = len(origins)
    c = channels.background.shape[-1]
    out = np.zeros((n, c))
    spent = np.zeros(n, dtype=np.int64)  # rays each camera ray's tree has traced
    cut = np.zeros(n, dtype=bool)
    limit = max(64, BATCH_VALUES // c)
    rays = Rays(
        np.asarray(origins, dtype=np.float64),
        np.asarray(directions, dtype=np.float64),
        np.ones((n, c)),
        np.arange(n),
        np.full(n, -1, dtype=np.intp),
        np.zeros(n, dtype=np.intp),
    )
    stack: list[tuple[int, Rays | Split, Hits | None]] = []
    for i in reversed(range(0, n, limit)):
        part = slice(i, i + limit)
        stack.append((0, rays.take(part), None if first is None else _rows(first, part)))
    while stack:
        depth, item, hits = stack.pop()
        if isinstance(item, Split):
            take = max(1, BATCH_VALUES // (SPLIT_FAN * item.throughput.shape[1]))
            if len(item) > take:
                stack.append((depth, item.take(slice(take, None)), None))
                item = item.take(slice(0, take))
            stack.append((depth, item.split(), None))
            continue
        limit = max(64, BATCH_VALUES // item.throughput.shape[1])
        if len(item) > limit:
            for i in reversed(range(0, len(item), limit)):
                stack.append((depth, item.take(slice(i, i + limit)), None))
            continue
        keep = _within_budget(spent, item.sample, ray_budget)
        if not keep.all():
            cut[item.sample[~keep]] = True
            item = item.take(keep)
            hits = None if hits is None else _rows(hits, keep)
        if len(item):
            for child in reversed(_step(scene, item, hits, channels, eps, depth, out)):
                stack.append((depth + 1, child, None))
    if on_budget is not None and cut.any():
        on_budget(int(np.count_nonzero(cut)))
    return out


def _within_budget(
    spent: NDArray[np.int64], sample: NDArray[np.intp], budget: int
) -> NDArray[np.bool_]:
    """Which rays of a batch (their camera rays ``sample`` (R,)) fit in their camera ray's
    ``budget``, given the rays ``spent`` (n,) so far (updated): the first ones, in batch
    order."""
    order = np.argsort(sample, kind="stable")
    ordered = sample[order]
    starts = np.r_[True, ordered[1:] != ordered[:-1]]
    at = np.arange(len(ordered))
    rank = np.empty(len(ordered), dtype=np.int64)
    rank[order] = at - np.maximum.accumulate(np.where(starts, at, 0))  # place among its own
    keep = spent[sample] + rank < budget
    spent += np.bincount(sample[keep], minlength=len(spent))
    return keep


def _step(
    scene: Scene,
    rays: Rays,
    hits: Hits | None,
    channels: ChannelTables,
    eps: float,
    depth: int,
    out: NDArray[np.float64],
) -> list[Rays | Split]:
    """One bounce of a batch: the light it gathers (background, local Phong terms) into
    ``out``, and the rays it sends on (reflected; refracted, or to be split)."""
    settings = scene.settings
    c = channels.background.shape[-1]
    if hits is None:
        hits = trace(scene, rays.origin, rays.direction, eps)
    hit = hits.object >= 0
    band = rays.channels(c)  # (R, W) channel of each throughput column
    inside, kept = beer_lambert(
        scene,
        hits,
        rays.medium,
        lambda body, rows: _window(channels.transmittance, body, band[rows]),
    )
    rays.throughput[inside] *= kept
    miss = ~hit
    # Camera rays (depth 0) have a sample each: plain indexing; later, samples repeat.
    gather = _assign if depth == 0 else np.add.at
    gather(
        out,
        (rays.sample[miss, None], band[miss]),
        rays.throughput[miss] * channels.background[band[miss]],
    )
    if depth == settings.max_depth:  # the rays after the last hit see only the background
        return []
    rays, band = rays.take(hit), band[hit]
    obj, t, normal = hits.object[hit], hits.t[hit], hits.normal[hit]
    position = rays.origin + t[:, None] * rays.direction
    material = textured_materials(scene.materials, scene.objects, obj, position)
    kind = np.array([m.kind for m in scene.materials])[material]
    local = np.flatnonzero(kind == "phong")
    if local.size:
        points = SurfacePoints(
            position[local], normal[local], material[local], -rays.direction[local]
        )
        vis, filtered = None, []
        if settings.shadows and has_films(scene):  # shadow rays pass thin films
            vis, filtered = light_transmittance(scene, channels, points.position, points.normal,
                                                eps)  # fmt: skip
        elif settings.shadows:
            vis = visibility(scene, points.position, points.normal, eps)
        factors = geometric_factors(points, scene, vis)
        plain = factors
        if filtered:  # the rows whose light passed films: added below, through them
            plain = GeometricFactors(factors.diffuse.copy(), factors.specular.copy())
            for i, (rows, _) in enumerate(filtered):
                plain.diffuse[i, rows], plain.specular[i, rows] = 0.0, 0.0
        if rays.throughput.shape[1] == c:  # every channel: the tables as they are
            colour = phong_sum(plain, points.material, channels.phong)
        else:  # a window of bands: each ray's own rows of the tables
            colour = phong_sum(
                plain,
                np.arange(local.size),
                _window_tables(channels.phong, points.material, band[local]),
            )
        for i, (rows, through) in enumerate(filtered):
            d, s = film_products(channels, points.material[rows], i, through)
            at = band[local][rows]  # each ray's window of the filtered light
            lit_d = factors.diffuse[i, rows, None] * np.take_along_axis(d, at, 1)
            colour[rows] += lit_d + factors.specular[i, rows, None] * np.take_along_axis(s, at, 1)
        gather(out, (rays.sample[local, None], band[local]), rays.throughput[local] * colour)
    filmed = np.isfinite(channels.film_thickness)[material]  # a thin film on the surface
    rough = np.flatnonzero((kind == "conductor") & (channels.roughness[material] >= MIN_ROUGHNESS))
    if rough.size and channels.light.shape[0]:  # a rough metal's highlights: its BRDF per light
        colour = _rough_highlights(scene, channels, eps, rough, position, normal, material,
                                   band, rays, filmed)  # fmt: skip
        gather(out, (rays.sample[rough, None], band[rough]), rays.throughput[rough] * colour)
    above = position + normal * (OFFSET * eps)  # the side the ray came from
    below = position - normal * (OFFSET * eps)
    cos_i = np.abs(np.einsum("ij,ij->i", rays.direction, normal))
    weight = np.zeros_like(rays.throughput)  # of the reflected ray
    kr_rows = np.flatnonzero((kind == "phong") | (kind == "mirror"))
    weight[kr_rows] = _window(channels.mirror, material[kr_rows], band[kr_rows])
    metal = np.flatnonzero(kind == "conductor")
    if metal.size:
        m, b = material[metal], band[metal]
        n_metal, k_metal = _window(channels.n, m, b), _window(channels.k, m, b)
        weight[metal] = fresnel_conductor(cos_i[metal, None], n_metal, k_metal)
        coated = filmed[metal]
        if coated.any():  # the film over the metal, seen from outside
            rows = metal[coated]
            weight[rows] = _film_reflectance(
                channels, cos_i[rows], material[rows], band[rows], position[rows],
                n_metal[coated], k_metal[coated], 1.0,
            )  # fmt: skip
    parts: list[Rays | Split] = []
    free = np.flatnonzero(kind == "thin_film")  # a film alone in air: reflects R, passes 1 − R
    if free.size:
        r = _film_reflectance(
            channels, cos_i[free], material[free], band[free], position[free], 1.0, 0.0, 1.0
        )
        weight[free] = r
        passed = rays.throughput[free] * (1.0 - r)
        parts.append(
            Rays(below[free], rays.direction[free], passed, rays.sample[free], rays.medium[free],
                 rays.band0[free])
        )  # fmt: skip
    glass = np.flatnonzero(kind == "dielectric")
    if glass.size:
        m = material[glass]
        leaving = rays.medium[glass] == obj[glass]
        n_glass = _window(channels.n, m, band[glass])
        eta = np.where(leaving[:, None], n_glass, 1.0 / n_glass)  # n₁/n₂
        r = fresnel_dielectric(cos_i[glass, None], eta)
        coated = filmed[glass]
        if coated.any():  # the film on the glass's outer face, met from either side
            inside, outside = n_glass[coated], np.ones_like(n_glass[coated])
            out = leaving[coated][:, None]
            rows = glass[coated]
            r[coated] = _film_reflectance(
                channels, cos_i[rows], m[coated], band[rows], position[rows],
                np.where(out, outside, inside), 0.0, np.where(out, inside, outside),
            )  # fmt: skip
        weight[glass] = r
        medium = np.where(leaving, -1, obj[glass])
        tolerance = math.radians(settings.split_tolerance_deg)
        parts += _refracted(
            rays, glass, eta, r, normal[glass], below[glass], medium,
            channels.dispersive[m], tolerance,
            None if channels.monotonic is None else channels.monotonic[m],
        )  # fmt: skip
    throughput = rays.throughput * weight
    go = np.flatnonzero(throughput.max(axis=1, initial=0.0) >= MIN_THROUGHPUT)
    mirrored = reflect(rays.direction[go], normal[go])
    parts.insert(
        0,
        Rays(
            above[go], mirrored, throughput[go], rays.sample[go], rays.medium[go],
            rays.band0[go],
        ),
    )  # fmt: skip
    return parts


def _rough_highlights(scene, channels, eps, rows, position, normal, material, band, rays,
                      filmed) -> NDArray[np.float64]:  # fmt: skip
    """The light (R, W) of every point, spot and directional light reflected by the rough
    conductors at the batch's ``rows``: Σ_i E_i · F(ωo·h) · f·cos θᵢ per unit F
    (:func:`spectral.renderer.phong.rough_light_factors`, shadowed as set), F per
    throughput column from the conductor's n + ik at its channel (or its coating's film),
    times π in the classic flavour (whose Lambert term is cos θ, π times kd/π·cos θ: a
    rough metal keeps its brightness beside a Phong surface in either flavour)."""
    m, b = material[rows], band[rows]
    points = SurfacePoints(position[rows], normal[rows], m, -rays.direction[rows])
    vis = None
    light = channels.light[:, b]  # (L, R, W)
    if scene.settings.shadows and has_films(scene):  # through thin films, filtered by them
        vis, filtered = light_transmittance(scene, channels, points.position, points.normal, eps)
        for i, (at, through) in enumerate(filtered):
            light[i, at] *= np.take_along_axis(through, b[at], 1)
    elif scene.settings.shadows:
        vis = visibility(scene, points.position, points.normal, eps)
    factors = rough_light_factors(points, scene, channels.roughness[m], vis)
    n_metal, k_metal = _window(channels.n, m, b), _window(channels.k, m, b)
    coated = np.flatnonzero(filmed[rows])
    at = position[rows[coated]]

    def reflectance(cos: NDArray[np.float64]) -> NDArray[np.float64]:
        r = fresnel_conductor(cos[:, None], n_metal, k_metal)
        if coated.size:  # the film over the metal, seen from outside
            r[coated] = _film_reflectance(
                channels, cos[coated], m[coated], b[coated], at, n_metal[coated],
                k_metal[coated], 1.0,
            )  # fmt: skip
        return r

    colour = rough_light_sum(factors, reflectance, light)
    return colour * math.pi if scene.settings.shading == "classic" else colour


def _film_reflectance(
    channels: ChannelTables, cos_i, material, band, position, n_substrate, k_substrate,
    n_outside,
) -> NDArray[np.float64]:  # fmt: skip
    """The unpolarised reflectance (R, W) of each row's thin film (its ``material``'s, its
    thickness at the hit ``position`` (R, 3), world units) at the wavelength of each
    throughput column's channel ``band`` (R, W), on a substrate n + ik (per row and
    column, or one value), seen from ``n_outside``
    (:func:`spectral.optics.thin_film.thin_film_reflectance`)."""
    thickness = film_thickness(channels, material, position)
    return thin_film_reflectance(
        cos_i[:, None], channels.wavelength[band], thickness[:, None],
        _window(channels.film_n, material, band), n_substrate, k_substrate, n_outside,
    )  # fmt: skip


def _assign(out: NDArray, index: tuple, values: NDArray) -> None:
    """``out[index] += values`` for indices that do not repeat (np.add.at's result, faster)."""
    out[index] += values


def _window(table: NDArray, material: NDArray[np.intp], band: NDArray[np.intp]) -> NDArray:
    """Rows of a per-material table (M, C) for rays of ``material`` (R,) at their channels
    ``band`` (R, W): (R, W)."""
    return table[material[:, None], band]


def _window_tables(tables: PhongProducts, material, band) -> PhongProducts:
    """The Phong tables of each ray, at its channels ``band`` (R, W): one row per ray."""
    lights = np.arange(tables.diffuse.shape[1])[None, :, None]
    m = material[:, None, None]
    return PhongProducts(
        _window(tables.ambient, material, band),
        tables.diffuse[m, lights, band[:, None, :]],
        tables.specular[m, lights, band[:, None, :]],
    )


@dataclass(eq=False)
class Split:
    """Refracted rays at a dispersive surface still to be split into band groups (made
    when their batch is taken): ``start`` (S, 3) origins beyond the surface, ``direction``
    (S, 3) incident, ``normal`` (S, 3), ``eta`` (S, C) n₁/n₂ per band, ``throughput``
    (S, C) after T = 1 − R, ``sample`` and ``medium`` (S,) as :class:`Rays`, and the
    split ``tolerance`` (radians)."""

    start: NDArray[np.float64]
    direction: NDArray[np.float64]
    normal: NDArray[np.float64]
    eta: NDArray[np.float64]
    throughput: NDArray[np.float64]
    sample: NDArray[np.intp]
    medium: NDArray[np.intp]
    band0: NDArray[np.intp]
    tolerance: float

    def __len__(self) -> int:
        return len(self.sample)

    def take(self, rows) -> Split:
        fields = ("start", "direction", "normal", "eta", "throughput", "sample", "medium")
        parts = (getattr(self, f)[rows] for f in (*fields, "band0"))
        return Split(*parts, self.tolerance)

    def split(self) -> Rays:
        """One ray per group of bands (see :func:`_band_groups`), each carrying only its
        own window of bands."""
        t_dir, _ = refract(self.direction[:, None, :], self.normal[:, None, :], self.eta)
        groups = _band_groups(t_dir, self.throughput >= MIN_THROUGHPUT, self.tolerance)
        # Each group's first and last band, from the active entries in row-major order
        # (a group's bands are contiguous among its ray's active ones).
        row, band = np.nonzero(groups >= 0)
        key = groups[row, band] + row * groups.shape[1]
        first = np.r_[True, key[1:] != key[:-1]]
        last = np.r_[key[1:] != key[:-1], True]
        ray, lo, hi = row[first], band[first], band[last]
        direction = t_dir[ray, (lo + hi) // 2]
        width = int((hi - lo).max(initial=0)) + 1
        column = lo[:, None] + np.arange(width)  # the group's bands, in this window
        inside = column <= hi[:, None]
        column = np.minimum(column, groups.shape[1] - 1)
        inside &= groups[ray[:, None], column] >= 0  # gaps of inactive bands carry nothing
        throughput = np.where(inside, self.throughput[ray[:, None], column], 0.0)
        return Rays(
            self.start[ray], direction, throughput, self.sample[ray], self.medium[ray],
            self.band0[ray] + lo,
        )  # fmt: skip


def _refracted(
    rays: Rays,
    rows: NDArray[np.intp],
    eta: NDArray[np.float64],
    reflectance: NDArray[np.float64],
    normal: NDArray[np.float64],
    start: NDArray[np.float64],
    medium: NDArray[np.intp],
    dispersive: NDArray[np.bool_],
    tolerance: float,
    monotonic: NDArray[np.bool_] | None = None,
) -> list[Rays | Split]:
    """The refracted rays of the batch's ``rows`` at a dielectric: weight T = 1 − R per
    channel; where the index differs between channels and the bands' directions differ by
    more than ``tolerance``, a :class:`Split` to be made into band groups. ``monotonic``
    (per row; None: all) whether the row's glass has n monotonic over the channels."""
    d = rays.direction[rows]
    throughput = rays.throughput[rows] * (1.0 - reflectance)
    sample, band0 = rays.sample[rows], rays.band0[rows]
    parts: list[Rays | Split] = []
    whole = np.flatnonzero(~dispersive)
    if whole.size:  # one index for every channel: one direction
        t_dir, _ = refract(d[whole], normal[whole], eta[whole, 0])
        parts.append(
            Rays(
                start[whole], t_dir, throughput[whole], sample[whole], medium[whole],
                band0[whole],
            )
        )  # fmt: skip
    split = np.flatnonzero(dispersive)
    if split.size:
        # A ray whose active bands' extreme directions agree within the tolerance (one band
        # left after an earlier split, or a weakly dispersive glass) stays whole: n is
        # monotonic in λ, so the extremes bound every band's direction (where it is not,
        # the split compares every band: _band_groups).
        active = throughput[split] >= MIN_THROUGHPUT
        carried = active.any(axis=1)  # the others are totally reflected in every band
        split, active = split[carried], active[carried]
        lo, hi = _active_span(active)
        ds, ns = d[split], normal[split]
        dir_lo, _ = refract(ds, ns, eta[split, lo])
        dir_hi, _ = refract(ds, ns, eta[split, hi])
        agree = np.einsum("ij,ij->i", dir_lo, dir_hi) >= math.cos(tolerance)
        if monotonic is not None:
            agree &= monotonic[split]
        narrow = (lo == hi) | (agree & (tolerance > 0))
        one = split[narrow]
        if one.size:
            mid = (lo[narrow] + hi[narrow]) // 2
            t_dir, _ = refract(ds[narrow], ns[narrow], eta[one, mid])
            parts.append(
                Rays(start[one], t_dir, throughput[one], sample[one], medium[one], band0[one])
            )
        wide = split[~narrow]
        if wide.size:
            parts.append(
                Split(
                    start[wide], d[wide], normal[wide], eta[wide], throughput[wide],
                    sample[wide], medium[wide], band0[wide], tolerance,
                )
            )  # fmt: skip
    out: list[Rays | Split] = []
    for part in parts:
        keep = np.flatnonzero(part.throughput.max(axis=1, initial=0.0) >= MIN_THROUGHPUT)
        out.append(part.take(keep))
    return out


def _band_groups(
    directions: NDArray[np.float64], active: NDArray[np.bool_], tolerance: float
) -> NDArray[np.intp]:
    """Group id per ray and band (S, C): runs of contiguous active bands whose directions
    lie within ``tolerance`` (radians) of the run's first band; −1 for inactive bands."""
    s, c, _ = directions.shape
    groups = np.full((s, c), -1, dtype=np.intp)
    current = np.full(s, -1, dtype=np.intp)
    first = np.zeros((s, 3))
    cos_tol = math.cos(tolerance)
    for b in range(c):
        on = active[:, b]
        cos = np.einsum("ij,ij->i", directions[:, b], first)
        new = on & ((current < 0) | (cos < cos_tol) | (tolerance == 0))
        current = current + new
        first[new] = directions[new, b]
        groups[on, b] = current[on]
    return groups


def _active_span(active: NDArray[np.bool_]) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """(first, last) active band of each row of ``active`` (R, C)."""
    c = active.shape[1]
    return np.argmax(active, axis=1), c - 1 - np.argmax(active[:, ::-1], axis=1)


# --- rendering ---------------------------------------------------------------------------


class BudgetNote:
    """Says once on stderr, the first time a camera ray's tree reaches
    :data:`RAY_BUDGET` in a render, that its later rays are left out."""

    def __init__(self, max_depth: int) -> None:
        self.max_depth = max_depth
        self.said = threading.Event()

    def __call__(self, count: int) -> None:
        if self.said.is_set():
            return
        self.said.set()
        print(
            f"note: whitted integrator: {count} camera ray(s) of a tile reached the budget of "
            f"{RAY_BUDGET} rays per camera ray (at glass both the reflected and the refracted "
            f"ray go on: between mirrors the tree grows as 2^depth, up to max_depth "
            f"{self.max_depth}); their later rays are left out, so those pixels lack that "
            "light; a smaller [settings] max_depth bounds the tree",
            file=sys.stderr,
            flush=True,
        )


@dataclass(frozen=True, eq=False)
class WhittedTransport:
    """The whitted integrator's transport for one render (made by :func:`transport`):
    ``channels[model]`` each model's tables and optics (the spectral model per band),
    ``fast`` the spectral model's projected tables for camera rays that end at their first
    hit (None when the bands are kept), ``camera_fast`` the same through the sensor's exit,
    ``specular`` (materials,) whether a material sends on a ray."""

    scene: Scene
    models: tuple[Model, ...]
    projection: Projection
    sensor: film.SensorExit | None
    keep_spectra: bool
    eps: float
    channels: dict[str, ChannelTables]
    fast: ChannelTables | None
    camera_fast: ChannelTables | None
    specular: NDArray[np.bool_]
    threads: int = 1
    budget_note: Callable[[int], None] | None = None

    def __call__(self, o: NDArray[np.float64], d: NDArray[np.float64], sample) -> film.Samples:
        scene, eps, projection, sensor = self.scene, self.eps, self.projection, self.sensor
        channels, fast, keep_spectra = self.channels, self.fast, self.keep_spectra
        hits = trace(scene, o, d, eps)
        refuse_camera_in_glass(scene, hits)
        # Camera rays that end at their first hit (a miss, or Phong without a mirror term)
        # are shaded as the direct integrator does, once for every model (one set of shadow
        # rays); the others follow their paths per model.
        hit = hits.object >= 0
        position = o[hit] + hits.t[hit, None] * d[hit]
        material = textured_materials(scene.materials, scene.objects, hits.object[hit], position)
        ends = np.ones(len(o), dtype=bool)
        ends[hit] = ~self.specular[material]
        shadows = scene.settings.shadows
        if shadows and has_films(scene):
            # a sample whose light passes a film is filtered per band: it takes the paths'
            # per-channel route (trace_paths), not the projected tables
            at = np.flatnonzero(hit)[ends[hit]]
            blocked = ~visibility(scene, position[ends[hit]], hits.normal[at], eps)
            ends[at[blocked.any(axis=0)]] = False
        shaded = ends[hit]
        rows = np.flatnonzero(hit)[shaded]
        points = SurfacePoints(
            position[shaded], hits.normal[rows], material[shaded], np.ascontiguousarray(-d[rows])
        )
        vis = visibility(scene, points.position, points.normal, eps) if shadows else None
        factors = geometric_factors(points, scene, vis)
        background = np.flatnonzero(~hit)
        rest = np.flatnonzero(~ends)
        colours, spectra = {}, None
        for model in channels:
            full = channels[model]
            per_band = model == "spectral" and keep_spectra
            first = fast if model == "spectral" and not per_band else full
            values = np.empty((len(o), first.background.shape[-1]))
            values[background] = first.background
            values[rows] = phong_sum(factors, points.material, first.phong)
            found = None
            if rest.size:
                found = trace_paths(scene, o[rest], d[rest], full, eps, _rows(hits, rest),
                                    on_budget=self.budget_note)  # fmt: skip
                own = model != "spectral" or per_band  # in the values' channels already
                values[rest] = found if own else projection(found)
            if per_band:
                spectra = values
            if model in self.models:
                colours[model] = projection(values) if per_band else values
            if model == "spectral" and sensor is not None:  # the same paths, the camera's exit
                colours[film.CAMERA] = _camera_values(
                    values if per_band else None, found, rest, rows, background, factors,
                    points.material, self.camera_fast, sensor,
                )  # fmt: skip
        return film.Samples(hits.object, colours, spectra)


def transport(request: RenderRequest) -> WhittedTransport:
    """The whitted integrator's :class:`~spectral.renderer.render.Transport` for
    ``request``, on the camera's samples and the film's tiles, as the direct integrator.
    The spectral model is evaluated per band; its image and kept spectra are the same
    numbers, the image developed by the film."""
    scene, projection, sensor = request.scene, request.projection, request.sensor
    choose_engine(scene, request.backend)
    eps = scene_epsilon(scene, request.camera)
    keep_spectra = request.keep_spectra
    need_bands = keep_spectra or sensor is not None  # the camera develops the bands too
    models = request.models
    wanted = list(models) + (["spectral"] if need_bands and "spectral" not in models else [])
    channels = {m: model_channels(scene, m, projection) for m in wanted}
    fast = None
    if "spectral" in wanted and not keep_spectra:
        fast = _fast_channels(scene, projection)
    camera_fast = None if sensor is None else _fast_channels(scene, sensor)
    specular = np.array([m.specular_ray for m in scene.materials], dtype=bool)
    return WhittedTransport(
        scene, models, projection, sensor, keep_spectra, eps, channels, fast, camera_fast,
        specular, budget_note=BudgetNote(scene.settings.max_depth),
    )  # fmt: skip


def _rows(hits: Hits, rows: NDArray[np.bool_]) -> Hits:
    return Hits(hits.object[rows], hits.t[rows], hits.normal[rows])


def _camera_values(
    spectra, found, rest, rows, background, factors, material, fast: ChannelTables, sensor
) -> NDArray[np.float64]:
    """Photo-electrons and photons (n, 4) of a tile's camera samples: through the sensor's
    exit, of the samples' ``spectra`` (n, Nλ) when kept, else of the paths ``found``
    (``rest``) with the fast path's projected tables at the ``rows`` that end at their
    first hit and the background at the ``background`` rows."""
    if spectra is not None:
        return sensor(spectra)
    out = np.empty((len(rows) + len(rest) + len(background), fast.background.shape[-1]))
    out[background] = fast.background
    out[rows] = phong_sum(factors, material, fast.phong)
    if found is not None:
        out[rest] = sensor(found)
    return out


def _fast_channels(scene: Scene, projection: Projection | film.SensorExit) -> ChannelTables:
    """The spectral model's fast path for paths that end at their first hit: its projected
    products (the ``"projected"`` column group), 3 channels (4 through a sensor's exit),
    no optics; through ``projection`` (the observer's or a sensor's exit)."""
    tables = channel_tables(scene, "projected", projection)
    return replace(tables, background=tables.seen_background())


# --- one ray, for checking optics -------------------------------------------------------

Event = Literal["reflect", "refract", "total internal reflection", "pass", "surface", "miss"]


@dataclass(frozen=True)
class PathEvent:
    """
    What happened at one vertex of a :class:`RayPath`.

    ``object`` index (−1 for a miss) and its ``label``, and the ``event``: reflect,
    refract, total internal reflection, pass (through a free-standing thin film, in its own
    direction), surface (a Phong hit without a mirror term: the path ends) or miss.

    Parameters
    ----------
    object : int
        Index into ``scene.objects``; −1 for a miss.
    label : str
        The object's label (e.g. ``"mesh 1 (N-BK7)"``); empty for a miss.
    event : {"reflect", "refract", "total internal reflection", "surface", "miss"}
        What the ray did there.

    Examples
    --------
    >>> import spectral as sp
    >>> scene = sp.load_scene(sp.example_scene_path("prism"))
    >>> eye = scene.camera.position
    >>> path = sp.trace_ray(scene, eye, scene.camera.look_at - eye, 550.0)
    >>> path.events[0]
    PathEvent(object=0, label='mesh 1 (N-BK7)', event='refract')
    >>> path.events[-1].event  # the checker board behind the prism
    'surface'
    """

    object: int
    label: str
    event: Event


@dataclass(frozen=True, eq=False)
class RayPath:
    """
    A single ray's path, as :func:`trace_ray` returns it.

    ``vertices`` (k, 3) hit points (world units), ``directions`` (k + 1, 3) unit
    directions of the segments (the first is the ray's own), ``events`` (k + 1 when the
    path ends in a miss, else k).

    Parameters
    ----------
    vertices : numpy.ndarray
        The k hit points, (k, 3), world units.
    directions : numpy.ndarray
        Unit directions of the segments; the first is the ray's own.
    events : tuple of PathEvent
        What happened at each vertex (and the miss, when the path ends in one).

    Examples
    --------
    A ray reflected off the prism's entry face leaves the scene:

    >>> import spectral as sp
    >>> scene = sp.load_scene(sp.example_scene_path("prism"))
    >>> eye = scene.camera.position
    >>> path = sp.trace_ray(scene, eye, scene.camera.look_at - eye, 550.0, follow="reflect")
    >>> [event.event for event in path.events], path.vertices.shape, path.directions.shape
    (['reflect', 'miss'], (1, 3), (2, 3))
    """

    vertices: NDArray[np.float64]
    directions: NDArray[np.float64]
    events: tuple[PathEvent, ...]


def _vector(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """``value`` as a (1, 3) array of finite numbers, else a SpectralError naming it."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        array = None
    if array is None or array.size != 3 or not np.all(np.isfinite(array)):
        raise SpectralError(
            f"trace_ray: {name} must be 3 finite numbers (x, y, z), found {value!r}"
        )
    return array.reshape(1, 3)


def trace_ray(
    scene: Scene,
    origin: ArrayLike,
    direction: ArrayLike,
    wavelength_nm: float,
    follow: Literal["transmit", "reflect"] = "transmit",
    max_depth: int | None = None,
) -> RayPath:
    """Follow one ray of wavelength ``wavelength_nm`` (nm) through the scene's mirrors,
    conductors and dielectrics (at most ``max_depth`` hits, default the scene's).

    At a dielectric the path takes the refracted ray (``follow="transmit"``; the reflected
    one where light is totally reflected) or the reflected one (``"reflect"``); mirrors and
    conductors reflect; a Phong surface ends the path unless it has a ``mirror`` term.
    The origin must lie outside every glass object (media are tracked from there): a ray
    that meets a glass from inside while outside every glass is a located error.

    Parameters
    ----------
    scene : Scene
        The scene's objects and materials.
    origin : array_like
        The ray's origin (3,), world units, outside every glass object.
    direction : array_like
        Its direction (3,), non-zero (normalised here).
    wavelength_nm : float
        The wavelength, nm, at which the dielectrics' n is taken.
    follow : {"transmit", "reflect"}, optional
        The branch taken at a dielectric; default ``"transmit"``.
    max_depth : int, optional
        Most hits followed (1 to 1000, as ``[settings] max_depth``); default None (the
        scene's ``max_depth``).

    Returns
    -------
    RayPath
        The vertices, segment directions and events.

    Raises
    ------
    SpectralError
        If ``follow``, the origin, the direction, the wavelength or ``max_depth`` is
        invalid, or the ray meets a glass from inside while outside every glass.

    Examples
    --------
    Dispersion in the prism scene: blue leaves the N-BK7 prism bent more than red.

    >>> import spectral as sp
    >>> scene = sp.load_scene(sp.example_scene_path("prism"))
    >>> eye = scene.camera.position
    >>> towards = scene.camera.look_at - eye
    >>> blue = sp.trace_ray(scene, eye, towards, 450.0)
    >>> [event.event for event in blue.events]
    ['refract', 'refract', 'surface']
    >>> blue.directions[-1].round(4).tolist()
    [0.9392, -0.3433, 0.0]
    >>> sp.trace_ray(scene, eye, towards, 650.0).directions[-1].round(4).tolist()
    [0.9448, -0.3276, 0.0]
    """
    if follow not in ("transmit", "reflect"):
        raise SpectralError(f"follow must be 'transmit' or 'reflect', found {follow!r}")
    scene = prepare(scene)
    o, d = _vector(origin, "origin"), _vector(direction, "direction")
    if not np.linalg.norm(d) > 0:
        raise SpectralError("trace_ray: direction must be non-zero, found [0, 0, 0]")
    d = d / np.linalg.norm(d)
    wl = wavelength_nm
    if isinstance(wl, bool) or not isinstance(wl, int | float | np.integer | np.floating):
        raise SpectralError(f"trace_ray: wavelength must be a number of nm, found {wl!r}")
    wl = float(wl)
    if not (math.isfinite(wl) and wl > 0):
        raise SpectralError(f"trace_ray: wavelength must be a positive number of nm, found {wl}")
    eps = scene_epsilon(scene, scene.camera, o)
    depth = scene.settings.max_depth if max_depth is None else max_depth
    whole = not isinstance(depth, bool) and isinstance(depth, int | np.integer)
    if not whole or not 1 <= depth <= MAX_DEPTH_LIMIT:
        raise SpectralError(
            f"trace_ray: max_depth must be a whole number from 1 to {MAX_DEPTH_LIMIT} (as "
            f"[settings] max_depth), found {depth!r}"
        )
    vertices, directions, events = [], [d[0].copy()], []
    medium = -1
    for _ in range(depth):
        hits = trace(scene, o, d, eps)
        k = int(hits.object[0])
        if k < 0:
            events.append(PathEvent(-1, "", "miss"))
            break
        p = o + hits.t[0] * d
        normal = hits.normal
        obj = scene.objects[k]
        index = textured_materials(scene.materials, scene.objects, hits.object, p)[0]
        material = scene.materials[index]
        vertices.append(p[0])
        if material.kind == "dielectric":
            if medium < 0 and not outside(scene, hits.object, hits.front)[0]:  # an exit face
                raise SpectralError(
                    f"trace_ray: the ray meets glass object {obj.label!r} from inside at "
                    f"{np.round(p[0], 9).tolist()} while outside every glass: the origin "
                    "is inside it; media are tracked per ray and need the origin outside"
                )
            n = float(material.ior.n(wl))
            eta = n if medium == k else 1.0 / n
            t_dir, tir = refract(d, normal, eta)
            if follow == "transmit" or tir[0]:
                event = "total internal reflection" if tir[0] else "refract"
                if not tir[0]:
                    medium = -1 if medium == k else k
                    d, o = t_dir, p - normal * (OFFSET * eps)
                else:
                    d, o = t_dir, p + normal * (OFFSET * eps)
            else:
                event = "reflect"
                d, o = reflect(d, normal), p + normal * (OFFSET * eps)
        elif material.kind == "thin_film":  # a film in air: it passes on straight, or not
            if follow == "transmit":
                event, o = "pass", p - normal * (OFFSET * eps)
            else:
                event = "reflect"
                d, o = reflect(d, normal), p + normal * (OFFSET * eps)
        elif material.kind in ("mirror", "conductor") or material.mirror is not None:
            event = "reflect"
            d, o = reflect(d, normal), p + normal * (OFFSET * eps)
        else:
            events.append(PathEvent(k, obj.label, "surface"))
            break
        events.append(PathEvent(k, obj.label, event))  # type: ignore[arg-type]
        directions.append(d[0].copy())
    return RayPath(np.array(vertices).reshape(-1, 3), np.array(directions), tuple(events))
