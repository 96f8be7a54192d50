"""The per-channel tables every integrator and kernel reads: one type, one function.

A render's colour is a product of tables over a trailing channel axis (Nλ bands for the
spectral model, 3 primaries for the RGB models), so every material, light and emission
quantity an integrator needs is one field of :class:`ChannelTables`, made for a column
group by :func:`channel_tables`:

- ``"spectral"``: per band, Nλ channels (the spectral model's reference, whitted's and the
  path integrator's bands, kept spectra);
- ``"projected"``: the spectral model's exact fast path, the per-(material, light) products
  projected once through the film's exit (the observer's projection, or a sensor's exit:
  the camera's channel), 3 or 4 channels; only the Phong products and the background mean
  anything there (the first hit of a path that ends at it);
- ``"rgb"``: the RGB model, lights and surfaces projected first (:mod:`spectral.rgbmodel`);
- ``"rgb-d65"`` and ``"rgb-reduced"``: the RGB model with a fluorescent surface's full
  appearance under D65 as its diffuse colour, or with its reduced 3 × 3 reradiation
  matrix (:mod:`spectral.rgbmodel.fluorescence`); elsewhere the ``"rgb"`` group's numbers;
- ``"prefiltered"``: the RGB model with each reflectance's colour taken under the scene's
  light (:func:`spectral.rgbmodel.inputs.prefiltered_material_rgb`).

A fluorescent material (:attr:`spectral.scene.materials.Material.fluorescence`) has its
reradiation matrix D[out, in] in each group's ``reradiation``, found through its index in
``fluorescent``: in the spectral group the matrix itself (Nλ × Nλ), so that its Phong
products are D @ E_i (diffuse, per light) and D @ La (ambient) — one spectrum per
(material, light) pair still, projected once by the fast path — and in the RGB groups a
3 × 3 matrix: the ``"rgb"`` group's the diagonal's colour on a diagonal (the reflectance a
non-bispectral measurement gives: an RGB triple cannot move light from one wavelength to
another), the ``"rgb-d65"`` group's the D65 appearance on a diagonal, the
``"rgb-reduced"`` group's the reduced matrix R, whose Phong products are R @ E_i and whose
frames in the path integrator apply R, exactly where the spectral group applies D.

A new material quantity is one field here and one line in :func:`channel_tables`; the
compiled path kernel takes its tables from these fields by name
(:mod:`spectral.renderer.path_compiled`).
"""

from __future__ import annotations

from collections import namedtuple
from dataclasses import dataclass, fields
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from ..colorimetry.projection import Projection
from ..errors import SpectralError
from ..rgbmodel.fluorescence import RGB_MODELS
from ..rgbmodel.inputs import given_rgb_applies, light_rgb, material_rgb, prepare
from ..scene.lights import Light
from ..scene.loader import Scene
from ..scene.materials import film_thickness_at
from . import film

Group = Literal["spectral", "projected", "rgb", "rgb-d65", "rgb-reduced", "prefiltered"]
GROUPS = ("spectral", "projected", "rgb", "rgb-d65", "rgb-reduced", "prefiltered")


