"""``spectral view``: the comparison page of renders (one self-contained HTML file)."""

from __future__ import annotations

from pathlib import Path

from ..files import OutputSet
from .options import add_object_options


def add_parser(sub) -> None:
    """Add the ``view`` command to the subcommands ``sub``."""
    view = sub.add_parser(
        "view",
        help="comparison page of renders: A/B wipe, spectrum probe, ΔE 2000 map (one HTML file)",
        description="Write one self-contained HTML page (no network access) that shows the "
        "renders: an A/B wipe and flip between the spectral model, the RGB model, the camera "
        "and the ΔE 2000 map, zoom and pan, a probe of each pixel's values and spectrum, and "
        "the ΔE statistics of spectral compare.",
    )
    view.add_argument(
        "renders",
        nargs="+",
        metavar="RENDER",
        help="a render's stem (NAME as given to render --out: its NAME.spectral-model.exr, "
        "NAME.rgb-model.exr, NAME.camera.exr and NAME.spectrum.exr are found), or its files, "
        "or a stats.json of spectral compare (or its --out folder)",
    )
    view.add_argument("--out", type=Path, required=True, help="the page, NAME.html")
    view.add_argument(
        "--exposure",
        type=float,
        metavar="EV",
        help="the exposure the page opens with, 2**EV (default 0, or auto exposure for "
        "physical-flavour renders)",
    )
    view.add_argument(
        "--tone", choices=("clip", "reinhard"), default="clip", help="the tone curve it opens with"
    )
    view.add_argument(
        "--vmax", type=float, metavar="DE", help="top of the ΔE maps' colour bar (default 10)"
    )
    view.add_argument("--quiet", action="store_true", help="print nothing on success")
    add_object_options(view)
    view.set_defaults(func=cmd_view)


def cmd_view(args) -> int:
    from ..analysis.page import PageOptions, write_view_page
    from ..analysis.view_inputs import load_view
    from ..io.png import DELTA_E_RANGE
    from ..scene.camera import check_exposure

    if args.exposure is not None:
        check_exposure(args.exposure, "--exposure")
    options = PageOptions(
        args.exposure,
        args.tone,
        args.objects,
        args.exclude,
        DELTA_E_RANGE if args.vmax is None else args.vmax,
    )
    outputs = OutputSet([(r, "render") for r in args.renders])
    outputs.file(args.out, "--out", (".html", ".htm"))
    with outputs:
        inputs = load_view(args.renders)
        for render in inputs.renders:  # every file read is an input, never replaced
            for image in render.images.values():
                outputs.input(image.source, "render")
            if render.cube is not None:
                outputs.input(render.cube.source, "spectral EXR")
        summary = write_view_page(args.out, inputs, options)
    if not args.quiet:
        for note in summary.notes:
            print(f"note: {note}")
        print(f"wrote {summary.path} ({summary.bytes / 1e6:.1f} MB)")
    return 0
