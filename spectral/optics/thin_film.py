"""Thin-film interference: the reflectance of one coherent layer on a substrate, the one
place it is computed.

A film of index n₁ (complex allowed) and thickness d (nm) lies between the outside medium
(real index n₀, where the light comes from) and a substrate of complex index n₂ = n + ik
(k ≥ 0: a conductor's tabulated n, k, or a dielectric with k = 0; n₂ = 1 for a film in
air, a soap bubble). Light of vacuum wavelength λ (nm) meets it at cos θ₀. Airy's sum of
the multiply reflected amplitudes, per polarisation (s, p):

    r = (r₀₁ + r₁₂ e^{2iδ}) / (1 + r₀₁ r₁₂ e^{2iδ}),   δ = 2π n₁ d cos θ₁ / λ,

with the interfaces' Fresnel amplitudes r_ab = (n_a cos θ_a − n_b cos θ_b) /
(n_a cos θ_a + n_b cos θ_b) (s) and (n_b cos θ_a − n_a cos θ_b) / (n_b cos θ_a +
n_a cos θ_b) (p), Snell's law n₀ sin θ₀ = n₁ sin θ₁ = n₂ sin θ₂ with complex cosines
cos θ_j = √(1 − (n₀ sin θ₀ / n_j)²) (the principal root: Im ≥ 0 for an absorbing medium,
so the wave decays into it, with fields e^{i(kz − ωt)}). The power reflectance is |r|²;
unpolarised light takes the mean of s and p. At d = 0 it is the bare substrate's Fresnel
reflectance (:func:`spectral.optics.fresnel_conductor`); for a lossless film on a lossless
substrate the rest, 1 − R, is transmitted (:func:`thin_film_transmittance`, free-standing
films). Checked against colour-science's transfer-matrix solver (``thin_film_tmm``,
``multilayer_tmm``) in tests/test_thin_film.py.

The compiled form, per ray on scalars, is :mod:`spectral.optics.thin_film_kernel`, held
to this one by tests/test_twins.py; importing this module imports no numba.
References: Born & Wolf, *Principles of Optics*, §1.6.4 and §13.4 (absorbing films);
Belcour & Barla, "A Practical Extension to Microfacet Theory for the Modeling of Varying
Iridescence", SIGGRAPH 2017 (the same single-layer Airy sum).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray


def _cos(n_outside: NDArray, sin_outside: NDArray, n_medium: NDArray) -> NDArray:
    """cos θ in a medium of complex index ``n_medium`` by Snell's law, principal root."""
    sin_medium = n_outside * sin_outside / n_medium
    return np.sqrt(1.0 - sin_medium * sin_medium + 0j)


def _amplitudes(na, ca, nb, cb) -> tuple[NDArray, NDArray]:
    """Fresnel amplitude reflection coefficients (s, p) from medium a into medium b."""
    rs = (na * ca - nb * cb) / (na * ca + nb * cb)
    rp = (nb * ca - na * cb) / (nb * ca + na * cb)
    return rs, rp