@dataclass(frozen=True, eq=False)
class PhongProducts:
    """The Phong sum's products of light and coefficient, channel axis last: ``ambient``
    (M, C) is Σ ka·La per material; ``diffuse`` and ``specular`` (M, L, C) are E_i·kd and
    E_i·ks per material and direct light (in the lights' unit). C is 3 (RGB) or Nλ
    (spectral). Not a table type of its own: the ``phong`` field of
    :class:`ChannelTables`, which the Phong shading (vertex shading, the direct tiles)
    takes alone."""

    ambient: NDArray[np.float64]
    diffuse: NDArray[np.float64]
    specular: NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ChannelTables:
    """Every per-channel quantity of a column group (channel axis last, C channels; M
    materials, L point and directional lights):

    - ``phong``: the Phong sum's products (:class:`PhongProducts`, in the lights' unit);
    - per material (M, C): ``diffuse`` kd, ``specular`` ks, ``mirror`` kr (unitless; 0
      without a mirror term), ``n`` and ``k`` the complex index (1 and 0 where there is
      none), ``transmittance`` the internal transmittance through one scene unit
      (unitless), ``emission`` radiance (W·sr⁻¹·m⁻²·nm⁻¹; 0 for non-emitters), ``band`` the
      spectral band whose refracted direction each channel follows at dispersive glass (its
      own; for an RGB model's one index, the band of the nearest spectral n);
    - (C,): ``environment`` the ambient lights' radiance (what rays that leave the scene
      see in the path integrator), ``background`` the scene's background (None: it has
      none);
    - per material (M,): ``dispersive`` whether a dielectric's n differs between channels,
      ``monotonic`` whether its n is monotonic over them, ``fluorescent`` the index of its
      matrix in ``reradiation`` (−1: not fluorescent; the same in every group);
    - ``reradiation`` (F, C, C): each fluorescent material's D[out, in] over the group's
      channels (dimensionless, energy form: out = D @ in): the spectral group's matrix on
      the grid, the RGB groups' 3 × 3 stand-in (the reduced matrix, or a diagonal colour
      on a diagonal). ``phong`` already holds
      its products with the direct and ambient lights.

    The ``"projected"`` group holds only ``phong`` and ``background`` (the rest is the
    neutral value: no mirror, index 1, clear, no emission, zero matrices)."""

    phong: PhongProducts
    diffuse: NDArray[np.float64]
    specular: NDArray[np.float64]
    mirror: NDArray[np.float64]
    n: NDArray[np.float64]
    k: NDArray[np.float64]
    transmittance: NDArray[np.float64]
    emission: NDArray[np.float64]
    environment: NDArray[np.float64]
    background: NDArray[np.float64] | None
    band: NDArray[np.intp]
    dispersive: NDArray[np.bool_]
    monotonic: NDArray[np.bool_]
    fluorescent: NDArray[np.intp]
    reradiation: NDArray[np.float64]
    wavelength: NDArray[np.float64]
    """(C,) nm: the wavelength each channel's thin films are evaluated at (the band's own;
    an RGB channel's where its colour-matching function peaks)."""
    film_thickness: NDArray[np.float64]
    """(M,) nm: each material's thin film's thickness (NaN: it has none), at its
    gradient's origin where it varies (:func:`film_thickness`)."""
    film_n: NDArray[np.float64]
    """(M, C): each material's film index per channel (1 where there is none)."""
    roughness: NDArray[np.float64]
    """(M,): each material's GGX roughness α (unitless; 0: smooth, and every kind but a
    rough conductor or dielectric), the same in every group (a number of the surface's
    geometry)."""
    light: NDArray[np.float64]
    """(L, C): each point, spot and directional light's amount per channel, in the lights'
    unit (the spectral group's spectrum, the RGB groups' colour): the E_i of ``phong``'s
    products, alone, for the BRDFs that are not a coefficient times a factor (a rough
    conductor's, whose Fresnel reflectance depends on the channel and the angle)."""
    film_change: NDArray[np.float64]
    """(M,) nm: each film's thickness change from its gradient's origin to its end (0: a
    constant film, or none), the same in every group."""
    film_origin: NDArray[np.float64]
    """(M, 3) world units: each film gradient's origin (zeros: constant, or none)."""
    film_axis: NDArray[np.float64]
    """(M, 3) per world unit: each film gradient's segment over its squared length (zeros:
    constant, or none); see :meth:`spectral.scene.materials.ThinFilm.thickness_row`."""

    @property
    def channels(self) -> int:
        """C, the length of the channel axis."""
        return self.phong.ambient.shape[-1]

    def seen_background(self, otherwise: NDArray[np.float64] | None = None) -> NDArray:
        """What a camera ray that hits nothing sees (C,): the background, else
        ``otherwise`` (default black)."""
        if self.background is not None:
            return self.background
        return np.zeros(self.channels) if otherwise is None else otherwise


