"""Progressive passes on a Dask cluster against one process: samples per second, the cost
of a pass sent to a worker, and the image bit for bit.

The Cornell box (path integrator, both models) at ``--resolution`` (default 256×256) and
``--samples`` per pixel (default 64) in passes of ``--pass-samples`` (default 8), rendered
by :func:`spectral.renderer.progressive.render_progressive`:

- in this process (the path kernel on every core);
- on a ``distributed.LocalCluster`` of ``--workers`` worker processes (default 2) with one
  thread each, through ``scheduler=`` as ``render --scheduler`` does (the scene sent once;
  one pass in flight per worker), after every worker has loaded the kernels (``spectral
  compile --scheduler`` does the same for a real cluster).

Printed: wall seconds and camera samples per second of each, their ratio, the cost per pass
of the cluster (its wall time less this process's, over the passes), and whether the two
images are equal bit for bit (the passes are seeded by their index and summed in pass
order, wherever they ran). Each is the best of ``--repeat`` interleaved rounds.

    .venv/bin/python scripts/bench_dask.py [--resolution WxH] [--samples N]
        [--pass-samples K] [--workers N] [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import sys
import time

os.environ.setdefault("COLOUR_SCIENCE__FILTER_USAGE_WARNINGS", "1")

import numpy as np

import spectral as sp
from spectral.renderer.progressive import render_progressive

MODELS = ("spectral", "rgb")


def render(scene: sp.Scene, camera, pass_samples: int, scheduler=None):
    """One progressive render; its wall seconds and result."""
    t0 = time.perf_counter()
    state = render_progressive(scene, MODELS, None, False, camera, progress=False,
                               pass_samples=pass_samples, scheduler=scheduler)  # fmt: skip
    return time.perf_counter() - t0, state


def warm_worker() -> bool:
    """Run on each worker: load the path kernels (a tiny render) so timing starts warm."""
    import spectral as sp

    scene = sp.load_scene(sp.example_scene_path("cornell_box"))
    camera = scene.camera.with_resolution(8, 8)
    sp.render(scene, ("spectral", "rgb"), camera=camera, progress=False)
    return True


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--resolution", default="256x256", metavar="WxH")
    parser.add_argument("--samples", type=int, default=64, metavar="N")
    parser.add_argument("--pass-samples", type=int, default=8, metavar="K")
    parser.add_argument("--workers", type=int, default=2, metavar="N")
    parser.add_argument("--repeat", type=int, default=2, metavar="N")
    args = parser.parse_args(argv)
    try:
        import distributed
    except ImportError:
        print("Dask distributed is not installed (pip install '.[test]'): nothing to time")
        return 0
    width, height = (int(v) for v in args.resolution.lower().split("x"))
    scene = sp.load_scene(sp.example_scene_path("cornell_box"))
    camera = scene.camera.with_resolution(width, height).with_samples(args.samples)
    samples = width * height * args.samples
    passes = -(-args.samples // args.pass_samples)
    print(
        f"Dask passes benchmark, {time.strftime('%Y-%m-%d')}: {os.cpu_count()} CPUs, load "
        f"average {' '.join(f'{v:.2f}' for v in os.getloadavg())}; cornell_box "
        f"{width}x{height}, {args.samples} spp in {passes} passes of {args.pass_samples}, "
        f"both models; best of {args.repeat} interleaved rounds"
    )
    render(scene, camera.with_resolution(8, 8).with_samples(2), 1)  # kernels loaded here
    with distributed.LocalCluster(
        n_workers=args.workers, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster, distributed.Client(cluster) as client:  # fmt: skip
        client.run(warm_worker)
        local_times, dask_times = [], []
        for _ in range(args.repeat):
            seconds, local = render(scene, camera, args.pass_samples)
            local_times.append(seconds)
            seconds, remote = render(scene, camera, args.pass_samples, cluster.scheduler_address)
            dask_times.append(seconds)
    local_s, dask_s = min(local_times), min(dask_times)
    same = all(np.array_equal(local.result.images[m], remote.result.images[m]) for m in MODELS)
    print(f"\n{'':<36} {'wall s':>7} {'samples/s':>11}")
    print(f"{'one process (every core)':<36} {local_s:7.2f} {samples / local_s:11,.0f}")
    label = f"LocalCluster, {args.workers} workers x 1 thread"
    print(f"{label:<36} {dask_s:7.2f} {samples / dask_s:11,.0f}")
    print(
        f"\ncluster / one process: samples/s {local_s / dask_s:.2f} x; cost per pass "
        f"{(dask_s - local_s) / passes * 1e3:+.0f} ms ({passes} passes)"
    )
    print(f"images equal bit for bit: {'yes' if same else 'NO'}")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
