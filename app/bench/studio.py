"""The studio benchmark: drag-to-redraw time, REST generate latency and throughput, memory.

One real studio runs in this process (uvicorn with the FastAPI app in a thread, the viser 3D
studio, the live MuJoCo simulation in real time, the seeded example skills in a temporary SQLite
file). It measures

- drag: server-side time from a via-point drag event (a gizmo "update" on the selected task-space
  skill) to the re-planned mean line handed to viser for sending (``FrontEnd.drag_latencies``);
- generate: ``POST /api/skills/{id}/generate`` (100 steps, mean and std of 7-D poses) over
  loopback with a keep-alive client: latency p50/p99, then throughput with 4 client threads;
- mixed: 8 client threads of another process sending 200 requests each at once (generate,
  via-point edits, reads; :func:`mixed_load`): latency p50/p99 under concurrency, after each
  thread's first round on its new skill (its slowest reported apart);
- memory: resident set size of this process (the serve process: API, viser, sim, engine);

first with no 3D client, then with 8 websocket clients connected to viser from another process
(each receiving every scene update, as 8 browser tabs would). Medians and p99 are printed beside the targets; nothing
is asserted.
"""

from __future__ import annotations

import multiprocessing
import tempfile
import threading
import time
from collections.abc import Iterator
from concurrent.futures import ProcessPoolExecutor
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import psutil
import viser
from rich import box
from rich.table import Table
from websockets.sync.client import ClientConnection, connect

from app.bench.clients import run_together
from app.bench.load import load_average
from app.bench.output import console as bench_console
from app.main import free_port, serve_in_thread
from app.settings import Settings

DRAG_TARGET_MS, GENERATE_TARGET_MS, MIXED_TARGET_MS = 5.0, 2.0, 50.0
#: Client threads of the mixed load.
MIXED_THREADS = 8


def _read_clients(port: int, n: int, received: Any, stop: Any) -> None:
    """Child process: ``n`` websocket clients of viser, each reading every message in a thread."""
    clients = [
        connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"])  # type: ignore[list-item]
        for _ in range(n)
    ]

    def read(client: ClientConnection) -> None:
        try:
            for message in client:
                with received.get_lock():
                    received.value += len(message)
        except Exception:  # closed at the end
            return

    for client in clients:
        threading.Thread(target=read, args=(client,), daemon=True).start()
    stop.wait()
    for client in clients:
        client.close()


@contextmanager
def viser_clients(port: int, n: int) -> Iterator[Any]:
    """``n`` websocket clients of the 3D studio in another process (as browser tabs would be).

    Yields a shared counter (``.value``) of the bytes all clients have received so far.
    """
    context = multiprocessing.get_context("spawn")
    received, stop = context.Value("q", 0), context.Event()
    process = context.Process(target=_read_clients, args=(port, n, received, stop), daemon=True)
    process.start()
    deadline = time.monotonic() + 60
    while received.value == 0 and time.monotonic() < deadline:
        time.sleep(0.1)  # the initial scene reaches the clients
    time.sleep(1.0)
    try:
        yield received
    finally:
        stop.set()
        process.join(10)


def _drag_ms(app: Any, n: int) -> np.ndarray:
    front, studio = app.state.front, app.state.studio
    skill_id = studio.simulation().skill_id
    pose = studio.skills.mean(skill_id, [0.5])[0]
    front.drag_latencies.clear()
    for k in range(n):
        offset = 0.05 * np.sin(2 * np.pi * k / n)
        front.on_drag(skill_id, 0.5, pose[:3] + np.array([0.0, offset, offset]), pose[3:], "update")
    front.on_drag(skill_id, 0.5, pose[:3], pose[3:], "end")
    return 1e3 * np.array(front.drag_latencies[-n:])


