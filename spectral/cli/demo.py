"""``spectral demo``: the ColorChecker scene under D65 and F11, both models, compared."""

from __future__ import annotations

import time
from pathlib import Path

from ..errors import SpectralError
from ..files import OutputSet
from .options import add_display_options, add_object_options, display_options, parse_resolution


def add_parser(sub) -> None:
    """Add the ``demo`` command to the subcommands ``sub``."""
    demo = sub.add_parser(
        "demo",
        help="render the ColorChecker scene under D65 and F11 with both models and compare",
    )
    demo.add_argument(
        "--out",
        type=Path,
        default=Path("spectral-demo"),
        help="output folder (default: ./spectral-demo)",
    )
    demo.add_argument(
        "--resolution",
        type=parse_resolution,
        metavar="WxH",
        help="pixels of the two ColorChecker renders (default 640x480); the Cornell box "
        "(path-traced, 16 paths per pixel) keeps its share of the pixels: 128x128 at "
        "640x480, side 128·√(W·H / (640·480)) otherwise, at least 16; fewer pixels never "
        "take longer",
    )
    demo.add_argument(
        "--vertices",
        type=int,
        metavar="N",
        help="run the vertex demo instead: N shaded vertices per patch",
    )
    demo.add_argument("--quiet", action="store_true", help="no progress bar")
    add_object_options(demo)
    add_display_options(demo)
    demo.set_defaults(func=cmd_demo)


def cmd_demo(args) -> int:
    from ..demo import image_demo, vertex_demo

    started = time.perf_counter()
    if args.vertices is not None and args.vertices < 1:
        raise SpectralError(f"--vertices {args.vertices}: expected at least 1 vertex per patch")
    if args.vertices is not None and (args.objects or args.exclude):
        raise SpectralError("--objects/--exclude choose objects of the image demo, not --vertices")
    # One output set: every file appears at the end, or none (and no empty folder).
    with OutputSet() as outputs:
        outputs.folder(args.out, "--out")
        if args.vertices is not None:
            vertex_demo(out_dir=args.out, vertices_per_patch=args.vertices)
        else:
            image_demo(
                args.out,
                args.resolution,
                progress=False if args.quiet else None,
                objects=args.objects,
                exclude=args.exclude,
                display=display_options(args),
            )
    print(f"demo finished in {time.perf_counter() - started:.1f} s")
    return 0
