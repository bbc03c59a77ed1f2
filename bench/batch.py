"""Batch throughput (1 vs 2 workers) and the batch machinery's per-run overhead over a bare loop.

    .venv/bin/python bench/batch.py [--runs 48] [--duration 20]

Same configurations three ways, side by side in one process run:
  * bare: ``run(cfg)`` in a loop in this process (imports already done), and
    ``run`` + ``summarize(read_log(...))`` (what the batch computes per run);
  * batch, 1 worker and 2 workers: ``run_batch`` end to end (spec check, worker
    start and imports, rows, table), and its marginal cost per run from two
    batch sizes (N/2 and N runs: fixed start cost cancels).
Prints figures only; no assertions.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

from bas_acc.analysis.summary import summarize
from bas_acc.batch import parse_batch_spec, run_batch
from bas_acc.cosim.run import run
from bas_acc.log import read_log


def spec_text(runs: int, duration: float, world: str = "analytic") -> str:
    return f"""
[base]
world = "{world}"
duration = {duration}
disturbances = ["actuator:uniform(amp=1*M*g, hold=0.1)"]
[axes]
controller = ["pidb", "pid"]
seed = {{ range = [0, {runs // 2}] }}
"""


_SPIN = "x = 0\nfor i in range(12_000_000):\n    x += i\n"


def parallel_ceiling() -> float:
    """What 2 processes get on this machine now: one busy loop alone vs two at once."""
    import subprocess
    import sys

    def spin(k: int) -> float:
        t0 = time.perf_counter()
        procs = [subprocess.Popen([sys.executable, "-c", _SPIN]) for _ in range(k)]
        for p in procs:
            p.wait()
        return time.perf_counter() - t0

    return 2 * spin(1) / spin(2)


def cpu_s() -> float:
    """CPU time [s] of this process and of its finished (waited-for) children."""
    me, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return me.ru_utime + me.ru_stime + kids.ru_utime + kids.ru_stime


def bare(spec, folder: Path, with_summary: bool) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), cpu_s()
    for r in spec.runs:
        path = folder / f"{r.id}.mcap"
        run(r.config, out=path)
        if with_summary:
            summarize(read_log(path))
    return time.perf_counter() - t0, cpu_s() - c0


def batch(spec, folder: Path, workers: int) -> tuple[float, float]:
    t0, c0 = time.perf_counter(), cpu_s()
    s = run_batch(spec, folder, workers=workers)
    assert s.ok == len(spec.runs), s
    return time.perf_counter() - t0, cpu_s() - c0


def in_worker_s(folder: Path) -> float:
    """Sum of the rows' wall_s: each run's time inside its worker (run, read back, summarize)."""
    import pyarrow.parquet as pq

    return float(sum(pq.read_table(folder / "results.parquet").column("wall_s").to_pylist()))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=48)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=3, help="repeat and keep the fastest of each")
    ap.add_argument("--world", default="analytic", help="analytic | sumo (the paper scenario)")
    args = ap.parse_args()
    full = parse_batch_spec(spec_text(args.runs, args.duration, args.world))
    half = parse_batch_spec(spec_text(args.runs // 2, args.duration, args.world))
    n, m = len(full.runs), len(half.runs)
    load = os.getloadavg()[0]
    print(f"{n} {args.world} runs of {args.duration:g} s (dt 0.01), {os.cpu_count()} CPUs, "
          f"load average {load:.2f} at start; fastest of {args.rounds} rounds")  # fmt: skip
    ceiling = parallel_ceiling()
    best: dict[str, tuple[float, float]] = {}  # fastest (wall, cpu) of the rounds
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        (root / "warm").mkdir()
        bare(half, root / "warm", True)  # warm caches, imports
        for k in range(args.rounds):
            times = {}
            for name in ("bare", "bare_s"):
                (root / f"{name}{k}").mkdir()
                times[name] = bare(full, root / f"{name}{k}", name == "bare_s")
            times["b1"] = batch(full, root / f"b1_{k}", 1)
            times["inside"] = (in_worker_s(root / f"b1_{k}"), 0.0)
            times["b1h"] = batch(half, root / f"b1h_{k}", 1)
            times["b2"] = batch(full, root / f"b2_{k}", 2)
            times["b2h"] = batch(half, root / f"b2h_{k}", 2)
            for key, t in times.items():
                best[key] = min(best.get(key, t), t)
    ceiling_end = parallel_ceiling()
    wall = {k: v[0] for k, v in best.items()}
    cpu = {k: v[1] for k, v in best.items()}
    print("                              wall [s]  ms/run   CPU [s]  ms/run")
    for key, label in (("bare", "bare run() loop"), ("bare_s", "bare run()+summarize loop"),
                       ("b1", "batch, 1 worker"), ("b2", "batch, 2 workers")):  # fmt: skip
        print(f"{label:28s}{wall[key]:9.2f} {1e3 * wall[key] / n:7.1f} "
              f"{cpu[key]:9.2f} {1e3 * cpu[key] / n:7.1f}")  # fmt: skip
    print(
        f"throughput 2 vs 1 worker: {wall['b1'] / wall['b2']:.2f}x end to end (wall); "
        f"ceiling (2 busy loops vs 1) {ceiling:.2f}x before, {ceiling_end:.2f}x after"
    )
    for what, t in (("wall", wall), ("CPU", cpu)):
        marginal = (t["b1"] - t["b1h"]) / (n - m)
        fixed = t["b1"] - n * marginal
        print(f"batch 1 worker ({what}): fixed {fixed:.2f} s, marginal {1e3 * marginal:.1f} ms/run;"
              f" overhead vs run()+summarize {100 * (marginal * n / t['bare_s'] - 1):+.1f} %"
              f" marginal, {100 * (t['b1'] / t['bare_s'] - 1):+.1f} % end to end;"
              f" vs bare run() {100 * (marginal * n / t['bare'] - 1):+.1f} % marginal")  # fmt: skip
    inside = wall["inside"]
    print(f"inside the 1-worker batch's worker: {1e3 * inside / n:.1f} ms/run, "
          f"{100 * (inside / wall['bare_s'] - 1):+.1f} % vs run()+summarize in this process; "
          f"the rest of end to end ({1e3 * (wall['b1'] - inside) / n:.1f} ms/run) is worker start "
          f"and the table")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
