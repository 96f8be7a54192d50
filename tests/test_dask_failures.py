"""Hostile and failing Dask clusters: a server that says nothing or sends junk ends the
command within the timeout with a located exit 2 (no traceback, no allocation of a length
read off the wire); a scheduler or the last worker lost mid-render, or a pass that fails on
a worker, is an exit 2 that says which passes were complete and what was kept."""

from __future__ import annotations

import contextlib
import socket
import struct
import threading
import time
import tracemalloc
from collections.abc import Callable, Iterator

import msgpack
import numpy as np
import pytest
from conftest import run_cli, run_module
from test_progressive import SCENE

import spectral.renderer.progressive as progressive
from spectral.errors import SpectralError
from spectral.io.exr import read_exr
from spectral.sweep import ClusterError, check_scheduler, dask_client, dask_timeout, run_sweep

distributed = pytest.importorskip("distributed")


@contextlib.contextmanager
def server(reply: Callable[[socket.socket], None]) -> Iterator[str]:
    """``tcp://127.0.0.1:PORT`` of a TCP server that calls ``reply(connection)`` on each
    connection it accepts, then holds it open, saying nothing more, until the block ends."""
    listener = socket.create_server(("127.0.0.1", 0))
    listener.settimeout(0.05)
    held, stop = [], threading.Event()

    def serve() -> None:
        while not stop.is_set():
            try:
                connection, _ = listener.accept()
            except TimeoutError:
                continue
            held.append(connection)
            with contextlib.suppress(OSError):
                reply(connection)

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    finally:
        stop.set()
        thread.join()
        listener.close()
        for connection in held:
            connection.close()


def within(seconds: float, func: Callable[[], object]) -> BaseException | None:
    """The exception ``func()`` raised (None if none), failing the test instead of hanging
    when it takes more than ``seconds``."""
    outcome: list[BaseException] = []

    def run() -> None:
        try:
            func()
        except BaseException as exc:
            outcome.append(exc)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(seconds)
    assert not thread.is_alive(), f"still waiting after {seconds} s"
    return outcome[0] if outcome else None


def connect(address: str) -> None:
    with dask_client(address):
        pass


def say_nothing(connection: socket.socket) -> None:
    pass


def frames(*payloads: bytes) -> bytes:
    """A Dask message on the wire: its length, a count of frames, their lengths, the frames."""
    body = struct.pack(f"Q{len(payloads)}Q", len(payloads), *map(len, payloads))
    body += b"".join(payloads)
    return struct.pack("Q", len(body)) + body


@pytest.fixture
def scene_file(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text(SCENE)
    return path


# --- connecting: bounded in time, junk refused before it is read as a length --------------


def test_the_timeout_is_ten_seconds_unless_the_environment_says_otherwise(monkeypatch):
    monkeypatch.delenv("SPECTRAL_DASK_TIMEOUT", raising=False)
    assert dask_timeout() == 10.0
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "2.5")
    assert dask_timeout() == 2.5
    for bad in ("0", "-1", "soon", "nan", "inf"):
        monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", bad)
        with pytest.raises(SpectralError, match=f"SPECTRAL_DASK_TIMEOUT='{bad}': expected a"):
            dask_timeout()


def test_a_server_that_says_nothing_is_given_up_after_the_timeout():
    with server(say_nothing) as address:
        began = time.monotonic()
        error = within(10, lambda: check_scheduler(address, 0.5))
        took = time.monotonic() - began
    assert isinstance(error, ClusterError)
    assert str(error).startswith(f"--scheduler {address}: no Dask scheduler answered within 0.5 s")
    assert 0.5 <= took < 2.0


