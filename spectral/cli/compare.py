"""``spectral compare``: the colour difference of two renders."""

from __future__ import annotations

from pathlib import Path

from ..files import OutputSet, json_text
from .options import add_display_options, add_object_options, display_options


def add_parser(sub) -> None:
    """Add the ``compare`` command to the subcommands ``sub``."""
    compare = sub.add_parser("compare", help="colour difference of two renders (EXR)")
    compare.add_argument("a", type=Path, help="first render: RGB EXR or spectral EXR")
    compare.add_argument("b", type=Path, help="second render: RGB EXR or spectral EXR")
    compare.add_argument(
        "--out", type=Path, help="folder for difference.png, side_by_side.png and stats.json"
    )
    compare.add_argument(
        "--space",
        help="colour space of the comparison (default: the "
        "renders'); spectral EXRs are projected into it",
    )
    compare.add_argument(
        "--metric",
        choices=("de2000", "de76", "rmse"),
        default="de2000",
        help="ΔE 2000 (default) or ΔE 1976 in CIELAB under the space's white, or the RMSE "
        "of the linear values",
    )
    compare.add_argument(
        "--mask",
        type=Path,
        help="mask image (PNG/EXR): 0 is left out, each other value is a region with its own row",
    )
    compare.add_argument("--json", action="store_true", help="print the report as JSON")
    add_object_options(compare)
    add_display_options(compare)
    compare.set_defaults(func=cmd_compare)


def cmd_compare(args) -> int:
    from ..analysis.compare import METRIC_LABELS, REPORT_FILES, compare_renders, object_table

    display = display_options(args)
    outputs = OutputSet(
        [(args.a, "first render"), (args.b, "second render"), (args.mask, "--mask")]
    )
    if args.out:
        outputs.folder(args.out, "--out")
        for name in REPORT_FILES:
            outputs.file(args.out / name, "--out")
    with outputs:
        report = compare_renders(
            args.a,
            args.b,
            args.out,
            args.space,
            args.metric,
            args.mask,
            objects=args.objects,
            exclude=args.exclude,
            display=display,
        )
    if args.json:
        print(json_text(report, f"compare {args.a} {args.b}"))
        return 0
    s = report["stats"]
    w, h = report["size"]
    label = METRIC_LABELS[args.metric]
    print(
        f"{label} of {args.b} against {args.a}: {w}x{h}, {report['space']}, "
        f"over {report['statistics_over']}"
    )
    print(
        f"  mean {s['mean']:.3f}  median {s['median']:.3f}  p95 {s['p95']:.3f}  max {s['max']:.3f}"
    )
    print(
        f"  share above 1: {s['share_above_1']:.1%}  above 2: {s['share_above_2']:.1%}  "
        f"above 5: {s['share_above_5']:.1%}"
    )
    if report["delta_e_scale_rule"]:  # both renders are physical-flavour radiance
        print(f"  {report['delta_e_scale_rule']}")
    if report["regions"]:
        where = "stats.json" if args.out else "--json"
        what = "region" if args.mask else "object"
        for line in object_table({"": report["regions"]}, more=f"all rows: {where}", what=what):
            print(line)
    outside = report["far_outside_gamut"]
    if any(outside.values()):
        print(
            f"note: pixels far outside the {report['space']} gamut (a channel below −5 % of the "
            f"luminance): {outside['a']:.1%} of {args.a}, {outside['b']:.1%} of {args.b}; "
            "the figures mix them with grey of their luminance"
        )
    if args.out:
        print(f"figures: {report['display']}")
        print(f"wrote {args.out}/{', '.join(REPORT_FILES)}")
    return 0
