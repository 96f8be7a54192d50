"""Write spectra/<metal>.csv: normal-incidence reflectance from complex refractive index data.

R(λ) = ((n - 1)² + k²) / ((n + 1)² + k²) at each tabulated wavelength, from the n, k tables in
../shared/data/metals (pbrt-v4's tables; see that folder's README for their sources).

    python scripts/make_metal_spectra.py [DATA_DIR]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

METALS = {"Au": "gold", "Ag": "silver", "Cu": "copper", "Al": "aluminium", "CuZn": "brass"}


def main() -> None:
    root = Path(__file__).resolve().parent.parent
    data = Path(sys.argv[1]) if len(sys.argv) > 1 else root.parent / "shared" / "data" / "metals"
    for symbol, name in METALS.items():
        source = data / f"{symbol}.csv"
        table = np.genfromtxt(source, delimiter=",", skip_header=1, names=True)
        n, k = table["n"], table["k"]
        reflectance = ((n - 1) ** 2 + k**2) / ((n + 1) ** 2 + k**2)
        lines = [
            f"# {name} ({symbol}): normal-incidence reflectance ((n-1)^2+k^2)/((n+1)^2+k^2) "
            f"from the complex refractive index table pbrt-v4 ships (metal-{symbol}-eta/k; "
            "Palik via Luxpop for Ag/Al/Au/Cu, Querry 1985 for CuZn); "
            "written by scripts/make_metal_spectra.py",
            "wavelength_nm,reflectance",
            *(f"{w:.6f},{r:.6f}" for w, r in zip(table["wavelength_nm"], reflectance, strict=True)),
        ]
        (root / "spectra" / f"{name}.csv").write_text("\n".join(lines) + "\n")
        print(f"wrote spectra/{name}.csv ({len(reflectance)} samples)")


if __name__ == "__main__":
    main()
