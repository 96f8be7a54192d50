"""Every example scene, integrator and model renders the images it rendered before the
renderer's restructuring (stored by ``tests/golden_renders.py``), on numpy and on the
compiled kernels.

The images are float32: where a change keeps the arithmetic order they are equal bit for
bit; a case whose order changed on purpose is listed in ``ULPS`` with the float32 units in
the last place it may move (1 ulp is about 6e-8 relative, the rounding of a float64 value
that moved by 1e-12)."""

from __future__ import annotations

import numpy as np
import pytest
from golden_renders import BACKENDS, CASES, STORE, backend, render_case

ULPS: dict[str, int] = {}
"""Case name → the float32 ulps its arrays may differ by (absent: bit for bit)."""


@pytest.fixture(scope="module")
def stored():
    with np.load(STORE) as data:
        return {key: data[key] for key in data.files}


@pytest.mark.parametrize("name", BACKENDS)
@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_example_scene_renders_as_stored(stored, case, name):
    with backend(name):
        arrays = render_case(case)
    prefix = f"{name}/{case.name}/"
    assert sorted(arrays) == sorted(k[len(prefix) :] for k in stored if k.startswith(prefix))
    for key, value in arrays.items():
        want = stored[prefix + key]
        assert value.dtype == want.dtype and value.shape == want.shape, key
        if case.name in ULPS and value.dtype.kind == "f":
            np.testing.assert_array_max_ulp(value, want, maxulp=ULPS[case.name])
        else:
            np.testing.assert_array_equal(value, want, err_msg=f"{case.name}: {key}")
