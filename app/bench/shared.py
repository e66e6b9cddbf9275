"""The shared-studio benchmark: one and two studio processes on one PostgreSQL database.

Each case serves the studio (REST only: no 3D studio, no simulation) from one or two processes
on a fresh database and sends them, from another process, 8 client threads x 200 mixed requests
at once. Per round of 4, a client generates on a skill all clients share (100 steps, 5
samples), moves the via-point of a skill it writes with one other client (through the other
studio process when there are two), generates on that skill and reads its via-points.

Lost writes: every acknowledged via-point change is one undo revision, so a skill's revision
after the load must equal the changes acknowledged on it; the difference, summed, is printed
(and must be 0). Stale reads: skills whose via-points or trajectory differ between the two
processes after the load. An SQLite file served by one process is the baseline. The database
is a throwaway cluster of Debian's PostgreSQL (:mod:`app.bench.cluster`).
"""

from __future__ import annotations

import multiprocessing
import tempfile
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import ExitStack, contextmanager
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from rich import box
from rich.table import Table

from app.bench.clients import run_together
from app.bench.cluster import INSTALL_HINT, Cluster, binaries
from app.bench.load import load_average
from app.bench.output import console as bench_console
from app.main import free_port, serve_in_thread
from app.settings import Settings

THREADS, REQUESTS = 8, 200


def _serve(db: str, port: int, started: Any, stop: Any) -> None:
    """Child process: the studio's REST API on ``port`` until ``stop`` is set."""
    settings = Settings(port=port, viser_port=None, db=db, seed_examples=False, simulate=False)
    with serve_in_thread(settings, announce=lambda _banner: None):
        started.set()
        stop.wait()


@contextmanager
def studios(db: str, count: int) -> Iterator[list[str]]:
    """``count`` studio processes on ``db``; yields their REST base URLs."""
    context = multiprocessing.get_context("spawn")
    stop = context.Event()
    processes, urls = [], []
    try:
        for _ in range(count):
            port, started = free_port(), context.Event()
            process = context.Process(target=_serve, args=(db, port, started, stop), daemon=True)
            process.start()
            processes.append(process)
            if not started.wait(120):
                raise RuntimeError(f"a studio process on {db} did not start within 120 s")
            urls.append(f"http://127.0.0.1:{port}")
        yield urls
    finally:
        stop.set()
        for process in processes:
            process.join(30)


def _fitted_skill(client: httpx.Client, name: str) -> int:
    """A fitted 2-D position skill."""
    t = np.linspace(0.0, 1.0, 50)
    demo = {"name": "demo", "times": t.tolist(), "values": np.column_stack([t, np.sin(np.pi * t)]).tolist()}
    config = {"kind": "position", "n_dims": 2, "n_kernels": 10, "elementary": "minjerk"}
    skill = client.post("/api/skills", json={"name": name, "config": config}).raise_for_status().json()
    body = {"demonstrations": [demo]}
    client.post(f"/api/skills/{skill['id']}/demonstrations", json=body).raise_for_status()
    client.post(f"/api/skills/{skill['id']}/fit").raise_for_status()
    return int(skill["id"])