def _generate_ms(url: str, skill_id: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Client-observed and server-side (``Server-Timing``) times in [ms] of ``n`` calls."""
    client_ms, server_ms = [], []
    with httpx.Client(base_url=url, timeout=30) as client:
        body = {"n_steps": 100}
        client.post(f"/api/skills/{skill_id}/generate", json=body).raise_for_status()
        for _ in range(n):
            start = time.perf_counter()
            response = client.post(f"/api/skills/{skill_id}/generate", json=body)
            client_ms.append(1e3 * (time.perf_counter() - start))
            response.raise_for_status()
            server_ms.append(float(response.headers["server-timing"].split("dur=")[1]))
    return np.array(client_ms), np.array(server_ms)


def _throughput(url: str, skill_id: int, seconds: float, threads: int = 4) -> float:
    counts = [0] * threads
    stop = time.monotonic() + seconds

    def work(i: int) -> None:
        with httpx.Client(base_url=url, timeout=30) as client:
            while time.monotonic() < stop:
                client.post(f"/api/skills/{skill_id}/generate", json={"n_steps": 100}).raise_for_status()
                counts[i] += 1

    pool = [threading.Thread(target=work, args=(i,)) for i in range(threads)]
    for thread in pool:
        thread.start()
    for thread in pool:
        thread.join()
    return sum(counts) / seconds


def _mixed_skill(client: httpx.Client, name: str) -> int:
    """A fitted 2-D position skill for the mixed load (one per client thread)."""
    t = np.linspace(0.0, 1.0, 50)
    demo = {"name": "demo", "times": t.tolist(), "values": np.column_stack([t, np.sin(np.pi * t)]).tolist()}
    config = {"kind": "position", "n_dims": 2, "n_kernels": 10, "elementary": "minjerk"}
    skill = client.post("/api/skills", json={"name": name, "config": config}).raise_for_status().json()
    client.post(
        f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": [demo]}
    ).raise_for_status()
    client.post(f"/api/skills/{skill['id']}/fit").raise_for_status()
    return int(skill["id"])


def mixed_load(
    url: str, shared_skill: int, threads: int = 8, requests: int = 200
) -> tuple[np.ndarray, np.ndarray]:
    """Latencies in [ms] of ``threads`` clients sending ``requests`` mixed requests each at once.

    Each client owns a new position skill: per round of 4 it generates on the shared skill (100
    steps, 5 samples, its own seed), adds or moves a via-point on its own skill, generates on
    its own skill and reads its via-points. Its first round, the first use of its skill, runs
    before the clients start together and is returned apart.

    Returns:
        The (threads * requests,) latencies under the load, and the (threads * 4,) of the first rounds.
    """
    latencies: list[list[float]] = [[] for _ in range(threads)]
    first: list[list[float]] = [[] for _ in range(threads)]
    with httpx.Client(base_url=url, timeout=60) as client:
        own = [_mixed_skill(client, f"load {i} {time.monotonic_ns()}") for i in range(threads)]

    def send(client: httpx.Client, skill: int, i: int, k: int) -> float:
        step = k % 4
        start = time.perf_counter()
        if step == 0:
            body = {"n_steps": 100, "n_samples": 5, "seed": i * (requests + 4) + k + 4}  # its own, >= 0
            response = client.post(f"/api/skills/{shared_skill}/generate", json=body)
        elif step == 1:
            point = {"phase": 0.5, "position": [0.5, 1.0 + 0.01 * (k % 17)]}
            response = client.post(f"/api/skills/{skill}/via-points", json=point)
        elif step == 2:
            response = client.post(f"/api/skills/{skill}/generate", json={"n_steps": 100})
        else:
            response = client.get(f"/api/skills/{skill}/via-points")
        elapsed = 1e3 * (time.perf_counter() - start)
        response.raise_for_status()
        return elapsed

    def work(i: int, barrier: threading.Barrier) -> None:
        with httpx.Client(base_url=url, timeout=60) as client:
            first[i] = [send(client, own[i], i, k) for k in range(-4, 0)]
            barrier.wait()
            latencies[i] = [send(client, own[i], i, k) for k in range(requests)]

    run_together(threads, work, "mixed-load client(s)")
    return np.concatenate([np.array(t) for t in latencies]), np.concatenate([np.array(t) for t in first])


def mixed_load_elsewhere(
    url: str, shared_skill: int, threads: int, requests: int
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`mixed_load` from another process, as real clients are: their threads do not take the
    server's interpreter lock."""
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=1, mp_context=context) as pool:
        return pool.submit(mixed_load, url, shared_skill, threads, requests).result()


