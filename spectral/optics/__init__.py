"""Optics of a surface: refractive indices per wavelength (:mod:`.ior`) and the one place
reflection and refraction physics lives, Snell's law and Fresnel's equations
(:mod:`.fresnel`). Wavelengths are plain arrays in nm; directions are unit 3-vectors on a
trailing axis; everything broadcasts over rays × wavelength bands."""

from __future__ import annotations

from .fresnel import (
    brewster_angle,
    critical_angle,
    fresnel_conductor,
    fresnel_dielectric,
    fresnel_dielectric_sp,
    normal_reflectance,
    reflect,
    refract,
)
from .ior import (
    C_LINE_NM,
    D_LINE_NM,
    F_LINE_NM,
    RefractiveIndex,
    data_dir,
    glass_names,
    metal_names,
    parse_ior,
    read_index_csv,
)

__all__ = [
    "C_LINE_NM",
    "D_LINE_NM",
    "F_LINE_NM",
    "RefractiveIndex",
    "brewster_angle",
    "critical_angle",
    "data_dir",
    "fresnel_conductor",
    "fresnel_dielectric",
    "fresnel_dielectric_sp",
    "glass_names",
    "metal_names",
    "normal_reflectance",
    "parse_ior",
    "read_index_csv",
    "reflect",
    "refract",
]