def mixed_load(
    urls: list[str], shared: int, written: list[int], threads: int, requests: int
) -> tuple[np.ndarray, dict[int, int], int]:
    """``threads`` clients sending ``requests`` mixed requests each at once (see the module).

    Client ``i`` talks to ``urls[i % len(urls)]`` and writes ``written[i // 2]``.

    Returns:
        The (threads * requests,) latencies in [ms], the via-point changes acknowledged (201) per
        written skill, and the changes refused as contended (409).
    """
    latencies: list[list[float]] = [[] for _ in range(threads)]
    acknowledged = dict.fromkeys(written, 0)
    refused = [0]
    lock = threading.Lock()

    def send(client: httpx.Client, i: int, k: int) -> float:
        skill, step = written[i // 2], k % 4
        start = time.perf_counter()
        if step == 0:
            body = {"n_steps": 100, "n_samples": 5, "seed": i * requests + k}
            response = client.post(f"/api/skills/{shared}/generate", json=body)
        elif step == 1:
            point = {"phase": 0.5, "position": [0.5, 1.0 + 0.01 * (k % 17) + 0.001 * i]}
            response = client.post(f"/api/skills/{skill}/via-points", json=point)
        elif step == 2:
            response = client.post(f"/api/skills/{skill}/generate", json={"n_steps": 100})
        else:
            response = client.get(f"/api/skills/{skill}/via-points")
        elapsed = 1e3 * (time.perf_counter() - start)
        if step == 1 and response.status_code in (201, 409):
            with lock:
                if response.status_code == 201:
                    acknowledged[skill] += 1
                else:
                    refused[0] += 1
        else:
            response.raise_for_status()
        return elapsed

    def work(i: int, barrier: threading.Barrier) -> None:
        with httpx.Client(base_url=urls[i % len(urls)], timeout=120) as client:
            barrier.wait()
            latencies[i] = [send(client, i, k) for k in range(requests)]

    run_together(threads, work, "client(s) of the load")
    return np.concatenate([np.array(t) for t in latencies]), acknowledged, refused[0]


def _seen(url: str, skill: int) -> tuple[Any, ...]:
    """What one studio process serves of a skill: its revision, via-points and mean trajectory."""
    with httpx.Client(base_url=url, timeout=60) as client:
        revision = client.get(f"/api/skills/{skill}").raise_for_status().json()["revision"]
        points = client.get(f"/api/skills/{skill}/via-points").raise_for_status().json()
        mean = client.post(f"/api/skills/{skill}/generate", json={"n_steps": 20}).raise_for_status().json()
        return revision, points, mean["mean"]


def measure(db: str, processes: int, threads: int = THREADS, requests: int = REQUESTS) -> dict[str, float]:
    """One case: the load on ``processes`` studio processes of a fresh database ``db``."""
    with studios(db, processes) as urls:
        with httpx.Client(base_url=urls[0], timeout=60) as client:
            shared = _fitted_skill(client, "shared")
            written = [_fitted_skill(client, f"written {j}") for j in range((threads + 1) // 2)]
        context = multiprocessing.get_context("spawn")
        start = time.perf_counter()
        with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
            load = pool.submit(mixed_load, urls, shared, written, threads, requests)
            latencies, acknowledged, refused = load.result()
        seconds = time.perf_counter() - start
        seen = {skill: [_seen(url, skill) for url in urls] for skill in written}
    lost = sum(acknowledged[skill] - seen[skill][0][0] for skill in written)
    stale = sum(any(view != views[0] for view in views) for views in seen.values())
    return {
        "p50 ms": float(np.median(latencies)),
        "p99 ms": float(np.percentile(latencies, 99)),
        "requests/s": len(latencies) / seconds,
        "writes acknowledged": float(sum(acknowledged.values())),
        "writes refused (409)": float(refused),
        "lost writes": float(lost),
        "stale skills": float(stale),
    }


def run(repeats: int = 15, quick: bool = False) -> dict[str, dict[str, float]]:
    """Measure SQLite with one process and PostgreSQL with one and two; prints the table.

    ``repeats`` is unused (each case is one load of 8 x 200 requests; 8 x 20 when ``quick``).

    Raises:
        RuntimeError: If PostgreSQL's server binaries are not installed.
    """
    bin_dir = binaries()
    if bin_dir is None:
        raise RuntimeError(INSTALL_HINT)
    requests = 20 if quick else REQUESTS
    console = bench_console()
    console.print(f"at the start: {load_average()}")
    results: dict[str, dict[str, float]] = {}
    with ExitStack() as stack:
        directory = Path(stack.enter_context(tempfile.TemporaryDirectory()))
        cluster = Cluster(bin_dir)
        stack.callback(cluster.stop)
        results["SQLite, 1 process"] = measure(str(directory / "bench.sqlite3"), 1, requests=requests)
        results["PostgreSQL, 1 process"] = measure(cluster.create(), 1, requests=requests)
        results["PostgreSQL, 2 processes"] = measure(cluster.create(), 2, requests=requests)
    table = Table(
        title=f"vmp-studio bench shared ({THREADS} clients x {requests} mixed requests)", box=box.SIMPLE
    )
    for column in ("figure", *results):
        table.add_column(column, justify="left" if column == "figure" else "right")
    for figure in results["SQLite, 1 process"]:
        table.add_row(figure, *(f"{r[figure]:.3g}" for r in results.values()))
    console.print(table)
    console.print(f"at the end: {load_average()}")
    console.print(
        "latencies over all requests as the clients observe them (loopback, keep-alive); per round of 4: "
        "generate with 5 samples on a shared skill, a via-point change on a skill two clients write (through "
        "different processes when there are two), generate and via-point read on it. lost writes = changes "
        "acknowledged - revisions stored; stale skills = skills the processes serve differently afterwards."
    )
    return results
