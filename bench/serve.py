"""bas-acc serve: jobs per second, and one run through the service against ``bas-acc run``.

Starts a real server (``python -m bas_acc.cli serve``) on 127.0.0.1 with a temporary data
folder, then, side by side (prints, asserts nothing):

- ``one run``: the analytic world, PIDB K2, DURATION simulated seconds: submitted over
  HTTP and polled (every 20 ms) until done, against ``bas-acc run --json`` as a
  subprocess (interpreter start and imports included, as a CI step would pay them) and
  against the run's own loop time (``wall_s``);
- ``throughput``: N such runs submitted at once from 8 client threads, the time until
  the last is done: jobs per second for --workers W.

Usage::

    python bench/serve.py [--duration 1] [--jobs 40] [--workers 2] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx

CLI = [sys.executable, "-m", "bas_acc.cli"]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait(c: httpx.Client, run_id: str) -> dict:
    while True:
        job = c.get(f"/runs/{run_id}").json()
        if job["status"] not in ("queued", "running"):
            return job
        time.sleep(0.02)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=1.0)
    ap.add_argument("--jobs", type=int, default=40)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    run = {"world": "analytic", "controller": "pidb", "gains": "K2", "duration": args.duration}
    data = Path(tempfile.mkdtemp(prefix="bench-serve-"))
    token = subprocess.run(
        [*CLI, "token", "create", "--data", str(data), "--name", "bench"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout.split()[-1]
    port = _port()
    proc = subprocess.Popen(
        [*CLI, "serve", "--data", str(data), "--port", str(port), "--workers", str(args.workers)],
        stderr=subprocess.DEVNULL,
    )
    url = f"http://127.0.0.1:{port}"
    headers = {"Authorization": f"Bearer {token}"}
    try:
        while True:
            try:
                if httpx.get(url + "/health").status_code == 200:
                    break
            except httpx.TransportError:
                time.sleep(0.1)
        with httpx.Client(base_url=url, headers=headers, timeout=60) as c:
            _wait(c, c.post("/runs", json=run).json()["id"])  # warm the workers
            served, loop, cli = [], [], []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                run_id = c.post("/runs", json=run).json()["id"]
                _wait(c, run_id)
                served.append(time.perf_counter() - t0)
                t0 = time.perf_counter()
                out = subprocess.run([*CLI, "run", "--no-record", "--json",
                                      *(f"--{k.replace('_', '-')}={v}" for k, v in run.items())],
                                     capture_output=True, text=True, check=True)  # fmt: skip
                cli.append(time.perf_counter() - t0)
                loop.append(json.loads(out.stdout)["wall_s"])
        print(f"one run ({args.duration:g} s simulated, analytic, PIDB K2), median of "
              f"{args.repeats} [s]:")  # fmt: skip
        print(f"  the run's own loop (wall_s)      {statistics.median(loop):8.3f}")
        print(f"  bas-acc run --json (subprocess)  {statistics.median(cli):8.3f}")
        print(f"  POST /runs, polled until done    {statistics.median(served):8.3f}")

        def submit(n: int) -> list[str]:
            with httpx.Client(base_url=url, headers=headers, timeout=60) as c:
                return [c.post("/runs", json=run | {"seed": i}).json()["id"] for i in range(n)]

        per, extra = divmod(args.jobs, 8)
        t0 = time.perf_counter()
        with ThreadPoolExecutor(8) as pool:
            ids = [i for b in pool.map(submit, [per + (k < extra) for k in range(8)]) for i in b]
        with httpx.Client(base_url=url, headers=headers, timeout=60) as c:
            for run_id in ids:
                _wait(c, run_id)
        wall = time.perf_counter() - t0
        print(f"throughput: {len(ids)} runs from 8 clients on {args.workers} workers in "
              f"{wall:.2f} s: {len(ids) / wall:.1f} jobs/s")  # fmt: skip
    finally:
        proc.terminate()
        proc.wait(30)
        shutil.rmtree(data, ignore_errors=True)


if __name__ == "__main__":
    main()
