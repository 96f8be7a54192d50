"""The camera sensor: a stage after the renderers that counts photons instead of seeing.

Data flow (each step one module):

    scene radiance L (…, Nλ)                       the render, before projection
      → optics         E = π L T / (4 N²), photons per pixel per band (hc/λ), and the
                       (Nλ, 3) electron matrix with the sensor's curves and QE
      → sensitivities  the r, g, b curves (shipped cameras, colour-science, a CSV)
      → parameters     the sensor's pixel, well, noise and converter (a ``[sensor]`` table)
      → raw            the colour filter mosaic and the exposure: dark current, shot noise,
                       full well, read noise, gain, black level, quantisation → raw DN
                       (its noisy steps compiled in ``noise``: exact Poisson, ziggurat)

A scene without ``[sensor]`` never enters this package.
"""

from .optics import (
    CameraOptics,
    electron_matrix,
    image_irradiance,
    incident_photon_weights,
    photons_per_band,
)
from .parameters import CFA_PATTERNS, Sensor, gain_from_iso, parse_sensor, sensor_by_name
from .raw import cfa_channels, expose, mosaic
from .sensitivities import Sensitivities, camera_names, load_sensitivities

__all__ = [
    "CFA_PATTERNS",
    "CameraOptics",
    "Sensitivities",
    "Sensor",
    "camera_names",
    "cfa_channels",
    "electron_matrix",
    "expose",
    "gain_from_iso",
    "image_irradiance",
    "incident_photon_weights",
    "load_sensitivities",
    "mosaic",
    "parse_sensor",
    "photons_per_band",
    "sensor_by_name",
]
