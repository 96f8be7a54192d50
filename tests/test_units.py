"""Constants and the energy <-> photon bookkeeping, against independent references."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.constants as sc

from spectral import units
from spectral.units import (
    K_M_LM_PER_W,
    PLANCK_J_S,
    SPEED_OF_LIGHT_M_S,
    energy_to_photons,
    photon_energy_ev,
    photon_energy_j,
    photons_to_energy,
)


def test_exact_si_constants():
    assert PLANCK_J_S == 6.62607015e-34 == sc.h
    assert SPEED_OF_LIGHT_M_S == 299792458.0 == sc.c
    assert units.ELEMENTARY_CHARGE_C == 1.602176634e-19 == sc.e
    assert K_M_LM_PER_W == 683.0


def test_photon_energy_at_555nm():
    # h c / λ by hand: 6.62607015e-34 * 299792458 / 555e-9 = 3.579182e-19 J
    expected = 6.62607015e-34 * 299792458.0 / 555e-9
    assert photon_energy_j(555.0) == pytest.approx(expected, rel=1e-15)
    assert float(photon_energy_j(555.0)) == pytest.approx(3.57918e-19, rel=1e-5)
    assert float(photon_energy_ev(555.0)) == pytest.approx(2.23395, rel=1e-5)
    # 1239.84198 eV·nm / λ
    assert float(photon_energy_ev(500.0)) == pytest.approx(1239.841984 / 500.0, rel=1e-9)


def test_photons_per_second_in_one_watt_at_555nm():
    rate = float(energy_to_photons(1.0, 555.0))
    assert rate == pytest.approx(555e-9 / (sc.h * sc.c), rel=1e-14)
    assert rate == pytest.approx(2.7939e18, rel=1e-4)


def test_photon_energy_is_vectorised_and_decreasing():
    wl = np.array([400.0, 500.0, 600.0, 700.0])
    q = photon_energy_j(wl)
    assert q.shape == (4,)
    assert np.all(np.diff(q) < 0)
    np.testing.assert_allclose(q * wl, sc.h * sc.c / 1e-9, rtol=1e-15)


@pytest.mark.parametrize("bad", [0.0, -5.0])
def test_photon_energy_rejects_non_positive_wavelengths(bad):
    with pytest.raises(ValueError, match="positive"):
        photon_energy_j([500.0, bad])


def test_energy_photon_round_trip():
    rng = np.random.default_rng(1)
    wl = np.linspace(400, 700, 61)
    values = rng.uniform(0, 5, size=(7, 61))  # wavelength axis last
    photons = energy_to_photons(values, wl)
    assert photons.shape == values.shape
    np.testing.assert_allclose(photons_to_energy(photons, wl), values, rtol=1e-14)
    np.testing.assert_allclose(energy_to_photons(photons_to_energy(values, wl), wl), values)
    # a red watt carries more photons than a blue watt, in the ratio of wavelengths
    one = energy_to_photons(np.ones(2), [450.0, 675.0])
    assert one[1] / one[0] == pytest.approx(675.0 / 450.0, rel=1e-14)
