"""The ``path`` integrator: the reflection equation by Monte Carlo path tracing.

Each camera sample (:meth:`spectral.scene.camera.Camera.sample_rays`) starts one path.
At every surface hit the path gathers

- next-event estimation to every light: the point and directional lights exactly as the
  direct integrator shades them (:func:`spectral.renderer.phong.geometric_factors`, with
  shadow rays), and one sample on each area light (an object whose material has an
  ``emission``: uniform on its area, pdf converted to solid angle, :mod:`spectral.scene.lights`);
- and it samples the BSDF (:mod:`spectral.renderer.bsdf`: Lambert kd/π and the normalised
  Phong lobe, importance-sampled; Whitted's mirror term, mirrors, conductors,
  dielectrics and free-standing thin films as delta lobes) to continue.

A rough conductor (``roughness`` α ≥ :data:`~spectral.renderer.microfacet.MIN_ROUGHNESS`;
below, an ideal one) is the GGX microfacet lobe of :mod:`spectral.renderer.microfacet`
with the conductor's Fresnel reflectance per channel (:func:`conductor_reflectance`, the
one Fresnel of :mod:`spectral.optics`, or its coating's film): next-event estimation
evaluates f = F(ωo·h) D G₂/(4 cos θi cos θo) towards every light as at a Phong hit, and the
path goes on along the view reflected about a visible normal m drawn from the view
(:func:`spectral.renderer.bsdf.sample_rough`) with the weight F(ωo·m) G₂/G₁(ωo) per
channel; that direction's pdf weighs the emitters it finds against next-event estimation.
Both models take F from their own n + ik (the RGB model's at its channels' wavelengths)
along the same directions.

A rough dielectric (``roughness`` α ≥ MIN_ROUGHNESS on a glass without a film) is GGX
reflection and transmission (Walter et al. 2007, in pbrt-v4's ``DielectricBxDF`` form):
the path draws a visible normal m from the view, reflects about it with the probability P
of the Fresnel reflectance at ωo·m of the glass's mean index (a dispersive glass's hero
band's, which also sets the refracted direction, as at ideal glass), else refracts through
it (the one ``refract``), each channel weighted R/P or (1 − R)/(1 − P) times G₂/G₁(ωo);
no radiance is scaled by η² (nor at ideal glass), so α → 0 is the ideal glass.
Next-event estimation evaluates the reflection lobe towards every light and, from inside
clear glass, the transmission lobe towards the lights outside (:func:`_next_event_rough`);
refraction into glass and at dispersive glass is found by BSDF sampling alone.

Thin films (:mod:`spectral.optics.thin_film`, per channel at the channel's wavelength,
at the film's thickness at the hit, :func:`~spectral.renderer.tables.film_thickness`):
a coated conductor reflects with the film's R over the metal's n + ik; a coated
dielectric reflects with the film's R and refracts (unchanged in direction) with 1 − R,
the film seen from outside (index 1 over the glass) or from inside (the glass's index over
air); a ``thin_film`` reflects with R or passes straight on with 1 − R. The branch is
chosen with a probability of the film alone, its R averaged over the spectral bands
(:func:`film_choice`), so every band rides every path in both models, as at glass.
Shadow rays pass ``thin_film`` objects, filtered by 1 − R per channel at each crossing
(:mod:`spectral.renderer.shadows`; from the k-th hit at most max_depth − 1 − k of them,
as many as a path from there could pass straight on before its last hit).

Emitters found by BSDF sampling and emitters sampled by next-event estimation are combined
with multiple importance sampling (power heuristic); delta lobes and camera rays see
emitters with weight 1. A ``thin_film`` passed straight on is a null interface for MIS:
the path keeps the pdf of its last sampled direction and its distance from that vertex
(the light's pdf is taken over the whole distance), as next-event estimation from that
vertex passes the film too; a reflection off a film is a delta lobe. The ambient lights
become a uniform environment of their radiance, found only by BSDF sampling (rays that
leave the scene); camera rays that miss see the background when the scene sets one, else
the environment. Paths end after ``max_depth`` surface hits (the rays leaving the last hit
still find emitters and the environment: ``max_depth = 1`` is direct lighting). From the
``[settings] roulette_depth``-th hit on (5 by default), a path survives each hit with
probability q = the hit material's mean albedo over the grid (kd + ks + kr, a fluorescent
material's kd being its matrix's mean energy yield: :func:`diffuse_albedo`; a conductor's
mean Fresnel reflectance at normal incidence, 1 for glass), clamped to [0.05, 1], and
carries 1/q: Russian roulette on a number that depends on the material only, so both
models and every band make the same decision.

At a fluorescent Phong hit (a reradiation matrix D[out, in]) light changes band: light
arriving at band λi leaves at every λo with D[o, i]. Every band of the camera sample is
measured at once, so past such a bounce the camera path's throughput is a matrix, each
camera band's row the importance it carries over the bands, mapped as β_in = β_out @ D
(the matrix transposed: importance goes from the emission side it arrived at to the
excitation side it goes on to). Rather than carry Nλ × Nλ numbers per path, the bounce
opens a frame (:class:`Frames`): the path goes on with a fresh per-band throughput of 1
and gathers, per band, the light arriving at the bounce along its next direction, and
when the paths end the frame applies the bounce to that light on the light's side,
β ⊙ (ks f_s cos/pdf ⊙ L + f_d cos/pdf · D @ L), into the sink before it (nested bounces
nest their frames). That is the same estimator, with one Nλ × Nλ product per
fluorescent bounce. Next-event estimation at a fluorescent hit applies D to the light:
the point, spot and directional lights' products are D @ E (the tables'), an area
light's diffuse part D @ Le. The RGB models' matrices are their diagonals (the diffuse
colour), so their channels ride the same paths as at any surface.

Both models follow the same paths: one batch carries the spectral model's Nλ channels and
the RGB model's 3 channels (and the prefiltered RGB model's 3, when asked for) side by
side on its trailing channel axis, so directions, lobe
choices and roulette are made once, from model-independent numbers (lobe probabilities
from the spectral model's mean kd, ks, kr; a glass's reflection probability from its
spectral index). Every band rides every path: the spectral image has no colour noise.

Random numbers come from the render's sampler (``[settings] sampler``,
:mod:`spectral.renderer.sampler`: padded Owen-scrambled Sobol by default, or independent
numbers), each a function of (seed, camera sample, depth, dimension), so an image does
not depend on tiles, batch sizes or passes. At dispersive glass a hero band sets the path
(see :func:`_hero_band`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.projection import Projection
from ..optics import fresnel_conductor, fresnel_dielectric, reflect, refract
from ..optics.ior import D_LINE_NM
from ..optics.thin_film import thin_film_reflectance
from ..rays.selection import choose_engine
from ..rgbmodel.fluorescence import RGB_MODELS
from ..rgbmodel.inputs import prepare
from ..scene.camera import Camera
from ..scene.lights import area_lights
from ..scene.loader import Scene
from ..scene.materials import textured_materials
from ..scene.settings import DEFAULT_ROULETTE_DEPTH
from ..spectra.bispectral import reradiated
from . import bsdf, film
from .microfacet import MIN_ROUGHNESS
from .phong import (
    GeometricFactors,
    Model,
    SurfacePoints,
    geometric_factors,
    phong_sum,
    rough_light_factors,
    rough_light_sum,
    rough_transmission_factors,
)
from .raycast import (
    OFFSET,
    Hits,
    beer_lambert,
    occluded,
    refuse_camera_in_glass,
    scene_epsilon,
    trace,
    visibility,
)
from .sampler import DEFAULT_SAMPLER, vertex_dimensions, vertex_numbers
from .shadows import film_products, has_films, light_transmittance, shadow_transmittance
from .tables import ChannelTables, PhongProducts, channel_tables, film_thickness, join_tables

if TYPE_CHECKING:
    from .render import RenderRequest

MIN_SURVIVAL = 0.05
"""Least survival probability of Russian roulette (bounds the weight 1/q at 20)."""
BATCH_SAMPLES = 1 << 14
"""Camera samples traced together: paths carry Nλ + 3 channels, so this bounds memory."""
HERO_VALUES = 1 << 24
"""Most band pairs compared at once at dispersive glass (16 MiB of booleans)."""

MIN_FILM_CHOICE = 0.05
"""Least probability of either branch at a thin film (reflect or go on): bounds the
weights R/P and (1 − R)/(1 − P) where the film's mean R nears 0 or 1 but a channel's not."""

KIND_PHONG, KIND_MIRROR, KIND_CONDUCTOR, KIND_DIELECTRIC, KIND_THIN_FILM = range(5)
_KINDS = {"phong": KIND_PHONG, "mirror": KIND_MIRROR, "conductor": KIND_CONDUCTOR,
          "thin_film": KIND_THIN_FILM}  # fmt: skip


@dataclass(frozen=True, eq=False)
class Choices:
    """Model-independent numbers per material (M,): ``kind`` code, Phong ``exponent``, the
    lobe probabilities ``p_diffuse``, ``p_lobe``, ``p_mirror`` (the spectral model's mean
    kd, ks, kr over their sum), Russian roulette's ``survival``, a glass's ``eta`` (its
    mean spectral index, which sets the reflection probability and refracted direction of
    clear glass), ``n_bands`` (M, Nλ) the spectral index (a dispersive glass's hero band's),
    ``dispersive`` (M,) and the hero's ``tolerance`` (radians); a thin film's
    ``film_thickness`` (M,) nm (NaN: none), ``film_n_bands`` (M, Nλ) its spectral index and
    the bands' ``band_wavelength`` (Nλ,) nm, which set the film's branch probability
    (:func:`film_choice`)."""

    kind: NDArray[np.intp]
    exponent: NDArray[np.float64]
    p_diffuse: NDArray[np.float64]
    p_lobe: NDArray[np.float64]
    p_mirror: NDArray[np.float64]
    survival: NDArray[np.float64]
    eta: NDArray[np.float64]
    n_bands: NDArray[np.float64] | None = None
    dispersive: NDArray[np.bool_] | None = None
    tolerance: float = 0.0
    film_thickness: NDArray[np.float64] | None = None
    film_n_bands: NDArray[np.float64] | None = None
    band_wavelength: NDArray[np.float64] | None = None
    min_film_choice: float = MIN_FILM_CHOICE


def path_choices(scene: Scene) -> Choices:
    """The numbers every model's paths share (see :class:`Choices`)."""
    spectral = channel_tables(scene, "spectral")
    kinds, exponent, pd, pl, pm, survival, eta = [], [], [], [], [], [], []
    for i, m in enumerate(scene.materials):
        a_d, a_s = diffuse_albedo(m), float(m.specular.values.mean())
        a_m = float(spectral.mirror[i].mean())
        total = a_d + a_s + a_m
        if m.kind in ("dielectric", "thin_film"):  # they lose no light (but to absorption)
            kinds.append(KIND_DIELECTRIC if m.kind == "dielectric" else KIND_THIN_FILM)
            survival.append(1.0)
            eta.append(float(spectral.n[i].mean()) if m.kind == "dielectric" else 1.0)
        else:
            kinds.append(_KINDS[m.kind])
            if m.kind == "conductor":
                n, k = m.ior.nk(np.array([D_LINE_NM]))
                albedo = float(fresnel_conductor(np.ones(1), n, k)[0])
            elif m.kind == "mirror":
                albedo = a_m
            else:
                albedo = total
            survival.append(min(1.0, max(MIN_SURVIVAL, albedo)))
            eta.append(1.0)
        exponent.append(m.exponent)
        if m.kind == "phong" and total > 0:
            pd.append(a_d / total), pl.append(a_s / total), pm.append(a_m / total)
        else:
            pd.append(0.0), pl.append(0.0), pm.append(1.0 if m.kind != "phong" else 0.0)
    f = np.array
    return Choices(
        f(kinds, dtype=np.intp), f(exponent, dtype=float), f(pd), f(pl), f(pm), f(survival),
        f(eta), spectral.n, spectral.dispersive, math.radians(scene.settings.split_tolerance_deg),
        spectral.film_thickness, spectral.film_n, spectral.wavelength,
    )  # fmt: skip