def direct_lights(scene: Scene) -> list[Light]:
    """The scene's point, spot and directional lights (the ones with a direction)."""
    return [light for light in scene.lights if light.kind != "ambient"]


DirectLights = namedtuple("DirectLights", "kind vector attenuation axis cone")
"""The compiled kernels' table of :func:`direct_lights` (the direct tiles' and the path
kernel's), by field: ``kind`` (:data:`spectral.scene.lights.LIGHT_CODES`), ``vector`` (L, 3)
(the unit direction towards a directional light, else the position, world units),
``attenuation`` (L, 3) (a, b, c), a spot's unit ``axis`` (L, 3) into the scene and ``cone``
(L, 2) (the cosines of its cone and of its fall-off's start; zeros for the other kinds).
Read per light by :func:`spectral.scene.lights_kernel.record_geometry`."""

DIRECT_LIGHTS = {
    "kind": "i8 1", "vector": "f8 2", "attenuation": "f8 2", "axis": "f8 2", "cone": "f8 2",
}  # fmt: skip
""":class:`DirectLights`' fields: dtype and dimensions (``backend.kernel_record``)."""


def direct_light_record(scene: Scene) -> DirectLights:
    """The :class:`DirectLights` of ``scene``'s :func:`direct_lights`, built by field name
    and checked against :data:`DIRECT_LIGHTS`."""
    from ..backend import kernel_record
    from ..scene.lights import LIGHT_CODES

    lights = direct_lights(scene)
    kind = np.array([LIGHT_CODES[li.kind] for li in lights], dtype=np.int64)
    vector = [li.direction if li.kind == "directional" else li.position for li in lights]
    spots = [li if li.kind == "spot" else None for li in lights]

    def rows(values, width: int) -> NDArray[np.float64]:
        return np.ascontiguousarray(np.array(values, dtype=np.float64).reshape(-1, width))

    return kernel_record(
        DirectLights, DIRECT_LIGHTS, kind=kind, vector=rows(vector, 3),
        attenuation=rows([li.attenuation for li in lights], 3),
        axis=rows([np.zeros(3) if s is None else s.axis for s in spots], 3),
        cone=rows([(0.0, 0.0) if s is None else s.cone_cosines for s in spots], 2),
    )  # fmt: skip


