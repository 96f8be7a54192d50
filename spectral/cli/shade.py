"""``spectral shade``: a vertex list shaded with the Phong model, one or both models."""

from __future__ import annotations

import sys
from pathlib import Path

from ..errors import SpectralError
from ..files import OutputSet, ReplacesInput
from .options import parse_grid


def add_parser(sub) -> None:
    """Add the ``shade`` command to the subcommands ``sub``."""
    shade = sub.add_parser("shade", help="shade a vertex list with the Phong model")
    shade.add_argument(
        "vertices",
        type=Path,
        help="'x y z nx ny nz' text file, PLY or OBJ (normals from the faces when missing)",
    )
    shade.add_argument(
        "--out", type=Path, required=True, help="output .txt, .xyz, .csv ('x y z r g b') or .ply"
    )
    shade.add_argument(
        "--scene",
        type=Path,
        help="TOML scene (lights, materials, settings) or an example scene's name; default: "
        "a built-in one (a D65 directional light, a ColorChecker red plastic)",
    )
    shade.add_argument(
        "--material",
        help="material name in the scene (default: its first), or a spectrum name for a "
        "plastic of that diffuse colour",
    )
    shade.add_argument(
        "--model",
        choices=("spectral", "rgb"),
        default="spectral",
        help="per-wavelength (spectral, the default) or three-primary (rgb) Phong",
    )
    shade.add_argument(
        "--space", help="srgb-linear (default), srgb, xyz or a colour-science RGB colourspace name"
    )
    shade.add_argument(
        "--format",
        choices=("float", "8bit"),
        help="float (default for text) or 8bit 0–255 (default for .ply; "
        "implies --space srgb unless given)",
    )
    shade.add_argument("--grid", type=str, help="override the scene grid, START:STOP:STEP")
    shade.add_argument(
        "--reference",
        action="store_true",
        help="spectral model per wavelength instead of the exact fast path",
    )
    shade.add_argument(
        "--compare",
        action="store_true",
        help="shade with both models and add a per-vertex ΔE 2000 column",
    )
    shade.add_argument("--quiet", action="store_true", help="no progress bar")
    shade.set_defaults(func=cmd_shade)


def _scene_for(args):
    from ..scene.loader import default_scene, load_scene
    from ..spectra.spectrum import DEFAULT_GRID

    grid = parse_grid(args.grid) if args.grid else None
    if args.scene:
        return load_scene(args.scene, grid=grid)
    return default_scene(grid or DEFAULT_GRID)


def _pick_material(scene, name: str | None) -> int:
    """Index of the material to use for every vertex (adds one for a spectrum name)."""
    if name is None:
        if not scene.materials:
            raise SpectralError(f"{scene.source}: the scene has no [[materials]]")
        if len(scene.materials) > 1:  # say which, rather than silently take the first
            names = ", ".join(repr(m.name) for m in scene.materials)
            print(
                f"material {scene.materials[0].name!r}: the first of {len(scene.materials)} "
                f"in {scene.source} ({names}; --material NAME picks another)"
            )
        return 0
    return scene.material_index(name)


def cmd_shade(args) -> int:
    import numpy as np

    from ..io.vertices import check_vertex_output, read_vertex_data, write_vertices
    from ..memory import VERTEX_BYTES, require_memory
    from ..progress import Stages
    from ..renderer.phong import SurfacePoints, geometric_factors, shade

    outputs = OutputSet([(args.vertices, "vertex file"), (args.scene, "--scene")])
    outputs.file(check_vertex_output(args.out), "--out")
    eight_bit = args.format == "8bit" or (args.format is None and args.out.suffix.lower() == ".ply")

    progress = False if args.quiet else None
    names = ["reading", "shading", *(["ΔE 2000"] if args.compare else []), "writing"]
    # Within the set, every file read (scene, spectrum CSVs, meshes) is one of its inputs,
    # refused if it is the output.
    with outputs, Stages(names, progress, "shade") as stages:
        scene = _material_scene(_scene_for(args), args.material)
        projection = scene.projection(args.space or ("srgb" if eight_bit else None))
        vertices = read_vertex_data(args.vertices)
        positions, normals = vertices.positions, vertices.normals
        require_memory(
            len(normals) * VERTEX_BYTES,
            f"{args.vertices}: shading {len(normals)} vertices",
            "shade fewer vertices at a time (split the file)",
        )
        stages.next()
        material = np.full(len(normals), _pick_material(scene, args.material), dtype=np.intp)
        points = SurfacePoints(positions, normals, material)
        factors = geometric_factors(points, scene)
        path = "reference" if args.reference else "fast"
        linear = shade(points, scene, args.model, path, projection, factors)
        extra = {}
        stats = None
        if args.compare:  # ΔE's imports (colour-science) only when asked for
            from ..analysis.compare import DeltaEStats
            from ..colorimetry.difference import delta_e

            other_model = "rgb" if args.model == "spectral" else "spectral"
            other = shade(points, scene, other_model, path, projection, factors)
            stages.next()
            de = delta_e(linear, other, projection.space, progress=progress)
            extra["delta_e2000"] = de
            stats = DeltaEStats.of(de)
        stages.next()
        colours = projection.space.encode(linear)
        # A PLY output keeps a mesh input's faces and normals: it opens as a coloured mesh.
        write_vertices(
            args.out, positions, colours, extra, eight_bit, normals, vertices.faces, progress
        )
    if vertices.ignored:  # a mesh exporter often leaves them; OBJ and PLY alike
        n = vertices.ignored
        print(
            f"note: {args.vertices}: {n} {'vertex' if n == 1 else 'vertices'} in no face ignored",
            file=sys.stderr,
        )
    if not args.scene and not args.quiet:
        from ..scene.loader import default_scene_text

        print(f"built-in scene (no --scene): {default_scene_text(scene.grid)}")
    if stats is not None:
        print(f"ΔE 2000 spectral vs RGB over {stats.count} vertices: {stats.line()}")
    count = f"{len(normals)} {'vertex' if len(normals) == 1 else 'vertices'}"
    print(
        f"wrote {count} ({args.model} model, {projection.space.name}, "
        f"{'8-bit' if eight_bit else 'float'}) to {args.out}"
    )
    return 0


def _material_scene(scene, name: str | None):
    """The scene, with a plastic material added when ``name`` is a spectrum, not a material."""
    if name is None or any(m.name == name for m in scene.materials):
        return scene
    from ..scene.loader import spectrum_material
    from ..spectra.library import resolve

    try:
        resolve(name, scene.grid, role="reflectance")
    except ReplacesInput:
        raise
    except SpectralError as exc:
        from ..errors import suggest

        names = ", ".join(repr(m.name) for m in scene.materials) or "none"
        close = suggest(name, [m.name for m in scene.materials])
        raise SpectralError(
            f"--material {name!r}{close}: not a material of {scene.source} ({names}) and not a "
            f"reflectance spectrum: {exc}"
        ) from None
    return scene.with_materials((*scene.materials, spectrum_material(scene, name)))
