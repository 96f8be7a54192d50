"""spectral: a spectral-to-RGB light simulator.

Light sources and surfaces carry spectra; the Phong model runs per wavelength (the spectral
model) and with three primaries (the RGB model) over one equation; CIE observers project
the results to XYZ and RGB so the two can be compared.
"""

from ._version import __version__ as __version__
from .camera import Camera
from .compare import DeltaEStats
from .errors import SpectralError
from .exr import ExrImage, read_exr, write_rgb_exr, write_spectral_exr
from .image import save_render
from .library import available, resolve
from .observer import (
    ColourSpace,
    Projection,
    cmfs,
    colour_space,
    delta_e,
    rgb_to_reflectance,
    spectrum_to_xyz,
    xyz_to_space,
)
from .photometry import LightBudget, light_budget, spectral_power
from .preview import to_display_srgb, write_comparison_png, write_png
from .renderer import RenderResult, render
from .scene import (
    Light,
    Material,
    Scene,
    default_scene,
    example_scene_names,
    example_scene_path,
    load_scene,
    scene_from_dict,
)
from .shading import (
    SurfacePoints,
    geometric_factors,
    phong_sum,
    rgb_tables,
    shade,
    shade_spectra,
    spectral_tables,
)
from .spectrum import DEFAULT_GRID, Quantity, Spectrum, WavelengthGrid, read_csv
from .sweep import run_sweep
from .units import (
    K_M_LM_PER_W,
    PLANCK_J_S,
    SPEED_OF_LIGHT_M_S,
    energy_to_photons,
    photon_energy_ev,
    photon_energy_j,
    photons_to_energy,
)
from .vertices import read_vertices, write_vertices

__all__ = [
    "DEFAULT_GRID",
    "K_M_LM_PER_W",
    "PLANCK_J_S",
    "SPEED_OF_LIGHT_M_S",
    "Camera",
    "ColourSpace",
    "DeltaEStats",
    "ExrImage",
    "Light",
    "LightBudget",
    "Material",
    "Projection",
    "Quantity",
    "RenderResult",
    "Scene",
    "SpectralError",
    "Spectrum",
    "SurfacePoints",
    "WavelengthGrid",
    "available",
    "cmfs",
    "colour_space",
    "default_scene",
    "delta_e",
    "energy_to_photons",
    "example_scene_names",
    "example_scene_path",
    "geometric_factors",
    "light_budget",
    "load_scene",
    "phong_sum",
    "photon_energy_ev",
    "photon_energy_j",
    "photons_to_energy",
    "read_csv",
    "read_exr",
    "read_vertices",
    "render",
    "resolve",
    "rgb_tables",
    "rgb_to_reflectance",
    "run_sweep",
    "save_render",
    "scene_from_dict",
    "shade",
    "shade_spectra",
    "spectral_power",
    "spectral_tables",
    "spectrum_to_xyz",
    "to_display_srgb",
    "write_comparison_png",
    "write_png",
    "write_rgb_exr",
    "write_spectral_exr",
    "write_vertices",
    "xyz_to_space",
]
