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
import tempfile
import time
from pathlib import Path

from bas_acc.analysis.summary import summarize
from bas_acc.batch import parse_batch_spec, run_batch
from bas_acc.cosim.run import run
from bas_acc.log import read_log


def spec_text(runs: int, duration: float) -> str:
    return f"""
[base]
world = "analytic"
duration = {duration}
disturbances = ["actuator:uniform(amp=1*M*g, hold=0.1)"]
[axes]
controller = ["pidb", "pid"]
seed = {{ range = [0, {runs // 2}] }}
"""


def bare(spec, folder: Path, with_summary: bool) -> float:
    t0 = time.perf_counter()
    for r in spec.runs:
        path = folder / f"{r.id}.mcap"
        run(r.config, out=path)
        if with_summary:
            summarize(read_log(path))
    return time.perf_counter() - t0


def batch(spec, folder: Path, workers: int) -> float:
    t0 = time.perf_counter()
    s = run_batch(spec, folder, workers=workers)
    assert s.ok == len(spec.runs), s
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=48)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=3, help="repeat and keep the fastest of each")
    args = ap.parse_args()
    full = parse_batch_spec(spec_text(args.runs, args.duration))
    half = parse_batch_spec(spec_text(args.runs // 2, args.duration))
    n, m = len(full.runs), len(half.runs)
    load = os.getloadavg()[0]
    print(f"{n} analytic runs of {args.duration:g} s (dt 0.01), {os.cpu_count()} CPUs, "
          f"load average {load:.2f} at start; fastest of {args.rounds} rounds")  # fmt: skip
    best: dict[str, float] = {}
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
            times["b1h"] = batch(half, root / f"b1h_{k}", 1)
            times["b2"] = batch(full, root / f"b2_{k}", 2)
            times["b2h"] = batch(half, root / f"b2h_{k}", 2)
            for key, t in times.items():
                best[key] = min(best.get(key, t), t)
    t_bare, t_bare_s, t1, t1_half, t2, t2_half = (
        best[k] for k in ("bare", "bare_s", "b1", "b1h", "b2", "b2h")
    )
    per_bare, per_bare_s = t_bare / n, t_bare_s / n
    marginal1 = (t1 - t1_half) / (n - m)
    fixed1 = t1 - n * marginal1
    print(f"bare run() loop           {t_bare:7.2f} s  {1e3 * per_bare:7.1f} ms/run")
    print(f"bare run()+summarize loop {t_bare_s:7.2f} s  {1e3 * per_bare_s:7.1f} ms/run")
    print(f"batch, 1 worker           {t1:7.2f} s  {1e3 * t1 / n:7.1f} ms/run end to end")
    print(f"batch, 2 workers          {t2:7.2f} s  {1e3 * t2 / n:7.1f} ms/run end to end")
    print(f"throughput 2 vs 1 worker  {t1 / t2:7.2f}x end to end, "
          f"{(t1 - t1_half) / (t2 - t2_half):.2f}x marginal (start cost excluded)")  # fmt: skip
    print(f"batch 1 worker: fixed start {fixed1:.2f} s, marginal {1e3 * marginal1:.1f} ms/run")
    print(f"per-run overhead vs run()+summarize: {100 * (marginal1 / per_bare_s - 1):+.1f} % "
          f"marginal, {100 * (t1 / t_bare_s - 1):+.1f} % end to end")  # fmt: skip
    print(f"per-run overhead vs bare run():      {100 * (marginal1 / per_bare - 1):+.1f} % "
          f"marginal (the batch also reads each log back and summarizes it)")  # fmt: skip
    print(f"load average {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