def film_choice(
    choices: Choices, m, cos_i, thickness, n_substrate, n_outside
) -> NDArray[np.float64]:
    """The probability (R,) that a path reflects at a thin film (materials ``m`` (R,) at
    ``cos_i`` (R,), ``thickness`` (R,) nm at the hit (:func:`film_thickness`), on a
    substrate of real index ``n_substrate``, seen from ``n_outside``: (R, Nλ) per
    spectral band, or one value): the film's reflectance averaged over the
    spectral bands, within [P₀, 1 − P₀] (P₀ ``choices.min_film_choice``). A number of
    the material and the geometry alone, so every model takes the same branch; each
    channel's weight R/P or (1 − R)/(1 − P) keeps its own expected light."""
    r = thin_film_reflectance(
        cos_i[:, None], choices.band_wavelength, thickness[:, None], choices.film_n_bands[m],
        n_substrate, 0.0, n_outside,
    )  # fmt: skip
    low = choices.min_film_choice
    return np.clip(r.mean(axis=1), low, 1.0 - low)


def film_reflectance(
    tables: ChannelTables, m, cos_i, thickness, n_substrate, k_substrate, n_outside
) -> NDArray[np.float64]:
    """The unpolarised reflectance (R, C) of the thin film of materials ``m`` (R,) at
    ``cos_i`` (R,), ``thickness`` (R,) nm at the hit (:func:`film_thickness`), per
    channel, at each channel's wavelength, on a substrate n + ik (per row and channel, or
    one value) seen from ``n_outside``
    (:func:`spectral.optics.thin_film.thin_film_reflectance`)."""
    return thin_film_reflectance(
        cos_i[:, None], tables.wavelength, thickness[:, None], tables.film_n[m],
        n_substrate, k_substrate, n_outside,
    )  # fmt: skip


def diffuse_albedo(material) -> float:
    """The mean over the grid of a material's diffuse albedo (unitless), which sets its
    lobe probabilities and Russian roulette: kd's; a fluorescent material's, its matrix's
    mean energy yield, the mean column sum of |D| (Σ_o |D[o, i]| per excitation band: what
    a bounce returns of a flat throughput; the mean of the row sums too, so it is also
    what the surface returns of a flat light). Any positive number keeps the estimator
    unbiased; this one keeps the weights β @ D / P(diffuse) about as bounded as kd's, and
    a matrix with no diagonal (a pure fluorophore) still has its diffuse part sampled."""
    if material.fluorescence is None:
        return float(material.diffuse.values.mean())
    return float(np.abs(material.fluorescence.matrix).sum(axis=0).mean())


