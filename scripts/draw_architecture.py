"""The package's layers and the imports between them, measured from the code, drawn as
``docs/figures/architecture.png`` (or ``--out``) and printed.

The layers are :data:`LAYERS`, from the ground up: a module may import from its own layer
or below. ``tests/test_layout.py`` holds the code to the same table (no cycles, no import
pointing up a layer); this script draws what it sees.

    .venv/bin/python scripts/draw_architecture.py [--out docs/figures/architecture.png]
"""

from __future__ import annotations

import argparse
import ast
import sys
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent

LAYERS = (
    ("_version", "errors", "units", "shipped_data", "progress", "files", "colour_science",
     "colour_tables", "rng", "rng_kernel", "warps", "warps_kernel", "backend", "memory",
     "sweep", "validate", "display_hooks"),
    ("optics",),
    ("spectra",),
    ("colorimetry",),
    ("sensor",),
    ("io",),
    ("scene",),
    ("rgbmodel", "rays"),
    ("renderer",),
    ("analysis",),
    ("outputs",),
    ("demo", "cli", "notebook", "__init__", "__main__"),
)  # fmt: skip
"""The package's rooms (top-level modules and folders) from the ground up. optics (indices
n + ik on nanometre arrays, Snell and Fresnel) needs no spectrum type, so it sits under
spectra, whose metal reflectances it makes."""


def room(module: str) -> str:
    """The room (top-level module or folder) of a dotted module name."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def typing_only(tree: ast.AST) -> set[int]:
    """ids of the nodes inside ``if TYPE_CHECKING:`` blocks (imports for type checkers,
    which never run)."""
    return {
        id(n)
        for node in ast.walk(tree)
        if isinstance(node, ast.If) and getattr(node.test, "id", "") == "TYPE_CHECKING"
        for n in ast.walk(node)
    }


def import_graph(root: Path = REPO) -> dict[tuple[str, str], bool]:
    """(importer, imported) → whether every such import is lazy (inside a function), over
    the package's modules, outside ``if TYPE_CHECKING:`` blocks."""
    modules = {}
    for path in (root / "spectral").rglob("*.py"):
        parts = list(path.relative_to(root).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        modules[".".join(parts)] = path
    graph: dict[tuple[str, str], bool] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        skipped = typing_only(tree)
        top = {id(n) for n in tree.body}
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        for node in ast.walk(tree):
            if id(node) in skipped:
                continue
            if isinstance(node, ast.ImportFrom):
                base = package[: len(package) - node.level + 1] if node.level else []
                target = ".".join(base + ([node.module] if node.module else []))
                found = [f"{target}.{a.name}" for a in node.names]
                found = [t for t in found if t in modules] or [target]
            elif isinstance(node, ast.Import):
                found = [a.name for a in node.names]
            else:
                continue
            for target in found:
                if target in modules and target != name:
                    key = (name, target)
                    graph[key] = graph.get(key, True) and id(node) not in top
    return graph


def room_edges(graph: dict[tuple[str, str], bool]) -> Counter:
    """Imports between rooms: (importing room, imported room) → module pairs."""
    return Counter((room(a), room(b)) for a, b in graph if room(a) != room(b))


def draw(out: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    edges = room_edges(import_graph())
    place = {}
    fig, ax = plt.subplots(figsize=(11, 7.5))
    for level, rooms in enumerate(LAYERS):
        per_row = 6 if level == 0 else len(rooms)  # the ground floor in two rows
        width = 10.0 / per_row
        for i, name in enumerate(rooms):
            x, y = 0.5 + width * (i % per_row + 0.5), level - 0.45 * (i // per_row)
            place[name] = (x, y)
            label = "spectral" if name == "__init__" else name
            box = {"boxstyle": "round,pad=0.3", "fc": "#dce8f5", "ec": "#4a6fa5"}
            ax.text(x, y, label, ha="center", va="center", fontsize=8.5, bbox=box)
    layer = {name: level for level, rooms in enumerate(LAYERS) for name in rooms}
    for (a, b), count in edges.items():
        if a not in place or b not in place or layer[b] == 0:  # all use the ground floor
            continue
        (x0, y0), (x1, y1) = place[a], place[b]
        up = layer[a] < layer[b]
        ax.annotate(
            "", xy=(x1, y1 + 0.18), xytext=(x0, y0 - 0.18),
            arrowprops={"arrowstyle": "->", "lw": 0.4 + 0.15 * min(count, 8),
                        "color": "#c0392b" if up else "#8899aa", "alpha": 0.6},
        )  # fmt: skip
    ax.set_xlim(0, 11)
    ax.set_ylim(-1.0, len(LAYERS) - 0.3)
    ax.set_axis_off()
    ax.set_title(
        "spectral: layers from the ground up; arrows are imports, thicker for more modules "
        "(red: pointing up; the ground floor, which every layer uses, has none drawn)",
        fontsize=9,
    )
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90, bbox_inches="tight")
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "figures" / "architecture.png")
    args = parser.parse_args(argv)
    graph = import_graph()
    layer = {name: level for level, rooms in enumerate(LAYERS) for name in rooms}
    up = [(a, b) for a, b in graph if layer.get(room(a), 0) < layer.get(room(b), 0)]
    print(f"{len(graph)} imports between {len({m for e in graph for m in e})} modules; "
          f"{len(room_edges(graph))} between rooms; {len(up)} pointing up a layer")  # fmt: skip
    for a, b in up:
        print(f"  up: {a} -> {b}")
    print(f"wrote {draw(args.out)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