def test_the_command_exits_2_within_the_timeout_when_the_server_says_nothing(
    monkeypatch, scene_file, tmp_path
):
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "1")
    with server(say_nothing) as address:
        done = run_module("render", scene_file, "--out", tmp_path / "x.exr", "--scheduler",
                          address, cwd=tmp_path, timeout=60)  # fmt: skip
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip() == (
        f"spectral: error: --scheduler {address}: no Dask scheduler answered within 1 s (is "
        "it the scheduler's port, 8786 by default? SPECTRAL_DASK_TIMEOUT sets the wait); "
        "nothing was written"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


JUNK = {
    "random bytes": (np.random.default_rng(7).bytes(4096), "its first message claims"),
    "an EiB length": (struct.pack("Q", 2**62) + b"x" * 64,
                      "its first message claims 4611686018427387904 bytes"),
    "an HTTP reply": (b"HTTP/1.1 400 Bad Request\r\n\r\n", "its first message claims"),
    "a frame count beyond the message": (struct.pack("QQ", 16, 2**40) + b"y" * 8,
                                         "its first message is not a Dask handshake"),
    "msgpack that is not a mapping": (frames(msgpack.packb([1, 2, 3])),
                                      "its first message is not a Dask handshake"),
    "a closed connection": (None, "the server closed the connection without a Dask handshake"),
}  # fmt: skip


@pytest.mark.parametrize("junk", JUNK, ids=list(JUNK))
def test_junk_from_the_server_is_a_located_error(monkeypatch, junk):
    data, expected = JUNK[junk]

    def reply(connection: socket.socket) -> None:
        if data is None:
            connection.shutdown(socket.SHUT_RDWR)
        else:
            connection.sendall(data)

    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "2")
    with server(reply) as address:
        error = within(10, lambda: connect(address))
    assert isinstance(error, ClusterError)
    assert str(error).startswith(f"--scheduler {address}: not a Dask scheduler: {expected}")


def test_a_length_of_four_gib_off_the_wire_is_never_allocated(monkeypatch):
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "2")
    with server(lambda c: c.sendall(struct.pack("Q", 2**32))) as address:
        tracemalloc.start()  # numpy's buffers are traced too
        try:
            error = within(10, lambda: connect(address))
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
    assert "its first message claims 4294967296 bytes (a Dask handshake has at most 65536)" in (
        str(error)
    )
    assert peak < 2**20


def test_compile_reaches_the_cluster_before_it_compiles_anything(monkeypatch, tmp_path):
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "0.5")
    done = []
    with server(say_nothing) as address:

        def run() -> None:
            done.append(run_cli("compile", "--scheduler", address, cwd=tmp_path))

        assert within(30, run) is None
    assert done[0].returncode == 2
    assert done[0].stderr.strip() == (
        f"spectral: error: --scheduler {address}: no Dask scheduler answered within 0.5 s (is "
        "it the scheduler's port, 8786 by default? SPECTRAL_DASK_TIMEOUT sets the wait)"
    )
    assert done[0].stdout == ""  # no group was compiled


def test_a_real_scheduler_passes_the_check(dask_scheduler):
    check_scheduler(dask_scheduler, 5.0)  # a LocalCluster's handshake: no error


def test_a_sweep_on_a_cluster_without_workers_is_an_error_not_a_hang(monkeypatch):
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "0.3")
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=":0") as cl:
        error = within(30, lambda: run_sweep(abs, [1, -2], scheduler=cl.scheduler_address))
    assert isinstance(error, ClusterError)
    assert f"--scheduler {cl.scheduler_address}: no Dask worker joined within 0.3 s" in str(error)


# --- failures under work: what was complete, and what was kept ----------------------------


@pytest.fixture
def cluster():
    """An in-process cluster of one worker that a test may break."""
    with distributed.LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    ) as local:
        yield local


def after_pass(monkeypatch, n: int, action: Callable[[], None]) -> None:
    """Call ``action()`` as the render sums pass ``n`` (before that pass is written)."""
    made = []
    real = progressive._result

    def result(*args):
        made.append(1)
        if len(made) == n + 1:  # the first call is the empty film's
            action()
        return real(*args)

    monkeypatch.setattr(progressive, "_result", result)


def render_in_passes(scene_file, tmp_path, address, *more):
    args = ("render", scene_file, "--out", tmp_path / "x.exr", "--samples", "4",
            "--pass-samples", "1", "--scheduler", address, *more)  # fmt: skip
    done = []
    assert within(60, lambda: done.append(run_cli(*args, cwd=tmp_path))) is None
    return done[0]