def trace_paths(
    scene: Scene,
    origins: NDArray[np.float64],
    directions: NDArray[np.float64],
    sample: NDArray[np.intp],
    tables: ChannelTables,
    choices: Choices,
    seed: int,
    eps: float,
    first: Hits | None = None,
    sampler: str = DEFAULT_SAMPLER,
    rr_depth: int = DEFAULT_ROULETTE_DEPTH,
) -> NDArray[np.float64]:
    """Radiance (n, C) of the camera rays ``origins``, ``directions`` (n, 3), one path each,
    W·sr⁻¹·m⁻²·nm⁻¹ per channel; ``sample`` (n,) their camera-sample ids (pixel <<
    SAMPLE_BITS | index in the pixel: the random numbers' counters); ``first``: their hits
    when already traced; ``sampler``: a name of :data:`spectral.renderer.sampler.SAMPLERS`;
    ``rr_depth``: the hit from which Russian roulette plays.

    Each path adds its light to a sink: its camera sample's row of the radiance, or, past a
    fluorescent bounce, the light arriving at that bounce (a :class:`Frames` row), which
    the matrix turns into the sample's light when the paths end."""
    n = len(origins)
    c = tables.background.shape[-1]
    out = np.zeros((n, c))
    frames = Frames(out)
    max_depth = scene.settings.max_depth
    emitters = area_lights(scene)
    dims = vertex_dimensions(len(emitters), f"{scene.source}: [[objects]]")
    lights_pdf = _light_pdf_table(scene, emitters)
    o = np.asarray(origins, dtype=np.float64)
    d = np.asarray(directions, dtype=np.float64)
    row = np.arange(n)  # the camera sample of each path
    slot = np.arange(n)  # the row it adds to in its sink
    sink = np.full(n, -1, dtype=np.intp)  # the frame it adds to (−1: the radiance)
    beta = np.ones((n, c))  # throughput
    pdf_prev = np.full(n, np.inf)  # BSDF density of the last direction; inf: delta/camera
    travelled = np.zeros(n)  # from that direction's vertex to the ray's origin (films passed)
    films = has_films(scene)
    medium = np.full(n, -1, dtype=np.intp)
    hits = first
    for depth in range(max_depth + 1):
        if len(row) == 0:
            break
        if hits is None:
            hits = trace(scene, o, d, eps)
        hit = hits.object >= 0
        inside, kept = beer_lambert(scene, hits, medium, lambda body, _: tables.transmittance[body])
        beta[inside] *= kept
        miss = np.flatnonzero(~hit)
        seen = tables.background if depth == 0 else tables.environment
        frames.add(sink[miss], slot[miss], beta[miss] * seen)
        keep = np.flatnonzero(hit)
        o, d, row, beta = o[keep], d[keep], row[keep], beta[keep]
        sink, slot = sink[keep], slot[keep]
        pdf_prev, medium, travelled = pdf_prev[keep], medium[keep], travelled[keep]
        obj, t, normal = hits.object[keep], hits.t[keep], hits.normal[keep]
        front = hits.front[keep]
        position = o + t[:, None] * d
        material = textured_materials(scene.materials, scene.objects, obj, position)
        _add_emission(frames, sink, slot, beta, tables, material, obj, front, travelled + t, d,
                      normal, pdf_prev, lights_pdf, scene)  # fmt: skip
        if depth == max_depth:
            break
        wo = -d
        u = vertex_numbers(sampler, seed, sample[row], depth, dims, len(emitters))
        kind = choices.kind[material]
        # shadow rays pass at most as many films as a path from here could (max_depth hits)
        shadows = Shadows(films, max_depth - depth - 1)
        phong = np.flatnonzero(kind == KIND_PHONG)
        if phong.size:
            _next_event(frames, sink[phong], scene, tables, choices, emitters, slot[phong],
                        beta[phong], position[phong], normal[phong], wo[phong],
                        material[phong], u[phong, 8:], eps, shadows)  # fmt: skip
        rough = np.flatnonzero(rough_conductors(tables, kind, material))
        if rough.size:
            _next_event_rough(frames, sink[rough], scene, tables, emitters, slot[rough],
                              beta[rough], position[rough], normal[rough], wo[rough],
                              material[rough], u[rough, 8:], eps, shadows)  # fmt: skip
        rough = np.flatnonzero(rough_dielectrics(tables, choices, kind, material))
        if rough.size:  # its reflection lobe (transmission is found by BSDF sampling)
            _next_event_rough(frames, sink[rough], scene, tables, emitters, slot[rough],
                              beta[rough], position[rough], normal[rough], wo[rough],
                              material[rough], u[rough, 8:], eps, shadows, choices,
                              medium[rough] == obj[rough])  # fmt: skip
        new_d, weight, remap, pdf_new, medium, start, passed = _scatter(
            scene, tables, choices, kind, material, obj, position, normal, wo, medium, u, eps
        )
        # Straight on through a thin film is a null event for MIS (next-event estimation
        # passes films too): the path keeps the last vertex's pdf and its distance from it.
        pdf_new[passed] = pdf_prev[passed]
        travelled = np.where(passed, travelled + t, 0.0)
        # Russian roulette first, so that only the survivors' throughput is computed.
        roulette = depth + 1 >= rr_depth
        q = choices.survival[material]
        alive = np.flatnonzero(u[:, 7] < q) if roulette else np.arange(len(row))
        before = beta[alive]
        beta = before * weight[alive]
        # A fluorescent bounce (its diffuse part chosen: remap > 0) opens a frame: the
        # path's throughput is then β·(ks f_s cos/pdf) + β·(f_d cos/pdf)·D, a matrix; the
        # frame keeps its two parts and the path goes on with a fresh throughput of 1.
        bounce = np.flatnonzero((tables.fluorescent[material[alive]] >= 0) & (remap[alive] > 0))
        opened = np.ones(len(alive), dtype=bool)
        if bounce.size:
            diffuse = before[bounce] * remap[alive[bounce], None]
            opened[bounce] = np.maximum(beta[bounce].max(axis=1, initial=0.0),
                                        diffuse.max(axis=1, initial=0.0)) > 0  # fmt: skip
            fresh = bounce[opened[bounce]]
            sink[alive[fresh]], slot[alive[fresh]] = frames.open(
                sink[alive[fresh]], slot[alive[fresh]], beta[fresh], diffuse[opened[bounce]],
                tables.fluorescent[material[alive[fresh]]],
            )  # fmt: skip
            beta[fresh] = 1.0
        if roulette:
            beta /= q[alive, None]
        carried = np.flatnonzero(opened & (beta.max(axis=1, initial=0.0) > 0))
        alive, beta = alive[carried], beta[carried]
        o, d, row = start[alive], new_d[alive], row[alive]
        sink, slot = sink[alive], slot[alive]
        pdf_prev, medium, travelled = pdf_new[alive], medium[alive], travelled[alive]
        hits = None
    frames.close(tables)
    return out


class Frames:
    """The open fluorescent bounces of a batch of paths, each a frame: the light that
    arrives at the bounce along the path's next direction, gathered per band in ``light``
    (R, C) by the path's later vertices, and what the bounce makes of it for the path's
    earlier sink, ``lobe`` ⊙ L + ``diffuse`` ⊙ (D @ L) (each (R, C): the throughput before
    the bounce times ks·f_s·cos/pdf, and times f_d·cos/pdf). The camera path's throughput
    past such a bounce is a matrix (light at each band reaches the camera at others); a
    frame applies it to the light once, on the light's side, when the paths end."""

    def __init__(self, out: NDArray[np.float64]) -> None:
        self.out = out  # the camera samples' radiance (n, C): sink −1
        self.light: list[NDArray[np.float64]] = []
        self.parts: list[tuple] = []  # per frame: (parent sink, parent row, lobe, diffuse, f)

    def add(self, sink: NDArray[np.intp], row: NDArray[np.intp], values: NDArray) -> None:
        """``values`` (R, C) added to each path's sink (``sink``, ``row`` (R,))."""
        if not self.light:  # no fluorescent bounce yet: every path adds to the radiance
            self.out[row] += values
            return
        for k in np.unique(sink):
            mine = np.flatnonzero(sink == k)
            target = self.out if k < 0 else self.light[k]
            target[row[mine]] += values[mine]

    def open(self, sink, row, lobe, diffuse, fluorescent) -> tuple[NDArray, NDArray]:
        """A frame for paths at a fluorescent bounce whose sinks are ``sink``, ``row``
        (R,), with the bounce's ``lobe`` and ``diffuse`` parts (R, C) and matrix indices
        ``fluorescent`` (R,): (their new sink, their new rows)."""
        self.light.append(np.zeros_like(lobe))
        self.parts.append((sink, row, lobe, diffuse, fluorescent))
        return np.full(len(row), len(self.light) - 1, dtype=np.intp), np.arange(len(row))

    def close(self, tables: ChannelTables) -> None:
        """Each frame's light through its bounce into its parent's sink, the latest first
        (a frame opens after its parent)."""
        for k in reversed(range(len(self.light))):
            sink, row, lobe, diffuse, fluorescent = self.parts[k]
            light = self.light[k]
            through = np.empty_like(light)
            for f in np.unique(fluorescent):
                mine = np.flatnonzero(fluorescent == f)
                through[mine] = reradiated(light[mine], tables.reradiation[f])
            self.add(sink, row, lobe * light + diffuse * through)


def _add_emission(frames, sink, row, beta, tables, material, obj, front, t, d, normal,
                  pdf_prev, lights_pdf, scene) -> None:  # fmt: skip
    """Light of the emitters these rays hit, weighted against next-event estimation."""
    emits = np.flatnonzero((tables.emission.max(axis=1) > 0)[material])  # per material first
    if not emits.size:
        return
    m = material[emits]
    two_sided = np.array([mat.two_sided for mat in scene.materials])[m]
    lit = np.flatnonzero(front[emits] | two_sided)
    emits = emits[lit]
    if not emits.size:
        return
    cos_l = np.abs(np.einsum("ij,ij->i", d[emits], normal[emits]))
    area = lights_pdf[obj[emits]]  # 1/area of the emitter object (0: not a light)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        pdf_light = area * t[emits] ** 2 / np.maximum(cos_l, 1e-300)
    w = bsdf.power_heuristic(pdf_prev[emits], pdf_light)
    frames.add(sink[emits], row[emits], beta[emits] * tables.emission[material[emits]] * w[:, None])


def _light_pdf_table(scene: Scene, emitters) -> NDArray[np.float64]:
    """1/area (world units⁻²) of each object that is an area light, 0 for the others."""
    table = np.zeros(len(scene.objects))
    for light in emitters:
        table[light.object] = 1.0 / light.area
    return table


