"""spectral: a spectral-to-RGB light simulator.

Light sources and surfaces carry spectra; the Phong model runs per wavelength (the spectral
model) and with three primaries (the RGB model) over one equation; CIE observers project
the results to XYZ and RGB so the two can be compared.
"""

from ._version import __version__ as __version__
from .analysis.compare import DeltaEStats
from .analysis.figures import write_comparison_png
from .analysis.photometry import LightBudget, light_budget, spectral_power
from .analysis.photon_budget import photon_budget
from .colorimetry.difference import delta_e
from .colorimetry.observer import cmfs
from .colorimetry.projection import Projection, spectrum_to_xyz
from .colorimetry.spaces import ColourSpace, colour_space, xyz_to_space
from .colorimetry.upsampling import rgb_to_reflectance
from .errors import SpectralError
from .io.exr import (
    ExrImage,
    read_exr,
    write_bispectral_exr,
    write_rgb_exr,
    write_spectral_exr,
)
from .io.png import to_display_srgb, write_png
from .io.vertices import read_vertices, write_vertices
from .notebook import register as register_notebook_display
from .outputs import save_render
from .renderer.phong import SurfacePoints, geometric_factors, phong_sum, shade, shade_spectra
from .renderer.render import RenderResult, render
from .renderer.tables import rgb_tables, spectral_tables
from .renderer.whitted import PathEvent, RayPath, trace_ray
from .scene.camera import Camera
from .scene.lights import Light
from .scene.loader import (
    Scene,
    default_scene,
    example_scene_names,
    example_scene_path,
    load_scene,
    scene_from_dict,
)
from .scene.materials import Material
from .spectra.csvfile import read_csv
from .spectra.library import available, resolve
from .spectra.spectrum import DEFAULT_GRID, Quantity, Spectrum, WavelengthGrid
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

register_notebook_display()  # Jupyter pictures and RenderResult.probe: spectral.notebook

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
    "PathEvent",
    "Projection",
    "Quantity",
    "RayPath",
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
    "photon_budget",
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
    "trace_ray",
    "write_bispectral_exr",
    "write_comparison_png",
    "write_png",
    "write_rgb_exr",
    "write_spectral_exr",
    "write_vertices",
    "xyz_to_space",
]