def test_a_scheduler_lost_mid_render_keeps_the_last_written_pass(
    monkeypatch, scene_file, tmp_path, cluster
):
    # 2 s: enough to connect on a loaded machine; the loss is seen by the 0.5 s watch.
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "2")
    address = cluster.scheduler_address
    after_pass(monkeypatch, 2, cluster.close)
    done = render_in_passes(scene_file, tmp_path, address, "--write-passes")
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1] == (
        f"spectral: error: --scheduler {address}: the connection to the Dask scheduler was "
        "lost, during pass 3; passes 1–2 (2 samples per pixel) were complete; kept "
        f"{tmp_path / 'x.exr'}: pass 2's estimate (--write-passes)"
    )
    assert "Traceback" not in done.stderr and "CancelledError" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml", "x.exr"]
    # The kept file is the two-pass image, as a render of those two passes alone makes it.
    monkeypatch.undo()
    two = run_cli("render", scene_file, "--out", tmp_path / "two.exr", "--samples", "2",
                  "--pass-samples", "1", cwd=tmp_path)  # fmt: skip
    assert two.returncode == 0, two.stderr
    kept, expected = read_exr(tmp_path / "x.exr"), read_exr(tmp_path / "two.exr")
    np.testing.assert_array_equal(kept.rgb, expected.rgb)


def test_the_last_worker_lost_mid_render_writes_nothing_without_write_passes(
    monkeypatch, scene_file, tmp_path, cluster
):
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "2")
    address = cluster.scheduler_address

    def lose_the_worker():
        for worker in list(cluster.workers.values()):
            cluster.sync(worker.close)

    after_pass(monkeypatch, 1, lose_the_worker)
    done = render_in_passes(scene_file, tmp_path, address)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1] == (
        f"spectral: error: --scheduler {address}: a Dask worker that held the work's data "
        "left (lost dependencies), during pass 2; pass 1 (1 sample per pixel) was complete; "
        "nothing was written (--write-passes keeps every complete pass)"
    )
    assert "Traceback" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_a_pass_that_fails_on_a_worker_is_a_located_error(
    monkeypatch, scene_file, tmp_path, cluster
):
    real = progressive.render_samples

    def out_of_memory(setup, camera, models, keep, start, stop):
        if start >= 1:  # the second pass: the worker runs out of memory
            raise MemoryError("Unable to allocate 3.2 GiB")
        return real(setup, camera, models, keep, start, stop)

    monkeypatch.setattr(progressive, "render_samples", out_of_memory)
    done = render_in_passes(scene_file, tmp_path, cluster.scheduler_address)
    assert done.returncode == 2
    assert done.stderr.strip().splitlines()[-1] == (
        f"spectral: error: --scheduler {cluster.scheduler_address}: a task failed on a Dask "
        "worker: MemoryError: Unable to allocate 3.2 GiB, during pass 2; pass 1 (1 sample "
        "per pixel) was complete; nothing was written (--write-passes keeps every complete "
        "pass)"
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def test_a_scheduler_lost_mid_sweep_is_a_cluster_error(monkeypatch, cluster):
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "0.5")
    address = cluster.scheduler_address
    closing = threading.Timer(0.5, cluster.close)  # a sweep of 8 × 0.4 s on one thread
    closing.start()
    try:
        error = within(30, lambda: run_sweep(pause, [0.4] * 8, scheduler=address))
    finally:
        closing.join()
    assert isinstance(error, ClusterError)
    assert str(error) == f"--scheduler {address}: the connection to the Dask scheduler was lost"


def pause(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def test_the_last_worker_lost_mid_sweep_is_an_error_after_the_timeout(monkeypatch, cluster):
    monkeypatch.setenv("SPECTRAL_DASK_TIMEOUT", "0.5")
    address = cluster.scheduler_address
    (worker,) = cluster.workers.values()
    closing = threading.Timer(0.5, lambda: cluster.sync(worker.close))
    closing.start()
    try:
        began = time.monotonic()
        error = within(30, lambda: run_sweep(pause, [0.4] * 8, scheduler=address))
        took = time.monotonic() - began
    finally:
        closing.join()
    assert isinstance(error, ClusterError)
    assert str(error) == (
        f"--scheduler {address}: every Dask worker left and none joined within 0.5 s"
    )
    assert took < 3.2  # well before the 8 × 0.4 s the sweep needs
