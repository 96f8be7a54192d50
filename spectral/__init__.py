"""spectral: a spectral-to-RGB light simulator.

Light sources and surfaces carry spectra; the Phong model runs per wavelength (the spectral
model) and with three primaries (the RGB model) over one equation; CIE observers project
the results to XYZ and RGB so the two can be compared.

The names below are imported on first use (PEP 562): ``import spectral`` costs only what
the names a program touches need, so a command that describes a light does not import the
renderer, scipy or colour-science.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

from ._version import __version__ as __version__

if TYPE_CHECKING:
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

_WHERE = {
    "DeltaEStats": ".analysis.compare",
    "write_comparison_png": ".analysis.figures",
    "LightBudget": ".analysis.photometry",
    "light_budget": ".analysis.photometry",
    "spectral_power": ".analysis.photometry",
    "photon_budget": ".analysis.photon_budget",
    "delta_e": ".colorimetry.difference",
    "cmfs": ".colorimetry.observer",
    "Projection": ".colorimetry.projection",
    "spectrum_to_xyz": ".colorimetry.projection",
    "ColourSpace": ".colorimetry.spaces",
    "colour_space": ".colorimetry.spaces",
    "xyz_to_space": ".colorimetry.spaces",
    "rgb_to_reflectance": ".colorimetry.upsampling",
    "SpectralError": ".errors",
    "ExrImage": ".io.exr",
    "read_exr": ".io.exr",
    "write_bispectral_exr": ".io.exr",
    "write_rgb_exr": ".io.exr",
    "write_spectral_exr": ".io.exr",
    "to_display_srgb": ".io.png",
    "write_png": ".io.png",
    "read_vertices": ".io.vertices",
    "write_vertices": ".io.vertices",
    "save_render": ".outputs",
    "SurfacePoints": ".renderer.phong",
    "geometric_factors": ".renderer.phong",
    "phong_sum": ".renderer.phong",
    "shade": ".renderer.phong",
    "shade_spectra": ".renderer.phong",
    "RenderResult": ".renderer.render",
    "render": ".renderer.render",
    "rgb_tables": ".renderer.tables",
    "spectral_tables": ".renderer.tables",
    "PathEvent": ".renderer.whitted",
    "RayPath": ".renderer.whitted",
    "trace_ray": ".renderer.whitted",
    "Camera": ".scene.camera",
    "Light": ".scene.lights",
    "Scene": ".scene.loader",
    "default_scene": ".scene.loader",
    "example_scene_names": ".scene.loader",
    "example_scene_path": ".scene.loader",
    "load_scene": ".scene.loader",
    "scene_from_dict": ".scene.loader",
    "Material": ".scene.materials",
    "read_csv": ".spectra.csvfile",
    "available": ".spectra.library",
    "resolve": ".spectra.library",
    "DEFAULT_GRID": ".spectra.spectrum",
    "Quantity": ".spectra.spectrum",
    "Spectrum": ".spectra.spectrum",
    "WavelengthGrid": ".spectra.spectrum",
    "run_sweep": ".sweep",
    "K_M_LM_PER_W": ".units",
    "PLANCK_J_S": ".units",
    "SPEED_OF_LIGHT_M_S": ".units",
    "energy_to_photons": ".units",
    "photon_energy_ev": ".units",
    "photon_energy_j": ".units",
    "photons_to_energy": ".units",
}
"""Each public name's module."""


def __getattr__(name: str):
    module = _WHERE.get(name)
    if module is None:
        # A subpackage (``spectral.units``, ``spectral.io``...), as when this file imported
        # them all: imported on first use, after which it is a plain attribute.
        if not name.startswith("_"):
            try:
                return importlib.import_module(f".{name}", __name__)
            except ModuleNotFoundError as exc:
                if exc.name != f"{__name__}.{name}":
                    raise  # the submodule exists but needs a module that is missing
        raise AttributeError(f"module 'spectral' has no attribute {name!r}")
    value = getattr(importlib.import_module(module, __name__), name)
    globals()[name] = value  # later lookups are plain attribute reads
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_WHERE})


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