def channel_tables(
    scene: Scene, group: Group, projection: Projection | film.SensorExit | None = None
) -> ChannelTables:
    """The :class:`ChannelTables` of ``scene`` (prepared here) for column ``group``;
    ``projection``: the output space's projection (the RGB groups' inputs are made through
    it), or for ``"projected"`` the exit the products leave through (the observer's
    projection, or a sensor's :class:`~spectral.renderer.film.SensorExit`)."""
    scene = prepare(scene)
    if group not in GROUPS:
        raise SpectralError(f"unknown column group {group!r}; expected one of {GROUPS}")
    if group == "projected":
        return _projected(scene, projection)
    lights = direct_lights(scene)
    m_count = len(scene.materials)
    if group == "spectral":
        c = scene.grid.count
        wl = scene.grid.wavelengths
        ones, zero = np.ones(c), np.zeros(c)
        rows = [(m.ambient.values, m.diffuse.values, m.specular.values) for m in scene.materials]
        e = np.array([li.spectrum.values for li in lights]).reshape(len(lights), c)
        ambient_lights = [li.spectrum.values for li in scene.lights if li.kind == "ambient"]
        optics = []
        for m in scene.materials:
            kr = zero if m.mirror is None else m.mirror.values
            n, k = m.ior.nk(wl) if m.ior is not None else (ones, zero)
            tr = ones if m.transmittance is None else m.transmittance.values
            optics.append((kr, n, k, tr))
        emission = [zero if m.emission is None else m.emission.values for m in scene.materials]
        background = None if scene.background is None else scene.background.values
    else:
        from ..rgbmodel.inputs import emission_rgb, prefiltered_material_rgb
        from ..rgbmodel.specular import rgb_index, rgb_mirror, rgb_transmittance

        c = 3
        given = given_rgb_applies(scene, projection)
        if group == "prefiltered":
            light = scene.light_spectrum()
            rows = [prefiltered_material_rgb(m, projection, light) for m in scene.materials]
        else:
            rows = [material_rgb(m, projection, given) for m in scene.materials]
        e = np.array([light_rgb(li, projection, given) for li in lights]).reshape(-1, 3)
        ambient_lights = [
            light_rgb(li, projection, given) for li in scene.lights if li.kind == "ambient"
        ]
        optics = []
        for m in scene.materials:
            n, k = rgb_index(m, projection)
            kr, tr = rgb_mirror(m, projection, given), rgb_transmittance(m, projection, given)
            optics.append((kr, n, k, tr))
        emission = [emission_rgb(m, projection) for m in scene.materials]
        background = _rgb_background(scene, projection)
    ambient_light = sum(ambient_lights, np.zeros(c))
    ka, kd, ks = (np.array([row[i] for row in rows]).reshape(m_count, c) for i in range(3))
    if group == "rgb-d65":
        _d65_appearance(scene, projection, ka, kd)
    fluorescent, reradiation = _reradiation(scene, group, kd, projection)
    # An explicit shape: with no direct lights (ambient only) the tables are (M, 0, C).
    shape = (m_count, len(lights), c)
    phong = PhongProducts(
        np.array([a * ambient_light for a in ka]).reshape(m_count, c),
        np.array([[d * li for li in e] for d in kd]).reshape(shape),
        np.array([[s * li for li in e] for s in ks]).reshape(shape),
    )
    if group in ("spectral", "rgb-reduced"):  # a fluorescent body: its matrix on each light
        for m, f in enumerate(fluorescent):
            if f < 0:
                continue
            d = reradiation[f]
            phong.diffuse[m] = e @ d.T
            if scene.materials[m].ambient_default:  # ka is the body (+ ks): its matrix
                diagonal = np.diagonal(d) if group == "spectral" else kd[m]
                phong.ambient[m] += (d - np.diag(diagonal)) @ ambient_light
    mirror, n, k, tr = (
        np.array([row[i] for row in optics], dtype=np.float64).reshape(m_count, c) for i in range(4)
    )
    if group == "spectral":
        band = np.broadcast_to(np.arange(c), (m_count, c)).copy()
    else:  # the RGB index's channel follows the band of the nearest spectral n
        spectral_n = np.array(
            [m.ior.nk(scene.grid.wavelengths)[0] if m.ior is not None else
             np.ones(scene.grid.count) for m in scene.materials]
        ).reshape(m_count, scene.grid.count)  # fmt: skip
        band = np.argmin(np.abs(spectral_n[:, None, :] - n[:, :, None]), axis=2)
    kinds = [m.kind for m in scene.materials]
    dispersive = np.array(
        [kind == "dielectric" and np.ptp(n[i]) > 0 for i, kind in enumerate(kinds)], dtype=bool
    )
    step = np.diff(n, axis=1)
    # With n monotonic in λ, the extreme bands' directions bound every band's (a split's
    # shortcut); a glass whose n turns inside the grid has its bands compared one by one.
    monotonic = np.all(step >= 0, axis=1) | np.all(step <= 0, axis=1)
    if group == "spectral":
        wavelength = scene.grid.wavelengths
    else:  # an RGB channel evaluates wavelength-dependent optics at its CMF's peak
        from ..rgbmodel.specular import channel_wavelengths

        wavelength = channel_wavelengths(projection)
    film_thickness, film_n = _films(scene, wavelength)
    roughness = np.array([m.roughness for m in scene.materials], dtype=np.float64)
    return ChannelTables(
        phong, kd, ks, mirror, n, k, tr,
        np.array(emission, dtype=np.float64).reshape(m_count, c), ambient_light, background,
        band, dispersive, monotonic, fluorescent, reradiation, wavelength, film_thickness,
        film_n, roughness, np.array(e, dtype=np.float64).reshape(len(lights), c),
        *_film_gradients(scene),
    )  # fmt: skip