def thin_film_reflectance_sp(
    cos_i: ArrayLike,
    wavelength_nm: ArrayLike,
    thickness_nm: ArrayLike,
    n_film: ArrayLike,
    n_substrate: ArrayLike = 1.0,
    k_substrate: ArrayLike = 0.0,
    n_outside: ArrayLike = 1.0,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    Power reflectances (Rs, Rp) of a film on a substrate (see the module notes).

    Parameters
    ----------
    cos_i : array_like
        Cosine of the angle of incidence in the outside medium (sign ignored).
    wavelength_nm : array_like
        Vacuum wavelength λ, nm.
    thickness_nm : array_like
        Film thickness d ≥ 0, nm.
    n_film : array_like
        The film's index (real, or complex n + ik with k ≥ 0).
    n_substrate, k_substrate : array_like, optional
        The substrate's index n + ik; default 1 and 0 (a film in air).
    n_outside : array_like, optional
        The real index of the medium the light comes from; default 1.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Rs and Rp, unitless, broadcast over the inputs.

    Examples
    --------
    >>> from spectral.optics.thin_film import thin_film_reflectance_sp
    >>> rs, rp = thin_film_reflectance_sp(1.0, 555.0, 250.0, 1.5)
    >>> round(float(rs), 7), round(float(rp), 7)
    (0.1215919, 0.1215919)
    """
    cos_0 = np.clip(np.abs(np.asarray(cos_i, dtype=np.float64)), 0.0, 1.0)
    n0 = np.asarray(n_outside, dtype=np.float64) + 0j
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        rs, rp, grazing = _airy(
            cos_0, n0, n_film, n_substrate, k_substrate, wavelength_nm, thickness_nm
        )
    # At grazing incidence every interface reflects fully (r₀₁ = −1, so |r| = 1), also in
    # the limit between equal indices, where the sum is 0/0 or rounds to anything (as
    # fresnel_conductor's; the compiled twin draws the same line).
    full = (cos_0 == 0.0) | grazing | ~np.isfinite(rs) | ~np.isfinite(rp)
    return np.where(full, 1.0, rs), np.where(full, 1.0, rp)


GRAZING = 1e-150
"""An interface's Fresnel denominator below this is grazing incidence between (nearly)
equal indices: its square underflows, and the film is taken to reflect fully."""


def _airy(cos_0, n0, n_film, n_substrate, k_substrate, wavelength_nm, thickness_nm):
    """(Rs, Rp) by Airy's sum (the module notes), unguarded, and where an interface is met
    at grazing incidence between nearly equal indices (:data:`GRAZING`)."""
    n1 = np.asarray(n_film) + 0j
    n2 = np.asarray(n_substrate, dtype=np.float64) + 1j * np.asarray(k_substrate, dtype=float)
    sin_0 = np.sqrt(1.0 - cos_0 * cos_0)
    cos_1, cos_2 = _cos(n0, sin_0, n1), _cos(n0, sin_0, n2)
    c0 = cos_0 + 0j
    below = (n0 * c0 + n1 * cos_1, n1 * c0 + n0 * cos_1, n1 * cos_1 + n2 * cos_2,
             n2 * cos_1 + n1 * cos_2)  # fmt: skip
    grazing = np.logical_or.reduce(np.broadcast_arrays(*(np.abs(b) < GRAZING for b in below)))
    r01s, r01p = _amplitudes(n0, c0, n1, cos_1)
    r12s, r12p = _amplitudes(n1, cos_1, n2, cos_2)
    delta = (
        2.0
        * np.pi
        * n1
        * np.asarray(thickness_nm, dtype=np.float64)
        * cos_1
        / (np.asarray(wavelength_nm, dtype=np.float64))
    )
    phase = np.exp(2j * delta)
    rs = (r01s + r12s * phase) / (1.0 + r01s * r12s * phase)
    rp = (r01p + r12p * phase) / (1.0 + r01p * r12p * phase)
    return np.abs(rs) ** 2, np.abs(rp) ** 2, grazing


def thin_film_reflectance(
    cos_i: ArrayLike,
    wavelength_nm: ArrayLike,
    thickness_nm: ArrayLike,
    n_film: ArrayLike,
    n_substrate: ArrayLike = 1.0,
    k_substrate: ArrayLike = 0.0,
    n_outside: ArrayLike = 1.0,
) -> NDArray[np.float64]:
    """Unpolarised power reflectance (Rs + Rp)/2 of a film on a substrate, unitless
    (:func:`thin_film_reflectance_sp`; the same parameters and units).

    >>> from spectral.optics.thin_film import thin_film_reflectance
    >>> round(float(thin_film_reflectance(1.0, 532.0, 300.0, 1.33)), 5)  # a soap film
    0.07711
    """
    rs, rp = thin_film_reflectance_sp(
        cos_i, wavelength_nm, thickness_nm, n_film, n_substrate, k_substrate, n_outside
    )
    return 0.5 * (rs + rp)


def thin_film_transmittance(
    cos_i: ArrayLike, wavelength_nm: ArrayLike, thickness_nm: ArrayLike, n_film: ArrayLike
) -> NDArray[np.float64]:
    """Unpolarised power transmittance 1 − R of a lossless (real-index) film in air, a
    free-standing film such as a soap bubble's wall, unitless; the light leaves it in its
    own direction (the film's two faces are parallel)."""
    return 1.0 - thin_film_reflectance(cos_i, wavelength_nm, thickness_nm, n_film)