def _measure(app: Any, url: str, n: int, seconds: float, requests: int) -> dict[str, float]:
    skill_id = app.state.studio.simulation().skill_id
    drag = _drag_ms(app, n)
    generate, server = _generate_ms(url, skill_id, n)
    mixed, first = mixed_load_elsewhere(url, skill_id, MIXED_THREADS, requests)
    return {
        f"mixed p50 ms ({MIXED_THREADS} threads)": float(np.median(mixed)),
        f"mixed p99 ms ({MIXED_THREADS} threads)": float(np.percentile(mixed, 99)),
        "mixed first round max ms": float(np.max(first)),
        "drag p50 ms": float(np.median(drag)),
        "drag p99 ms": float(np.percentile(drag, 99)),
        "generate p50 ms (server)": float(np.median(server)),
        "generate p99 ms (server)": float(np.percentile(server, 99)),
        "generate p50 ms (client, loopback)": float(np.median(generate)),
        "generate p99 ms (client, loopback)": float(np.percentile(generate, 99)),
        "generate req/s (4 clients)": _throughput(url, skill_id, seconds),
        "RSS MiB": psutil.Process().memory_info().rss / 2**20,
    }


def run(repeats: int = 15, quick: bool = False) -> dict[str, dict[str, float]]:
    """Measure with 0 and 8 viser clients and print the table; returns the figures."""
    n, seconds = (30, 0.5) if quick else (max(200, 20 * repeats), 3.0)
    requests = 20 if quick else 200
    results: dict[str, dict[str, float]] = {}
    with tempfile.TemporaryDirectory() as directory:
        db = Path(directory) / "bench.sqlite3"
        settings = Settings(port=free_port(), viser_port=free_port(), db=db, train_examples=False)
        with serve_in_thread(settings) as (app, url):
            results["0 clients"] = _measure(app, url, n, seconds, requests)
            with viser_clients(app.state.front.port, 8) as received:
                start, before = time.perf_counter(), received.value
                results["8 clients"] = _measure(app, url, n, seconds, requests)
                rate = (received.value - before) / 8 / (time.perf_counter() - start) / 1024
    results["0 clients"]["viser KiB/s per client"] = float("nan")
    results["8 clients"]["viser KiB/s per client"] = rate
    targets = {
        "drag p99 ms": f"< {DRAG_TARGET_MS:g}",
        "generate p50 ms (server)": f"< {GENERATE_TARGET_MS:g}",
        "generate p50 ms (client, loopback)": f"< {GENERATE_TARGET_MS:g}",
        f"mixed p99 ms ({MIXED_THREADS} threads)": f"< {MIXED_TARGET_MS:g}",
    }
    table = Table(title="vmp-studio bench studio (one serve process, loopback)", box=box.SIMPLE)
    for column in ("figure", *results, "target"):
        table.add_column(column, justify="left" if column == "figure" else "right")
    for figure in results["0 clients"]:
        table.add_row(figure, *(f"{r[figure]:.3g}" for r in results.values()), targets.get(figure, "-"))
    console = bench_console()
    console.print(table)
    console.print(f"at the end: {load_average()}")
    console.print(
        f"{n} drag events and {n} sequential generate calls per column; drag = server-side, from the "
        "gizmo event to the new mean line queued for viser; generate: server = the app's Server-Timing, "
        "client = observed by an httpx keep-alive client over loopback; mixed: "
        f"{MIXED_THREADS} client threads of another process x {requests} requests at once (generate with samples on the "
        "shared skill, via-point edits, generate and via-point reads on each thread's own skill), after each "
        "thread's first round of 4 on its new skill (the first use of the skill, its worst in 'first round max')."
    )
    return results