def _emitter_sample(light, u, i: int, start) -> tuple[NDArray, NDArray, NDArray, NDArray]:
    """One point on the area light ``light`` (the i-th: its uniforms ``u[:, 3i:3i + 3]``) for
    each vertex whose shadow rays start at ``start`` (R, 3): the unit direction towards it
    (R, 3), its distance (R,), the light's cosine there (R,; 0 where a one-sided light
    faces away) and the sample's pdf per unit solid angle, sr⁻¹ (R,; inf where the cosine
    is 0). (Compiled: path_kernel._emitter_sample.)"""
    y, n_y = light.sample(u[:, 3 * i], u[:, 3 * i + 1], u[:, 3 * i + 2])
    to = y - start
    dist = np.sqrt(np.einsum("ij,ij->i", to, to))
    wi = to / np.maximum(dist, 1e-300)[:, None]
    cos_l = -np.einsum("ij,ij->i", n_y, wi)
    if not light.two_sided:
        cos_l = np.where(cos_l > 0, cos_l, 0.0)
    cos_l = np.abs(cos_l)
    with np.errstate(divide="ignore"):
        pdf = dist**2 / (light.area * cos_l)
    return wi, dist, cos_l, pdf


class Shadows(NamedTuple):
    """How a vertex's shadow rays are cast: ``films`` whether the scene has thin-film
    objects (:func:`spectral.renderer.shadows.has_films`; else the plain any-hit test),
    and the most films they may pass, ``crossings`` (max_depth − depth − 1: as many as a
    path from the vertex could pass before its last hit, so that next-event estimation
    and BSDF sampling cover the same paths)."""

    films: bool
    crossings: int


def _unblocked(scene, go, start, wi, dist, eps) -> NDArray[np.intp]:
    """The rows ``go`` whose shadow ray from ``start`` along ``wi`` reaches ``dist``."""
    blocked = occluded(scene, start[go], wi[go], dist[go] * (1 - 1e-7) - OFFSET * eps)
    return go[~blocked]


def _passing(scene, tables, go, start, wi, dist, eps, shadows) -> tuple[NDArray, NDArray | None]:
    """The rows ``go`` whose shadow ray from ``start`` along ``wi`` reaches ``dist`` and the
    transmittance (rows, C) of the films it passes on the way (None: a scene without
    films, :func:`_unblocked`)."""
    if not shadows.films:
        return _unblocked(scene, go, start, wi, dist, eps), None
    through = shadow_transmittance(
        scene, tables, start[go], wi[go], dist[go] * (1 - 1e-7) - OFFSET * eps, eps,
        shadows.crossings,
    )  # fmt: skip
    lit = (through > 0).any(axis=1)
    return go[lit], through[lit]


def _filtered_sum(factors, material, tables, filtered) -> NDArray[np.float64]:
    """:func:`~spectral.renderer.phong.phong_sum` of the direct lights (the path tables: no
    ambient term), each light's term at the rows whose light passed films (``filtered``,
    :func:`spectral.renderer.shadows.light_transmittance`) through them
    (:func:`spectral.renderer.shadows.film_products`)."""
    diffuse, specular = factors.diffuse.copy(), factors.specular.copy()
    for i, (rows, _) in enumerate(filtered):
        diffuse[i, rows], specular[i, rows] = 0.0, 0.0
    out = phong_sum(GeometricFactors(diffuse, specular), material, tables.phong)
    for i, (rows, through) in enumerate(filtered):
        if rows.size:
            d, s = film_products(tables, material[rows], i, through)
            out[rows] += factors.diffuse[i, rows, None] * d + factors.specular[i, rows, None] * s
    return out


def _next_event(frames, sink, scene, tables, choices, emitters, row, beta, position, normal,
                wo, material, u, eps, shadows) -> None:  # fmt: skip
    """Next-event estimation at Phong hits: every point, spot and directional light (shadowed,
    as the direct integrator shades them; a fluorescent material's products are D @ E
    already) and one sample on every area light (at a fluorescent hit, the diffuse part of
    D @ Le); the light into each path's sink (``frames``, ``sink``). Shadow rays pass thin
    films as ``shadows`` says (:class:`Shadows`), the light filtered by each: T ⊙ E
    (:mod:`spectral.renderer.shadows`)."""
    if tables.phong.diffuse.shape[1]:
        points = SurfacePoints(position, normal, material, wo)
        if shadows.films:
            vis, filtered = light_transmittance(
                scene, tables, position, normal, eps, shadows.crossings
            )
            factors = geometric_factors(points, scene, vis)
            frames.add(sink, row, beta * _filtered_sum(factors, material, tables, filtered))
        else:
            vis = visibility(scene, position, normal, eps)
            factors = geometric_factors(points, scene, vis)
            frames.add(sink, row, beta * phong_sum(factors, material, tables.phong))
    if not emitters:
        return

    exponent = choices.exponent[material]
    start = position + normal * (OFFSET * eps)
    for i, light in enumerate(emitters):
        wi, dist, cos_l, pdf_light = _emitter_sample(light, u, i, start)
        fd, fs = bsdf.phong_factors(normal, wo, wi, exponent)
        go = np.flatnonzero((cos_l > 0) & ((fd > 0) | (fs > 0)))
        if not go.size:
            continue
        go, through = _passing(scene, tables, go, start, wi, dist, eps, shadows)
        if not go.size:
            continue
        pdf_light = pdf_light[go]
        pdf_bsdf = bsdf.phong_pdf(
            normal[go], wo[go], wi[go], exponent[go],
            choices.p_diffuse[material[go]], choices.p_lobe[material[go]],
        )  # fmt: skip
        w = bsdf.power_heuristic(pdf_light, pdf_bsdf) / pdf_light
        m = material[go]
        le = tables.emission[light.material]
        if through is not None:  # the light that passed the films: T ⊙ Le per row
            le = le * through
        f = _phong_colour(tables, choices, m, fd[go] * w, fs[go] * w)
        light_in = beta[go] * f * le
        matrix = tables.fluorescent[m]
        for k in np.unique(matrix[matrix >= 0]):  # fluorescent: fd·(D @ Le) + ks·fs·Le
            mine = np.flatnonzero(matrix == k)
            g = go[mine]
            le_k = le if le.ndim == 1 else le[mine]
            light_in[mine] = beta[g] * (
                (fd[g] * w[mine])[:, None] * reradiated(le_k, tables.reradiation[k])
                + _lobe_colour(tables, choices, m[mine], fs[g] * w[mine]) * le_k
            )
        frames.add(sink[go], row[go], light_in)


def rough_conductors(tables: ChannelTables, kind, material) -> NDArray[np.bool_]:
    """Which hits (``kind`` codes and ``material`` indices (R,)) are on a rough conductor:
    a roughness α ≥ :data:`~spectral.renderer.microfacet.MIN_ROUGHNESS` (below, a mirror)."""
    return (kind == KIND_CONDUCTOR) & (tables.roughness[material] >= MIN_ROUGHNESS)


def rough_dielectrics(tables: ChannelTables, choices: Choices, kind, material) -> NDArray:
    """Which hits (``kind`` codes and ``material`` indices (R,)) are on a rough dielectric:
    a roughness α ≥ :data:`~spectral.renderer.microfacet.MIN_ROUGHNESS` (below, ideal glass;
    the loader gives a coated glass no roughness) and a mean index other than 1 (an
    index-matched surface refracts nothing: every micro-normal passes the view straight
    on, a delta that the microfacet pdf cannot carry, so it is ideal glass, as pbrt-v4's
    ``DielectricBxDF`` makes it)."""
    rough = (kind == KIND_DIELECTRIC) & (tables.roughness[material] >= MIN_ROUGHNESS)
    return rough & (choices.eta[material] != 1.0)


def glass_reflectance(tables: ChannelTables, m, leaving, cos_i) -> NDArray[np.float64]:
    """The Fresnel reflectance (R, C) per channel of the glass of materials ``m`` (R,) at
    ``cos_i`` (R,), met from outside or, where ``leaving``, from inside
    (:func:`spectral.optics.fresnel_dielectric`)."""
    n = tables.n[m]
    return fresnel_dielectric(cos_i[:, None], np.where(leaving[:, None], n, 1.0 / n))


def glass_choice(choices: Choices, m, leaving, cos_i) -> NDArray[np.float64]:
    """The reflection probability (R,) of a rough glass's micro-normal at ``cos_i`` as the
    MIS pdf counts it: the Fresnel reflectance of its mean index (``choices.eta``), a number
    of the material and the geometry alone (a dispersive glass reflects with its hero band's
    probability, :func:`_hero_band`; the power heuristic needs only the same density in
    both of its places to stay unbiased)."""
    n = choices.eta[m]
    return fresnel_dielectric(cos_i, np.where(leaving, n, 1.0 / n))


def conductor_reflectance(tables: ChannelTables, m, cos_i, position) -> NDArray[np.float64]:
    """The reflectance (R, C) of conductors ``m`` (R,) at ``cos_i`` (R,) per channel: the
    Fresnel reflectance of their n + ik (:func:`spectral.optics.fresnel_conductor`), or a
    coated one's film (its thickness at the hit ``position`` (R, 3), world units) over
    the metal seen from outside (:func:`film_reflectance`)."""
    r = fresnel_conductor(cos_i[:, None], tables.n[m], tables.k[m])
    coated = np.flatnonzero(np.isfinite(tables.film_thickness[m]))
    if coated.size:
        mc = m[coated]
        d = film_thickness(tables, mc, position[coated])
        r[coated] = film_reflectance(tables, mc, cos_i[coated], d, tables.n[mc], tables.k[mc], 1.0)
    return r


