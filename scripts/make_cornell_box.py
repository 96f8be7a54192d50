"""Write the example scene ``cornell_box`` from the published Cornell box data.

Reads ``../shared/data/cornell-box/`` (geometry in mm, measured spectra) and writes
``spectra/cornell/{white,red,green,light}.csv`` (their source lines kept) and
``spectral/scenes/cornell_box_PART.obj`` (floor, ceiling, walls, blocks) in metres (the
quads as published, two triangles each: they are not exact rectangles). The light, an
exact rectangle, is written in the scene itself, 0.05 mm below the ceiling as renderers
do.

    python scripts/make_cornell_box.py [DATA_DIR]
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def main(data: Path) -> None:
    geometry = json.loads((data / "geometry.json").read_text())
    for name in ("white", "red", "green", "light"):
        shutil.copyfile(data / f"{name}.csv", REPO / "spectra" / "cornell" / f"{name}.csv")
    for part, quads in geometry["quads"].items():
        if part == "light":
            continue
        material = geometry["materials"][part]
        quads = quads if isinstance(quads[0][0], list) else [quads]
        lines = [
            f"# Cornell box {part} ({material}), metres (Cornell 'Cornell Box Data', mm / 1000)"
        ]
        faces = []
        for q, quad in enumerate(quads):
            for x, y, z in quad:
                lines.append(f"v {x / 1000:.6f} {y / 1000:.6f} {z / 1000:.6f}")
            base = 4 * q + 1
            faces += [f"f {base} {base + 1} {base + 2}", f"f {base} {base + 2} {base + 3}"]
        path = REPO / "spectral" / "scenes" / f"cornell_box_{part}.obj"
        path.write_text("\n".join(lines + faces) + "\n")
        print(f"wrote {path}")


if __name__ == "__main__":
    main(
        Path(sys.argv[1]) if len(sys.argv) > 1 else REPO.parent / "shared" / "data" / "cornell-box"
    )
