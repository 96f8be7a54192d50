"""Spectra: wavelength grids, spectra with units, CSV reading and the library of names."""