def _next_event_rough(frames, sink, scene, tables, emitters, row, beta, position, normal,
                      wo, material, u, eps, shadows, choices=None,
                      leaving=None) -> None:  # fmt: skip
    """Next-event estimation at rough conductors, or at rough glass (``leaving`` (R,)
    given: whether each hit meets its glass from inside): the microfacet BRDF evaluated
    towards every point, spot and directional light (shadowed) and towards one sample on
    every area light, weighted against BSDF sampling (the power heuristic with
    :func:`~spectral.renderer.bsdf.rough_factors`' pdf, a glass's times its reflection
    probability :func:`glass_choice`); F per channel at the half vector's cosine
    (:func:`conductor_reflectance`, :func:`glass_reflectance`). From inside clear glass
    (leaving, not dispersive) the lights outside are estimated through the transmission
    lobe too (:func:`~spectral.renderer.bsdf.rough_glass_factors`, 1 − F per channel, the
    shadow rays from the far side; MIS with 1 − :func:`glass_choice` times its pdf): from
    outside, a light beyond the glass's face is behind the object's other face too, which
    shadow rays do not pass, and a dispersive glass's bands would each want their own
    micro-normal; there transmission is found by BSDF sampling alone. Shadow rays pass
    thin films as ``shadows`` says (:class:`Shadows`), each light filtered by them."""
    alpha = tables.roughness[material]
    every = np.arange(len(material))
    through = np.zeros(len(material), dtype=bool)
    if leaving is not None:
        through = leaving & ~choices.dispersive[material]
    far = np.flatnonzero(through)

    def reflectance(g, cos):  # of the hits g (indices into these) at cosines cos
        if leaving is None:
            return conductor_reflectance(tables, material[g], cos, position[g])
        return glass_reflectance(tables, material[g], leaving[g], cos)

    if tables.light.shape[0]:
        points = SurfacePoints(position, normal, material, wo)
        vis, amounts = _direct_light(scene, tables, position, normal, eps, shadows)
        factors = rough_light_factors(points, scene, alpha, vis)
        light = rough_light_sum(factors, lambda cos: reflectance(every, cos), amounts)
        frames.add(sink, row, beta * light)
        if far.size:  # through the transmission lobe, from the far side
            points = SurfacePoints(position[far], normal[far], material[far], wo[far])
            vis, amounts = _direct_light(scene, tables, position[far], -normal[far], eps, shadows)
            factors = rough_transmission_factors(
                points, scene, alpha[far], choices.eta[material[far]], vis
            )
            light = rough_light_sum(factors, lambda cos: 1.0 - reflectance(far, cos), amounts)
            frames.add(sink[far], row[far], beta[far] * light)

    def choice(g, cos):  # the BSDF sampling's probability of reflecting (1: a conductor)
        if leaving is None:
            return np.ones(len(g))
        return glass_choice(choices, material[g], leaving[g], cos)

    _area_light_events(
        frames, sink, scene, tables, emitters, row, beta, position + normal * (OFFSET * eps),
        u, eps, shadows, lambda wi: bsdf.rough_factors(normal, wo, wi, alpha), choice,
        reflectance,
    )  # fmt: skip
    if far.size:
        _next_event_through(frames, sink[far], scene, tables, choices, emitters, row[far],
                            beta[far], position[far], normal[far], wo[far], material[far],
                            u[far], eps, shadows)  # fmt: skip


def _direct_light(scene, tables, position, normal, eps, shadows) -> tuple[NDArray, NDArray]:
    """The point, spot and directional lights' visibility (L, n) from ``position`` lifted
    along ``normal`` and their amounts per channel: the tables' (L, C), or in a scene with
    films per row (L, n, C), each light's filtered by the films its shadow ray passes
    (:func:`spectral.renderer.shadows.light_transmittance`)."""
    if not shadows.films:
        return visibility(scene, position, normal, eps), tables.light
    vis, filtered = light_transmittance(scene, tables, position, normal, eps, shadows.crossings)
    amounts = np.repeat(tables.light[:, None, :], len(position), axis=1)
    for i, (rows, through) in enumerate(filtered):
        amounts[i, rows] *= through
    return vis, amounts


def _seen(tables, light, through) -> NDArray[np.float64]:
    """Area light ``light``'s emission per channel, (C,), or where its shadow rays passed
    films times their transmittance ``through`` (rows, C)."""
    le = tables.emission[light.material]
    return le if through is None else le * through


def _next_event_through(frames, sink, scene, tables, choices, emitters, row, beta, position,
                        normal, wo, material, u, eps, shadows) -> None:  # fmt: skip
    """Next-event estimation from inside rough clear glass through its transmission lobe
    towards one sample on every area light outside (:func:`_next_event_rough`'s), the
    shadow ray from the far side, weighted against BSDF sampling by the power heuristic
    with 1 − :func:`glass_choice` times the refraction's pdf; 1 − F per channel at the
    generalised half vector's cosine."""
    alpha = tables.roughness[material]
    eta = choices.eta[material]  # from inside: n/1
    leaving = np.ones(len(material), dtype=bool)
    _area_light_events(
        frames, sink, scene, tables, emitters, row, beta, position - normal * (OFFSET * eps),
        u, eps, shadows, lambda wi: bsdf.rough_glass_factors(normal, wo, wi, alpha, eta),
        lambda g, cos: 1.0 - glass_choice(choices, material[g], leaving[g], cos),
        lambda g, cos: 1.0 - glass_reflectance(tables, material[g], leaving[g], cos),
    )  # fmt: skip


def _area_light_events(frames, sink, scene, tables, emitters, row, beta, start, u, eps,
                       shadows, lobe_of, choice, reflectance) -> None:  # fmt: skip
    """One sample on every area light from ``start`` (R, 3) through a microfacet lobe:
    ``lobe_of(wi)`` its (value, cos_h, pdf) towards the directions ``wi`` (R, 3); the
    sample weighted against BSDF sampling by the power heuristic with that pdf times
    ``choice(g, cos_h)`` (the probability the sampler takes this lobe at the hits g);
    ``reflectance(g, cos_h)`` (g, C) the lobe's Fresnel factor per channel; shadow rays
    through films as ``shadows`` says. What :func:`_next_event_rough` (reflection) and
    :func:`_next_event_through` (transmission) share."""
    for i, light in enumerate(emitters):
        wi, dist, cos_l, pdf_light = _emitter_sample(light, u, i, start)
        lobe, cos_h, pdf_bsdf = lobe_of(wi)
        go = np.flatnonzero((cos_l > 0) & (lobe > 0))
        if not go.size:
            continue
        go, through = _passing(scene, tables, go, start, wi, dist, eps, shadows)
        if not go.size:
            continue
        pdf_light = pdf_light[go]
        pdf_go = pdf_bsdf[go] * choice(go, cos_h[go])
        w = bsdf.power_heuristic(pdf_light, pdf_go) / pdf_light
        f = reflectance(go, cos_h[go]) * (lobe[go] * w)[:, None]
        frames.add(sink[go], row[go], beta[go] * f * _seen(tables, light, through))


def _phong_colour(tables, choices, m, diffuse, specular) -> NDArray[np.float64]:
    """kd·``diffuse`` + ks·``specular`` per channel (R, C) for materials ``m`` (R,); the
    lobe's term only where some material has one (a diffuse scene skips it)."""
    out = tables.diffuse[m] * diffuse[:, None]
    if choices.p_lobe[m].any():
        out += tables.specular[m] * specular[:, None]
    return out


def _lobe_colour(tables, choices, m, specular) -> NDArray[np.float64]:
    """ks·``specular`` per channel (R, C) for materials ``m`` (R,), zeros where no
    material of the rows has a lobe."""
    if choices.p_lobe[m].any():
        return tables.specular[m] * specular[:, None]
    return np.zeros((len(m), tables.specular.shape[1]))


