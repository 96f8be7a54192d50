"""Parallel sweeps: local processes and a local Dask cluster give the serial results."""

from __future__ import annotations

import numpy as np
import pytest

from spectral.sweep import run_sweep


def patch_luminance(patch: int) -> float:
    """A small real job: Y of a ColorChecker patch under D65 (module-level, so picklable)."""
    import spectral as sp

    return float(sp.spectrum_to_xyz(sp.resolve(f"colorchecker:{patch}"))[1])


def test_local_processes_keep_the_order_of_items():
    patches = [19, 1, 24, 13, 7]
    serial = [patch_luminance(p) for p in patches]
    assert run_sweep(patch_luminance, patches, workers=2, progress=False) == serial
    assert run_sweep(patch_luminance, patches, workers=1, progress=False) == serial
    assert serial[0] > 0.8 > serial[2]  # white patch is bright, black patch dark


def test_a_sweep_on_a_local_dask_cluster(dask_scheduler):
    patches = [1, 2, 2, 3]  # equal items must still be separate tasks
    serial = [patch_luminance(p) for p in patches]
    results = run_sweep(patch_luminance, patches, scheduler=dask_scheduler, progress=False)
    np.testing.assert_allclose(results, serial, rtol=0, atol=0)


def test_an_unreachable_scheduler_is_a_clear_error(monkeypatch):
    pytest.importorskip("distributed")
    from spectral.errors import SpectralError

    # Nothing listens on port 9: refused connections are retried until the timeout.
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "0.2")
    with pytest.raises(SpectralError, match=r"cannot reach a Dask scheduler within 0\.2 s"):
        run_sweep(patch_luminance, [1], scheduler="tcp://127.0.0.1:9", progress=False)
