"""The photon budget of the fluorescent materials a render's camera sees: per material, over
its pixels, the photons incident, absorbed and reradiated and the energy lost to the
Stokes shift (:func:`photon_budget`, :class:`PhotonBudget`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..units import photon_energy_j
from .bispectral_image import centre_rays


@dataclass(frozen=True)
class PhotonBudget:
    """
    One fluorescent material's photon budget over the pixels where the camera sees it.

    Per pixel, the light incident at its centre ray's first hit is the spectral irradiance
    E(λ) of the direct lights (each light's irradiance × cos θ × fall-off × visibility) and,
    when the material's ambient coefficient is the default, of the ambient light (π·La in
    the physical flavour, La in the classic one: the light the body's D @ E is made of).
    Per band i (width Δλ, nm) that is the energy e_i = E(λi)·Δλ and the photons
    n_i = e_i·λi/(hc). Then, from the matrix D[out, in]:

    - ``incident_photons`` Σ n_i;
    - ``absorbed_photons`` Σ n_i·(1 − D[i, i]): the photons not returned at their own
      wavelength (reradiated or lost);
    - ``reradiated_photons`` Σ_i Σ_{o≠i} n_i·D[o, i]·λo/λi: the photons re-emitted at
      another wavelength (light a matrix resampled to a coarse grid keeps within one band
      stays on its diagonal and is not counted);
    - ``incident_energy``, ``absorbed_energy`` Σ e_i·(1 − D[i, i]) and
      ``reradiated_energy`` Σ_i Σ_{o≠i} e_i·D[o, i];
    - ``stokes_loss`` Σ_i Σ_{o≠i} e_i·D[o, i]·(λo/λi − 1): what the reradiated photons
      lost to the Stokes shift, hc/λi − hc/λo each.

    Each is the mean over the ``pixels`` (every pixel's centre ray weighs the same) per
    unit area of the surface: photons s⁻¹·m⁻² and W·m⁻² in the physical flavour; in the
    classic flavour the same sums of its unitless irradiance, read as W·m⁻²·nm⁻¹ (only
    the ratios, :meth:`shares`, have a meaning there).

    Parameters
    ----------
    material : str
        The material's name.
    pixels : int
        How many pixels see it (their centre ray's first hit).
    incident_photons, absorbed_photons, reradiated_photons : float
        Photons s⁻¹·m⁻², mean over the pixels.
    incident_energy, absorbed_energy, reradiated_energy, stokes_loss : float
        W·m⁻², mean over the pixels.
    units : str
        What the values are (the flavour's unit).
    """

    material: str
    pixels: int
    incident_photons: float
    absorbed_photons: float
    reradiated_photons: float
    incident_energy: float
    absorbed_energy: float
    reradiated_energy: float
    stokes_loss: float
    units: str

    def shares(self) -> dict[str, float]:
        """The flavour-free ratios: absorbed and reradiated photons per incident photon,
        reradiated per absorbed photon, and the Stokes loss per unit incident energy (0
        where nothing is incident)."""

        def ratio(a: float, b: float) -> float:
            return a / b if b > 0 else 0.0

        return {
            "absorbed_per_incident_photon": ratio(self.absorbed_photons, self.incident_photons),
            "reradiated_per_incident_photon": ratio(self.reradiated_photons, self.incident_photons),
            "reradiated_per_absorbed_photon": ratio(self.reradiated_photons, self.absorbed_photons),
            "stokes_loss_per_incident_energy": ratio(self.stokes_loss, self.incident_energy),
        }

    def line(self) -> str:
        """One line for people: the material, its pixels and the budget's numbers."""
        shares = self.shares()
        return (
            f"{self.material}: {self.pixels} pixels; incident {self.incident_photons:.4g} "
            f"photons/s/m², absorbed {shares['absorbed_per_incident_photon']:.1%}, "
            f"reradiated {shares['reradiated_per_incident_photon']:.1%} of them "
            f"({shares['reradiated_per_absorbed_photon']:.1%} of those absorbed); Stokes "
            f"loss {self.stokes_loss:.4g} W/m² ({shares['stokes_loss_per_incident_energy']:.2%} "
            "of the incident energy)"
        )

    def as_dict(self) -> dict[str, object]:
        """Every field and the :meth:`shares`, for JSON."""
        fields = {k: getattr(self, k) for k in self.__dataclass_fields__}
        return fields | self.shares()


BUDGET_UNITS = {
    "physical": "photons.s^-1.m^-2 and W.m^-2, mean over the pixels",
    "classic": "the classic flavour's unitless irradiance read as W.m^-2.nm^-1 (ratios only)",
}


def band_budget(
    matrix: NDArray[np.float64], wavelengths_nm: NDArray[np.float64], energy: NDArray
) -> NDArray[np.float64]:
    """(…, 7) the budget's sums (incident, absorbed and reradiated photons; incident,
    absorbed and reradiated energy; the Stokes loss) of the band energies ``energy``
    (…, Nλ) (W·m⁻² per band: E(λi)·Δλ) on a matrix D[out, in] (Nλ, Nλ), as
    :class:`PhotonBudget` defines them."""
    wl = np.asarray(wavelengths_nm, dtype=np.float64)
    e = np.asarray(energy, dtype=np.float64)
    photons = e / photon_energy_j(wl)  # n_i = e_i·λi/(hc)
    diagonal = np.diagonal(matrix)
    off = matrix - np.diag(diagonal)
    ratio = wl[:, None] / wl[None, :]  # λo/λi, [o, i]
    rerad_photon = (off * ratio).sum(axis=0)  # per incident photon at λi
    rerad_energy = off.sum(axis=0)
    stokes = (off * (ratio - 1.0)).sum(axis=0)
    return np.stack(
        [
            photons.sum(axis=-1),
            photons @ (1.0 - diagonal),
            photons @ rerad_photon,
            e.sum(axis=-1),
            e @ (1.0 - diagonal),
            e @ rerad_energy,
            e @ stokes,
        ],
        axis=-1,
    )


def photon_budget(result) -> list[PhotonBudget]:
    """
    The photon budget of each fluorescent material the camera sees (:class:`PhotonBudget`),
    over the pixels whose centre ray first meets it, in the order of ``scene.materials``.

    The incident light is traced again from each such pixel's centre (the render's
    geometry: the same rays, shadow rays and light geometry as the direct integrator):
    the direct lights and the ambient light, not light from other surfaces.

    Parameters
    ----------
    result : RenderResult
        A render (any integrator: the budget is of its first hits).

    Returns
    -------
    list of PhotonBudget
        One per fluorescent material in view (none without one).

    Examples
    --------
    A pink Post-It facing a D65 light of 1 W·m⁻²·nm⁻¹ head on (physical flavour):

    >>> import spectral as sp
    >>> from spectral.analysis.photon_budget import photon_budget
    >>> scene = sp.scene_from_dict({
    ...     "settings": {"grid": "380:780:10", "shading": "physical"},
    ...     "camera": {"kind": "orthographic", "position": [0, 0, 1], "look_at": [0, 0, 0],
    ...                "width": 1.0, "resolution": [4, 4]},
    ...     "lights": [{"kind": "directional", "spectrum": "cie:D65", "direction": [0, 0, 1]}],
    ...     "materials": [{"name": "pink", "fluorescence": "postit_pink", "specular": 0.0}],
    ...     "objects": [{"kind": "plane", "point": [0, 0, 0], "normal": [0, 0, 1],
    ...                  "material": "pink"}],
    ... })  # fmt: skip
    >>> result = sp.render(scene, ("spectral",), progress=False)
    >>> [budget] = photon_budget(result)
    >>> budget.material, budget.pixels
    ('pink', 16)
    >>> {k: round(v, 3) for k, v in budget.shares().items()}  # doctest: +NORMALIZE_WHITESPACE
    {'absorbed_per_incident_photon': 0.329, 'reradiated_per_incident_photon': 0.132,
     'reradiated_per_absorbed_photon': 0.401, 'stokes_loss_per_incident_energy': 0.024}
    """
    from ..renderer.phong import SurfacePoints, geometric_factors
    from ..renderer.raycast import scene_epsilon, trace, visibility
    from ..scene.materials import textured_materials

    scene, camera = result.scene, result.camera
    fluorescent = [m for m, mat in enumerate(scene.materials) if mat.fluorescence is not None]
    if not fluorescent:
        return []
    grid = scene.grid
    physical = scene.settings.shading == "physical"
    lights = [li for li in scene.lights if li.kind != "ambient"]
    spectra = np.array([li.spectrum.values for li in lights]).reshape(len(lights), grid.count)
    ambient = sum((li.spectrum.values for li in scene.lights if li.kind == "ambient"),
                  np.zeros(grid.count))  # fmt: skip
    # The diffuse factor is cos θ·fall-off (classic) or cos θ·fall-off/π (physical): the
    # irradiance per unit of a light's quantity is π times the physical one.
    scale = np.pi if physical else 1.0
    eps = scene_epsilon(scene, camera)
    sums = {m: np.zeros(7) for m in fluorescent}
    counts = dict.fromkeys(fluorescent, 0)
    for _, o, d in centre_rays(camera):
        hits = trace(scene, o, d, eps)
        hit = np.flatnonzero(hits.object >= 0)
        position = o[hit] + hits.t[hit, None] * d[hit]
        material = textured_materials(scene.materials, scene.objects, hits.object[hit], position)
        keep = np.isin(material, fluorescent)
        if not keep.any():
            continue
        hit, position, material = hit[keep], position[keep], material[keep]
        points = SurfacePoints(position, hits.normal[hit], material, np.ascontiguousarray(-d[hit]))
        vis = visibility(scene, position, points.normal, eps) if scene.settings.shadows else None
        factors = geometric_factors(points, scene, vis)
        irradiance = scale * (factors.diffuse.T @ spectra)  # (n, Nλ) W·m⁻²·nm⁻¹
        for m in np.unique(material):
            rows = material == m
            incident = irradiance[rows]
            if scene.materials[m].ambient_default:
                incident = incident + scale * ambient
            energy = incident * grid.step  # per band, W·m⁻²
            matrix = scene.materials[m].fluorescence.matrix
            sums[m] += band_budget(matrix, grid.wavelengths, energy).sum(axis=0)
            counts[m] += int(rows.sum())
    units = BUDGET_UNITS["physical" if physical else "classic"]
    return [
        PhotonBudget(scene.materials[m].name, counts[m], *map(float, sums[m] / counts[m]), units)
        for m in fluorescent
        if counts[m]
    ]


__all__ = ["BUDGET_UNITS", "PhotonBudget", "band_budget", "photon_budget"]