def _scatter(scene, tables, choices, kind, material, obj, position, normal, wo, medium, u, eps):
    """Sample each path's next direction: (direction, weight (R, C) = f·cos/pdf per
    channel, ``remap`` (R,), pdf of the direction (inf for delta lobes), medium, start
    point, whether the path passed straight on through a thin film (R,)). At a
    fluorescent hit the weight holds only the lobe's part and ``remap`` the diffuse part's
    cos/(π·pdf), which acts on the throughput through the matrix, β @ D
    (:func:`trace_paths`); ``remap`` is 0 elsewhere."""
    r, c = len(kind), tables.diffuse.shape[1]
    direction = np.zeros((r, 3))
    weight = np.zeros((r, c))
    remap = np.zeros(r)
    pdf = np.full(r, np.inf)
    above = position + normal * (OFFSET * eps)
    below = position - normal * (OFFSET * eps)
    start = above.copy()
    medium = medium.copy()
    cos_o = np.einsum("ij,ij->i", wo, normal)
    mirrored = reflect(-wo, normal)
    passed = np.zeros(r, dtype=bool)

    phong = np.flatnonzero(kind == KIND_PHONG)
    if phong.size:
        m = material[phong]
        pd, pl, pm = choices.p_diffuse[m], choices.p_lobe[m], choices.p_mirror[m]
        lobe_u = u[phong, 0]
        n_p, wo_p = normal[phong], wo[phong]
        exponent = choices.exponent[m]
        diffuse_dir = bsdf.sample_cosine(n_p, u[phong, 1], u[phong, 2])
        lobe_dir = bsdf.sample_lobe(mirrored[phong], exponent, u[phong, 1], u[phong, 2])
        use_lobe = (lobe_u >= pd) & (lobe_u < pd + pl)
        use_mirror = (lobe_u >= pd + pl) & (pm > 0)  # black: no lobe at all, weight 0
        wi = np.where(use_lobe[:, None], lobe_dir, diffuse_dir)
        fd, fs = bsdf.phong_factors(n_p, wo_p, wi, exponent)
        p = bsdf.phong_pdf(n_p, wo_p, wi, exponent, pd, pl)
        # f·cos/pdf: zero where the pdf is (a lobe direction below the surface) and for
        # the mirror term's rows, which take kr/P(mirror) instead.
        scale = np.divide(1.0, p, out=np.zeros_like(p), where=(p > 0) & ~use_mirror)
        weight[phong] = _phong_colour(tables, choices, m, fd * scale, fs * scale)
        fluorescent = np.flatnonzero(tables.fluorescent[m] >= 0)
        if fluorescent.size:  # the diffuse part goes through the matrix (trace_paths)
            rows = phong[fluorescent]
            remap[rows] = (fd * scale)[fluorescent]
            weight[rows] = _lobe_colour(tables, choices, m[fluorescent], (fs * scale)[fluorescent])
        if use_mirror.any():
            rows = np.flatnonzero(use_mirror)
            weight[phong[rows]] = tables.mirror[m[rows]] / pm[rows, None]
        direction[phong] = np.where(use_mirror[:, None], mirrored[phong], wi)
        pdf[phong] = np.where(use_mirror, np.inf, p)
    rough = rough_conductors(tables, kind, material)
    metal = np.flatnonzero((kind == KIND_MIRROR) | ((kind == KIND_CONDUCTOR) & ~rough))
    if metal.size:  # ideal: the mirror direction, kr or the (coated) conductor's reflectance
        m = material[metal]
        direction[metal] = mirrored[metal]
        fresnel = conductor_reflectance(tables, m, np.abs(cos_o[metal]), position[metal])
        weight[metal] = np.where((kind[metal] == KIND_MIRROR)[:, None], tables.mirror[m], fresnel)
    rough = np.flatnonzero(rough)
    if rough.size:  # a visible normal drawn from the view, F at it per channel (G₂/G₁ each)
        m = material[rough]
        wi, g, cos_om, p = bsdf.sample_rough(
            normal[rough], wo[rough], tables.roughness[m], u[rough, 1], u[rough, 2]
        )
        direction[rough] = wi
        weight[rough] = conductor_reflectance(tables, m, cos_om, position[rough]) * g[:, None]
        pdf[rough] = p
    free = np.flatnonzero(kind == KIND_THIN_FILM)
    if free.size:  # a film alone in air: reflects R, or passes straight on with 1 − R
        m = material[free]
        cos_i = np.abs(cos_o[free])
        d = film_thickness(tables, m, position[free])
        r = film_reflectance(tables, m, cos_i, d, 1.0, 0.0, 1.0)
        p_reflect = film_choice(choices, m, cos_i, d, 1.0, 1.0)
        take_reflect = u[free, 0] < p_reflect
        weight[free] = np.where(
            take_reflect[:, None], r / p_reflect[:, None], (1.0 - r) / (1.0 - p_reflect)[:, None]
        )
        direction[free] = np.where(take_reflect[:, None], mirrored[free], -wo[free])
        start[free] = np.where(take_reflect[:, None], above[free], below[free])
        passed[free] = ~take_reflect
    rough = rough_dielectrics(tables, choices, kind, material)
    glass = np.flatnonzero((kind == KIND_DIELECTRIC) & ~rough)
    rough = np.flatnonzero(rough)
    if rough.size:
        _scatter_rough_glass(tables, choices, rough, material, obj, normal, wo, medium, u,
                             direction, weight, pdf, start, above, below)  # fmt: skip
    if glass.size:
        m = material[glass]
        leaving = medium[glass] == obj[glass]
        cos_i = np.abs(cos_o[glass])
        n_one = choices.eta[m]
        eta_one = np.where(leaving, n_one, 1.0 / n_one)
        p_reflect = fresnel_dielectric(cos_i, eta_one)
        n_glass = tables.n[m]
        eta = np.where(leaving[:, None], n_glass, 1.0 / n_glass)
        r = fresnel_dielectric(cos_i[:, None], eta)
        coated = np.flatnonzero(np.isfinite(tables.film_thickness[m]))
        if coated.size:  # the film on the glass's outer face, met from either side
            mc, out = m[coated], leaving[coated]
            n_c, n_b = tables.n[mc], choices.n_bands[mc]
            d = film_thickness(tables, mc, position[glass[coated]])
            r[coated] = film_reflectance(
                tables, mc, cos_i[coated], d, np.where(out[:, None], 1.0, n_c), 0.0,
                np.where(out[:, None], n_c, 1.0),
            )  # fmt: skip
            p_reflect[coated] = film_choice(
                choices, mc, cos_i[coated], d, np.where(out[:, None], 1.0, n_b),
                np.where(out[:, None], n_b, 1.0),
            )  # fmt: skip
        t_dir, _ = refract(-wo[glass], normal[glass], eta_one)
        take_reflect = u[glass, 0] < p_reflect
        with np.errstate(divide="ignore", invalid="ignore"):
            w_r = r / p_reflect[:, None]
            w_t = (1.0 - r) / (1.0 - p_reflect)[:, None]
        w_t = np.nan_to_num(w_t)
        hero = np.flatnonzero(choices.dispersive[m])
        if hero.size:  # dispersive glass: one hero band's direction (see _hero_band)
            rows = glass[hero]
            h_reflect, h_dir, h_weight = _hero_band(
                choices, tables, m[hero], leaving[hero], cos_i[hero], -wo[rows], normal[rows],
                u[rows, 3], r[hero], p_reflect[hero],
            )  # fmt: skip
            p_reflect[hero], t_dir[hero], w_t[hero] = h_reflect, h_dir, h_weight
            take_reflect = u[glass, 0] < p_reflect
            with np.errstate(divide="ignore", invalid="ignore"):
                w_r = r / p_reflect[:, None]
        weight[glass] = np.nan_to_num(np.where(take_reflect[:, None], w_r, w_t))
        direction[glass] = np.where(take_reflect[:, None], mirrored[glass], t_dir)
        start[glass] = np.where(take_reflect[:, None], above[glass], below[glass])
        medium[glass] = np.where(take_reflect, medium[glass], np.where(leaving, -1, obj[glass]))
    return direction, weight, remap, pdf, medium, start, passed