def _films(
    scene: Scene, wavelength: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Each material's thin film: thickness (M,) nm (NaN: none; at its gradient's origin
    where it varies) and index per channel (M, C) at ``wavelength`` (C,) nm (1: none)."""
    m, c = len(scene.materials), len(wavelength)
    thickness, n = np.full(m, np.nan), np.ones((m, c))
    for i, material in enumerate(scene.materials):
        if material.film is not None:
            thickness[i] = material.film.thickness_nm
            n[i] = material.film.ior.n(wavelength)
    return thickness, n


def _film_gradients(
    scene: Scene,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Each material's film gradient: thickness change (M,) nm, origin (M, 3) world units
    and axis (M, 3) per world unit (:meth:`~spectral.scene.materials.ThinFilm.thickness_row`;
    zeros for a constant film or none, whose thickness then stays ``film_thickness``)."""
    m = len(scene.materials)
    change, origin, axis = np.zeros(m), np.zeros((m, 3)), np.zeros((m, 3))
    for i, material in enumerate(scene.materials):
        if material.film is not None:
            _, change[i], origin[i], axis[i] = material.film.thickness_row()
    return change, origin, axis


def film_thickness(
    tables: ChannelTables, material: NDArray[np.intp], position: NDArray[np.float64]
) -> NDArray[np.float64]:
    """The thin-film thickness (R,) nm at hits of ``material`` (R,) at world ``position``
    (R, 3) (NaN where the material has no film), from the tables' rows
    (:func:`spectral.scene.materials.film_thickness_at`)."""
    m = material
    return film_thickness_at(
        tables.film_thickness[m], tables.film_change[m], tables.film_origin[m],
        tables.film_axis[m], position,
    )  # fmt: skip


def _d65_appearance(
    scene: Scene, projection: Projection, ka: NDArray[np.float64], kd: NDArray[np.float64]
) -> None:
    """The ``"rgb-d65"`` group's colours, in place: each fluorescent material's kd (M, 3)
    its D65 appearance (:func:`~spectral.rgbmodel.fluorescence.d65_appearance_rgb`), and
    a default ambient ka (the body, kd + ks) the same change."""
    from ..rgbmodel.fluorescence import d65_appearance_rgb
    from ..spectra.library import resolve

    d65 = None
    for m, material in enumerate(scene.materials):
        if material.fluorescence is None:
            continue
        if d65 is None:
            d65 = resolve("cie:D65", scene.grid, extrapolate=scene.settings.extrapolate).values
        seen = d65_appearance_rgb(material.fluorescence.matrix, projection, d65)
        if material.ambient_default:
            ka[m] += seen - kd[m]
        kd[m] = seen