def _scatter_rough_glass(tables, choices, rows, material, obj, normal, wo, medium, u,
                         direction, weight, pdf, start, above, below) -> None:  # fmt: skip
    """:func:`_scatter` at rough dielectrics (GGX, Walter et al. 2007), its arrays written
    in place at ``rows``: a visible normal m drawn from the view
    (:func:`spectral.renderer.bsdf.sample_rough_glass`); reflection about m with the
    probability P of the Fresnel reflectance at ωo·m of the glass's mean index (a
    dispersive glass's hero band's, :func:`_hero_band` at m, as ideal glass at its
    normal), else refraction through m (:func:`spectral.optics.refract`, that index);
    each channel's weight its own R/P or (1 − R)/(1 − P) (the hero's agreement too) times
    G₂/G₁(ωo) (:func:`spectral.renderer.bsdf.rough_glass_weight`). A reflection's pdf is
    :func:`glass_choice` times the reflection lobe's, weighed against next-event
    estimation; a refraction's out of clear glass 1 − :func:`glass_choice` times the
    refraction's (:func:`_next_event_rough` samples the lights through it there); into
    glass or at dispersive glass inf (no light is sampled through it: emitters it finds
    count fully)."""
    m = material[rows]
    leaving = medium[rows] == obj[rows]
    alpha = tables.roughness[m]
    n_one = choices.eta[m]
    eta_one = np.where(leaving, n_one, 1.0 / n_one)
    micro, cos_om = bsdf.sample_rough_glass(normal[rows], wo[rows], alpha, u[rows, 1], u[rows, 2])
    r = glass_reflectance(tables, m, leaving, cos_om)
    p_reflect = fresnel_dielectric(cos_om, eta_one)
    p_mis = p_reflect.copy()
    t_dir, _ = refract(-wo[rows], micro, eta_one)
    with np.errstate(divide="ignore", invalid="ignore"):
        w_t = np.nan_to_num((1.0 - r) / (1.0 - p_reflect)[:, None])
    hero = np.flatnonzero(choices.dispersive[m])
    if hero.size:  # dispersive glass: one hero band's direction through m (see _hero_band)
        h = rows[hero]
        p_reflect[hero], t_dir[hero], w_t[hero] = _hero_band(
            choices, tables, m[hero], leaving[hero], cos_om[hero], -wo[h], micro[hero],
            u[h, 3], r[hero], p_reflect[hero],
        )  # fmt: skip
        count_b = choices.n_bands.shape[1]
        band = np.minimum((u[h, 3] * count_b).astype(np.intp), count_b - 1)
        n_h = choices.n_bands[m[hero], band]
        eta_one[hero] = np.where(leaving[hero], n_h, 1.0 / n_h)
    take_reflect = u[rows, 0] < p_reflect
    wi = np.where(take_reflect[:, None], reflect(-wo[rows], micro), t_dir)
    g, p = bsdf.rough_glass_weight(normal[rows], wo[rows], wi, alpha, eta_one, take_reflect)
    with np.errstate(divide="ignore", invalid="ignore"):
        w_r = r / p_reflect[:, None]
    weight[rows] = np.nan_to_num(np.where(take_reflect[:, None], w_r, w_t)) * g[:, None]
    direction[rows] = wi
    # a refraction out of clear glass is weighed against next-event estimation through the
    # transmission lobe (_next_event_rough); elsewhere no light is sampled through it
    through = leaving & ~choices.dispersive[m]
    pdf[rows] = np.where(take_reflect, p_mis * p, np.where(through, (1.0 - p_mis) * p, np.inf))
    start[rows] = np.where(take_reflect[:, None], above[rows], below[rows])
    medium[rows] = np.where(take_reflect, medium[rows], np.where(leaving, -1, obj[rows]))


def _hero_band(choices, tables, m, leaving, cos_i, d, normal, u, r, p_clear):
    """At dispersive glass: a hero band h chosen uniformly among the Nλ spectral bands
    (``u``) sets the reflection probability R_h (a coated glass's is its film's,
    ``p_clear``, which :func:`film_choice` made; bare glass's entries are ignored) and the
    refracted direction; a channel
    refracts along it only where its band's direction lies within the tolerance of the
    hero's, weighted (1 − R)/(1 − R_h) · Nλ / (the number of bands whose direction agrees
    with the channel's band's): so each channel's expected light is its own, to within the
    tolerance, and bands far apart in direction take turns (colour noise, unlike whitted's
    split, but one ray per path). Returns (R_h, direction, refracted weight (G, C))."""
    count_b = choices.n_bands.shape[1]
    step = max(1, HERO_VALUES // count_b**2)
    if len(m) > step:  # the band pairs' table (G, Nλ, Nλ), a few rays at a time
        parts = [
            _hero_band(choices, tables, *(a[i : i + step] for a in (m, leaving, cos_i, d,
                       normal, u, r, p_clear)))
            for i in range(0, len(m), step)
        ]  # fmt: skip
        return tuple(np.concatenate(p) for p in zip(*parts, strict=True))
    n_b = choices.n_bands[m]  # (G, Nλ)
    eta_b = np.where(leaving[:, None], n_b, 1.0 / n_b)
    sin_i = np.sqrt(np.maximum(0.0, 1.0 - cos_i * cos_i))
    x = eta_b * sin_i[:, None]
    tir = x > 1.0
    angle = np.arcsin(np.minimum(x, 1.0))  # refracted angles lie in one plane: one number
    hero = np.minimum((u * count_b).astype(np.intp), count_b - 1)
    g = np.arange(len(m))
    eta_h = eta_b[g, hero]
    p_reflect = fresnel_dielectric(cos_i, eta_h)
    coated = np.isfinite(choices.film_thickness[m])
    p_reflect = np.where(coated, p_clear, p_reflect)
    t_dir, _ = refract(d, normal, eta_h)
    tol = choices.tolerance + 1e-12  # a tolerance of 0 still agrees with the band itself
    near = np.abs(angle[:, :, None] - angle[:, None, :]) <= tol  # (G, Nλ, Nλ)
    near &= ~tir[:, :, None] & ~tir[:, None, :]
    agreeing = near.sum(axis=2)  # heroes whose direction each band's agrees with
    band = tables.band[m]  # (G, C) band of each channel
    agree = near[g[:, None], band, hero[:, None]]
    with np.errstate(divide="ignore", invalid="ignore"):
        weight = (1.0 - r) / (1.0 - p_reflect)[:, None] * count_b / agreeing[g[:, None], band]
    return p_reflect, t_dir, np.where(agree, np.nan_to_num(weight), 0.0)


def path_tables(scene: Scene, group: str, projection: Projection) -> ChannelTables:
    """A column group's :class:`~spectral.renderer.tables.ChannelTables` as paths use
    them: the Phong products without the ambient term (the ambient lights are the
    environment, found by rays that leave the scene) and, for camera rays that miss, the
    background, else the environment."""
    tables = channel_tables(scene, group, projection)
    phong = tables.phong
    lights = PhongProducts(np.zeros_like(phong.ambient), phong.diffuse, phong.specular)
    seen = tables.seen_background(tables.environment)
    return replace(tables, phong=lights, background=seen)


# --- rendering ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class PathSetup:
    """Everything a path render's samples are traced with, made once per render (and sent
    once to a cluster's workers): the prepared ``scene``, its ``projection``, ``eps``, the
    joined ``tables`` of the models, the shared ``choices``, the ``columns`` of each model
    (and of the spectra) on the channel axis, and the ``seed``."""

    scene: Scene
    projection: Projection
    eps: float
    tables: ChannelTables
    choices: Choices
    columns: dict[str, slice]
    seed: int
    sensor: film.SensorExit | None = None
    """The camera's exit when the scene has a ``[sensor]`` (it develops the spectral
    columns into photo-electrons and photons)."""
    sampler: str = DEFAULT_SAMPLER
    """The random numbers' sampler (``[settings] sampler``, :mod:`spectral.renderer.sampler`)."""
    backend: str = "compiled"
    """The backend the samples are traced on ("compiled": the path kernel on the compiled
    ray engine's BVH; "numpy": :func:`trace_paths` on the numpy engine), decided once per
    render (:func:`spectral.backend.decide_backend`)."""
    rr_depth: int = DEFAULT_ROULETTE_DEPTH
    """The hit from which Russian roulette plays (``[settings] roulette_depth``)."""


def path_setup(
    scene: Scene, models: tuple[Model, ...], space: str | None, keep_spectra: bool,
    camera: Camera, backend: str | None = None,
) -> PathSetup:  # fmt: skip
    """The :class:`PathSetup` of rendering ``scene`` (prepared here) through ``camera`` on
    ``backend`` (None: decided here, as a render decides it:
    :func:`spectral.renderer.render.render_backend`)."""
    scene = prepare(scene)
    vertex_dimensions(len(area_lights(scene)), f"{scene.source}: [[objects]]")  # they fit
    projection = scene.projection(space)
    eps = scene_epsilon(scene, camera)
    sensor = film.sensor_exit(scene, camera)
    parts, columns, at = [], {}, 0
    if "spectral" in models or keep_spectra or sensor is not None:
        parts.append(path_tables(scene, "spectral", projection))
        columns["spectral"] = slice(at, at + scene.grid.count)
        at += scene.grid.count
    for model in (*RGB_MODELS, "prefiltered"):
        if model in models:
            parts.append(path_tables(scene, model, projection))
            columns[model] = slice(at, at + 3)
            at += 3
    if backend is None:
        from .render import render_backend  # the registry's rule, over the path kernels

        width, height = camera.resolution
        backend = render_backend("path", width * height * camera.samples, scene)
    setup = PathSetup(
        scene, projection, eps, join_tables(parts), path_choices(scene), columns, camera.seed,
        sensor, scene.settings.sampler, backend, scene.settings.roulette_depth,
    )  # fmt: skip
    choose_engine(scene, backend)  # before any ray is cast (progressive's ids)
    return setup


def trace_samples(
    setup: PathSetup,
    o: NDArray[np.float64],
    d: NDArray[np.float64],
    sample: NDArray[np.intp],
    per_pixel: int = 1,
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """(object id each camera ray hits first (−1: none), radiance (n, C) of its path in
    W·sr⁻¹·m⁻²·nm⁻¹ per channel of ``setup.columns``) of the camera rays ``o``, ``d``
    (n, 3) whose sample ids (random-number counters) are ``sample`` (n,); in batches of
    :data:`BATCH_SAMPLES`. With ``per_pixel`` > 1 the rays are pixels' runs of that many
    samples and the radiance is each run's sum, (n / per_pixel, C) (the compiled kernel
    adds a pixel's paths into its row: no row per sample is written). The compiled kernel
    traces them on the compiled backend, the numpy integrator (:func:`trace_paths`: the
    same paths and image to rounding) on the numpy one."""
    if setup.backend == "compiled":
        from .path_compiled import trace_samples_compiled

        return trace_samples_compiled(setup, o, d, sample, per_pixel)
    ids, radiance = trace_samples_numpy(setup, o, d, sample)
    return ids, _run_sums(radiance, per_pixel) if per_pixel > 1 else radiance


def _run_sums(values: NDArray[np.float64], per_pixel: int) -> NDArray[np.float64]:
    """The sums of each run of ``per_pixel`` rows of ``values`` (n, …): (n / per_pixel, …)."""
    return values.reshape(-1, per_pixel, *values.shape[1:]).sum(axis=1)


def trace_pixel_sums(
    setup: PathSetup,
    o: NDArray[np.float64],
    d: NDArray[np.float64],
    sample: NDArray[np.intp],
    per_pixel: int,
    y_weights: NDArray[np.float64],
) -> tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float64]]:
    """:func:`trace_samples` of pixels' runs of ``per_pixel`` samples, with each pixel's
    sums of its paths' Y and Y² (n / per_pixel, 2), Y = L·``y_weights`` (C,) (a
    progressive pass's noise estimate: the colours need only the pixels' sums)."""
    if setup.backend == "compiled":
        from .path_compiled import trace_pixel_sums_compiled

        return trace_pixel_sums_compiled(setup, o, d, sample, per_pixel, y_weights)
    ids, radiance = trace_samples_numpy(setup, o, d, sample)
    y = radiance @ y_weights
    y_sums = np.column_stack([_run_sums(y, per_pixel), _run_sums(y * y, per_pixel)])
    return ids, _run_sums(radiance, per_pixel), y_sums