def _reradiation(
    scene: Scene, group: Group, kd: NDArray[np.float64], projection: Projection | None
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Each material's index into the fluorescent materials' matrices (M,) (−1: none) and
    those matrices (F, C, C) for ``group``: the spectral group's D[out, in] on the grid,
    the ``"rgb-reduced"`` group's reduced matrix through ``projection``, another RGB
    group's diffuse colour ``kd`` (M, 3) on a diagonal."""
    from ..rgbmodel.fluorescence import reduced_matrix

    index = np.full(len(scene.materials), -1, dtype=np.intp)
    matrices = []
    for m, material in enumerate(scene.materials):
        if material.fluorescence is None:
            continue
        index[m] = len(matrices)
        if group == "spectral":
            matrices.append(material.fluorescence.matrix)
        elif group == "rgb-reduced":
            matrices.append(reduced_matrix(material.fluorescence.matrix, projection))
        else:
            matrices.append(np.diag(kd[m]))
    c = kd.shape[1]
    return index, np.array(matrices, dtype=np.float64).reshape(len(matrices), c, c)


def _projected(scene: Scene, exit: Projection | film.SensorExit | None) -> ChannelTables:
    """The spectral model's products projected once per entry through ``exit``."""
    if exit is None:
        raise SpectralError("the projected column group needs a projection or a sensor exit")
    full = channel_tables(scene, "spectral")
    phong = projected_tables(full.phong, exit)
    m, c = phong.ambient.shape
    background = None if scene.background is None else exit(scene.background)
    ones, zeros = np.ones((m, c)), np.zeros((m, c))
    f = int(np.count_nonzero(full.fluorescent >= 0))
    return ChannelTables(
        phong, zeros, zeros, zeros, ones, zeros, ones, zeros, np.zeros(c), background,
        np.zeros((m, c), dtype=np.intp), np.zeros(m, dtype=bool), np.ones(m, dtype=bool),
        full.fluorescent, np.zeros((f, c, c)), np.zeros(c), np.full(m, np.nan), ones,
        full.roughness, np.zeros((full.light.shape[0], c)), np.zeros(m), np.zeros((m, 3)),
        np.zeros((m, 3)),
    )  # fmt: skip


def _rgb_background(scene: Scene, projection: Projection) -> NDArray[np.float64] | None:
    """The RGB model's background (3,): the RGB the user gave where it applies, else the
    background spectrum's colour; None without a background."""
    if scene.background is None:  # RGB given without a spectrum: black, as the film saw it
        return None if scene.background_rgb is None else np.zeros(3)
    if scene.background_rgb is not None and given_rgb_applies(scene, projection):
        return scene.background_rgb
    return projection(scene.background)


def background_colours(scene: Scene, projection: Projection, models) -> dict[str, NDArray]:
    """Each model's colour (3,) of a camera sample that hits nothing, in ``projection``'s
    space: the spectral model's the background's projection, the RGB model's the RGB the
    user gave where it applies; black without a background."""
    out = {}
    for model in models:
        if model in RGB_MODELS:
            out[model] = _rgb_background(scene, projection)
        elif scene.background is not None:
            out[model] = projection(scene.background)
        if out.get(model) is None:
            out[model] = np.zeros(3)
    return out


def camera_background(scene: Scene, sensor: film.SensorExit) -> NDArray[np.float64]:
    """Photo-electrons and photons (4,) of a camera sample that hits nothing: the
    background through the sensor (the spectral background; none is black)."""
    return np.zeros(4) if scene.background is None else sensor(scene.background)


def join_tables(parts: list[ChannelTables]) -> ChannelTables:
    """Tables of several groups side by side on the channel axis (one batch, the same
    paths); the per-material flags are the first group's (the spectral model's)."""

    def cat(values):
        return np.concatenate(values, axis=-1)

    phong = PhongProducts(
        *(cat([getattr(p.phong, f) for p in parts]) for f in ("ambient", "diffuse", "specular"))
    )
    out = {"phong": phong, "dispersive": parts[0].dispersive, "monotonic": parts[0].monotonic}
    for f in FILM_FIELDS:
        out[f] = getattr(parts[0], f)
    out["roughness"] = parts[0].roughness
    out["fluorescent"] = parts[0].fluorescent
    out["reradiation"] = _block_diagonal([p.reradiation for p in parts])
    out["background"] = (
        None
        if all(p.background is None for p in parts)
        else cat([p.seen_background() for p in parts])
    )
    for f in CHANNEL_FIELDS:
        out[f] = cat([getattr(p, f) for p in parts])
    return ChannelTables(**out)


def take_channels(tables: ChannelTables, channels) -> ChannelTables:
    """The tables of some channels only (e.g. one band: the per-wavelength reference)."""
    phong = PhongProducts(
        *(getattr(tables.phong, f)[..., channels] for f in ("ambient", "diffuse", "specular"))
    )
    out = {f: getattr(tables, f)[..., channels] for f in CHANNEL_FIELDS}
    background = None if tables.background is None else tables.background[..., channels]
    return ChannelTables(
        phong=phong, background=background, dispersive=tables.dispersive,
        monotonic=tables.monotonic, fluorescent=tables.fluorescent,
        reradiation=tables.reradiation[:, channels, :][..., channels],
        roughness=tables.roughness, **{f: getattr(tables, f) for f in FILM_FIELDS}, **out,
    )  # fmt: skip


def _block_diagonal(blocks: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """(F, ΣC, ΣC): each group's matrices (F, C, C) on the diagonal of the joined channels
    (channels of different groups do not mix)."""
    f = blocks[0].shape[0]
    total = sum(b.shape[-1] for b in blocks)
    out = np.zeros((f, total, total))
    at = 0
    for b in blocks:
        c = b.shape[-1]
        out[:, at : at + c, at : at + c] = b
        at += c
    return out


FILM_FIELDS = ("film_thickness", "film_change", "film_origin", "film_axis")
"""A film's thickness and gradient per material: no channel axis, the same in every group."""

PER_MATERIAL_FIELDS = (
    "phong", "background", "dispersive", "monotonic", "fluorescent", "reradiation",
    "roughness", *FILM_FIELDS,
)  # fmt: skip
"""The fields joined and taken by hand: no channel axis last (or a matrix of channels)."""

CHANNEL_FIELDS = tuple(f.name for f in fields(ChannelTables) if f.name not in PER_MATERIAL_FIELDS)
"""The fields with a channel axis, joined and taken alike."""


# --- the Phong sum's tables of one model (the direct integrator, vertex shading) ----------


def spectral_tables(scene: Scene) -> PhongProducts:
    """
    Per-wavelength products E·k for every material and light, C = Nλ (unit of E).

    Parameters
    ----------
    scene : Scene
        Lights and materials (RGB the user gave is made into spectra here,
        :func:`spectral.rgbmodel.prepare`).

    Returns
    -------
    PhongProducts
        ``ambient`` (M, Nλ) Σ ka·La; ``diffuse`` and ``specular`` (M, L, Nλ) E_i·kd and
        E_i·ks per material and point or directional light.

    Examples
    --------
    >>> import spectral as sp
    >>> tables = sp.spectral_tables(sp.default_scene())
    >>> tables.ambient.shape, tables.diffuse.shape, tables.specular.shape
    ((1, 61), (1, 1, 61), (1, 1, 61))
    """
    return channel_tables(scene, "spectral").phong


def projected_tables(
    tables: PhongProducts, projection: Projection | film.SensorExit
) -> PhongProducts:
    """Spectral tables projected once per entry: the exact fast path's tables, C = 3 (with
    a sensor's exit: expected photo-electrons per unit of the geometric factors)."""
    return PhongProducts(
        projection(tables.ambient), projection(tables.diffuse), projection(tables.specular)
    )


def rgb_tables(scene: Scene, projection: Projection) -> PhongProducts:
    """
    The RGB model's tables: project lights and surfaces to RGB, then multiply.

    RGB the user gave is used as-is when ``projection`` is in the scene's own space (see
    :func:`given_rgb_applies`).

    Parameters
    ----------
    scene : Scene
        Lights and materials (RGB the user gave is made into spectra here,
        :func:`spectral.rgbmodel.prepare`).
    projection : Projection
        The projection to the output space, on the scene's grid.

    Returns
    -------
    PhongProducts
        ``ambient`` (M, 3), ``diffuse`` and ``specular`` (M, L, 3): the products E_i·kd and
        E_i·ks per material and point or directional light, in the lights' unit.

    Examples
    --------
    >>> import spectral as sp
    >>> scene = sp.default_scene()
    >>> tables = sp.rgb_tables(scene, scene.projection())
    >>> tables.ambient.shape, tables.diffuse.shape
    ((1, 3), (1, 1, 3))
    >>> tables.diffuse[0, 0].round(4).tolist()  # the red plastic under D65
    [0.4445, 0.0287, 0.042]
    """
    return channel_tables(scene, "rgb", projection).phong