def trace_samples_numpy(
    setup: PathSetup, o: NDArray[np.float64], d: NDArray[np.float64], sample: NDArray[np.intp]
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """:func:`trace_samples` by the numpy integrator (:func:`trace_paths`, the reference)."""
    ids = np.empty(len(o), dtype=np.intp)
    radiance = np.empty((len(o), setup.tables.background.shape[-1]))
    for i in range(0, len(o), BATCH_SAMPLES):
        part = slice(i, i + BATCH_SAMPLES)
        hits = trace(setup.scene, o[part], d[part], setup.eps)
        refuse_camera_in_glass(setup.scene, hits)
        ids[part] = hits.object
        radiance[part] = trace_paths(
            setup.scene, o[part], d[part], sample[part], setup.tables, setup.choices,
            setup.seed, setup.eps, hits, setup.sampler, setup.rr_depth,
        )  # fmt: skip
    return ids, radiance


TILE_RADIANCE_BYTES = 8 << 20
"""A batch's radiance rows at most, bytes (8 MiB: 16384 rows of the 61 bands of a 5 nm
grid). A progressive pass and the numpy backend hold a row per camera sample; a compiled
one-shot render sums each pixel's samples in one row (:attr:`PathTransport.tile_rays`)."""
SUMMED_TILE_RAYS = 1 << 15
"""Camera rays per batch at most of a compiled one-shot render (its rows are pixels): fewer
batches, less of each one's Python and numpy work. The Cornell box at 128 spp rendered in
0.88 · 0.92 × the time with batches of 32768 · 65536 rays as with 16384 (best of 4
alternating renders in one process, 2026-12-25 15:44 UTC); 65536 added 10 MiB to a
compiling render's peak (bench_memory.py), 2 × Mitsuba's."""


@dataclass(frozen=True, eq=False)
class PathTransport:
    """The path integrator's transport: the camera samples' paths traced by
    :func:`trace_samples` (every model's channels on the same paths), each model's columns
    developed to its colour, the spectral columns through the sensor's exit for the
    camera's channel, and kept as the spectra when asked. Progressive passes
    (:mod:`spectral.renderer.progressive`) use the same transport."""

    setup: PathSetup
    models: tuple[Model, ...]
    keep_spectra: bool
    per_pixel: int = 1
    """Camera samples per pixel the transport sums itself (1: it hands on every sample).
    Every column is linear in the radiance, so the sums are taken of the radiance, before
    the projections (a 64-spp tile projects 64 times fewer rows; the compiled kernel adds
    each pixel's paths into its row), and handed on as sums (``Samples.summed``)."""
    y_weights: NDArray[np.float64] | None = None
    """Weights (C,) of the radiance columns whose sum is the noise model's Y: where given,
    each pixel's Σ Y and Σ Y² over its samples come too (``Samples.luminance``; a
    progressive pass's noise estimate)."""

    @property
    def threads(self) -> int:
        """Batches at once: two on the compiled backend, each batch's kernel on the cores
        the other leaves it (:func:`spectral.backend.kernel_threads`: on two cores, its
        own thread), so that one batch's numpy work (projection, the film's sums) runs
        while the other's paths are traced, not with the cores idle (bench_path.py); one
        on numpy."""
        return 2 if self.setup.backend == "compiled" else 1

    @property
    def tile_rays(self) -> int:
        """Camera rays per batch at most: as many as keep a batch's radiance rows (every
        channel, float64) within :data:`TILE_RADIANCE_BYTES`, a power of two, at most
        :data:`~spectral.renderer.film.TILE_PIXELS` (a batch's temporaries are its
        radiance and copies of it, and :attr:`threads` batches are in flight: this bounds
        the peak). A compiled one-shot render's kernel sums each pixel's samples into one
        row, so its rows are pixels, not rays: its batches are up to ``per_pixel`` times
        longer, at most :data:`SUMMED_TILE_RAYS`."""
        channels = self.setup.tables.background.shape[-1]
        rows = max(1, TILE_RADIANCE_BYTES // (8 * channels))
        if self.setup.backend == "compiled" and self.y_weights is None:
            rows = min(rows * self.per_pixel, SUMMED_TILE_RAYS)
        return min(film.TILE_PIXELS, 1 << (rows.bit_length() - 1))

    def __call__(
        self, o: NDArray[np.float64], d: NDArray[np.float64], sample: NDArray[np.int64]
    ) -> film.Samples:
        setup = self.setup
        luminance = None
        if self.y_weights is not None:
            ids, radiance, luminance = trace_pixel_sums(
                setup, o, d, sample, self.per_pixel, self.y_weights
            )
        else:
            ids, radiance = trace_samples(setup, o, d, sample, self.per_pixel)
        summed = self.per_pixel > 1 or luminance is not None
        columns = setup.columns
        colours = {}
        for model in self.models:
            values = radiance[:, columns[model]]
            colours[model] = values if model != "spectral" else setup.projection(values)
        spectra = radiance[:, columns["spectral"]] if self.keep_spectra else None
        if setup.sensor is not None:  # the spectral model's paths through the camera
            colours[film.CAMERA] = setup.sensor(radiance[:, columns["spectral"]])
        return film.Samples(ids, colours, spectra, summed, luminance)


def transport(request: RenderRequest) -> PathTransport:
    """The path integrator's :class:`~spectral.renderer.render.Transport` for ``request``:
    ``camera.samples`` paths per pixel with random numbers of ``scene.settings.sampler``
    keyed by ``camera.seed`` and the samples' ids (pixel << SAMPLE_BITS | index: a
    progressive render's ids, so both kinds of render draw the same numbers for the same
    sample). Both models' channels ride the same paths."""
    setup = path_setup(
        request.scene, request.models, request.space, request.keep_spectra, request.camera,
        request.backend,
    )  # fmt: skip
    return PathTransport(setup, request.models, request.keep_spectra, request.camera.samples)
