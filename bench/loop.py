"""Co-simulation loop benchmark, side by side in one run (prints, asserts nothing).

(a) the paper's scenario, 100 s at dt = 0.01 in the analytic world, PIDB K2,
    with logging and without;
(b) the same number of steps' messages written straight through the MCAP writer
    library, pre-encoded, no recorder around it: the floor
    (``bench/floor.py``: ``write_floor``).

Reports the real-time factor with logging (target ≥ 500×) and the recorder's
cost inside the run, (with − without logging), against the floor (target ≤ 1.3×).
Runs are interleaved and repeated; the minimum is the least noisy figure on a
shared machine. ``--instructions`` counts instructions instead (valgrind's
callgrind, fresh processes; deterministic where wall time is not): per step of
(a) with and without logging, (Ir(11 s) − Ir(1 s)) / 1000 steps, and their ratio
(issue #15's target: at most 1.6×). Usage::

    python bench/loop.py [--repeats 11] [--instructions]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from floor import check_same_messages, write_floor  # bench/floor.py

from bas_acc.cosim.run import resolve_run_config, run

DURATION = 100.0  # [s]


def _instructions(record: bool, seconds: float) -> int:
    """Instructions (callgrind) of one analytic paper run of ``seconds`` in a fresh process."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "callgrind.out"
        cmd = [
            "valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", sys.executable,
            __file__, "--child", f"{int(record)}:{seconds!r}:{Path(tmp) / 'run.mcap'}",
        ]  # fmt: skip
        env = {**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"}
        subprocess.run(cmd, check=True, capture_output=True, env=env)
        for line in out.read_text().splitlines():
            if line.startswith(("totals:", "summary:")):
                return int(line.split()[1])
    raise RuntimeError("no instruction total in callgrind's output")


def count_instructions() -> None:
    """Print instructions per step with and without logging, and their ratio."""
    per_step = {}
    for record in (True, False):
        long, short = _instructions(record, 11.0), _instructions(record, 1.0)
        per_step[record] = (long - short) / 1000
    print(
        f"analytic paper, PIDB K2, instructions per step (callgrind, Ir(11 s) - Ir(1 s)): "
        f"with logging {per_step[True]:,.0f}, without {per_step[False]:,.0f}: "
        f"{per_step[True] / per_step[False]:.2f}x   (target <= 1.6x)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=11)
    ap.add_argument("--instructions", action="store_true", help="count instructions (slow)")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:  # one run inside callgrind
        record, seconds, path = args.child.split(":", 2)
        cfg = resolve_run_config(world="analytic", duration=float(seconds), record=record == "1")
        run(cfg, out=Path(path)) if record == "1" else run(cfg)
        return
    if args.instructions:
        count_instructions()
        return
    logged = resolve_run_config(world="analytic", duration=DURATION)
    bare = resolve_run_config(world="analytic", duration=DURATION, record=False)
    times: dict[str, list[float]] = {"with logging": [], "without logging": [], "floor": []}
    with tempfile.TemporaryDirectory() as d:
        check_same_messages(Path(d))  # else the floor is no yardstick
        steps = run(bare).result.steps + 1  # warm-up; samples recorded per run
        for i in range(args.repeats):
            times["with logging"].append(run(logged, out=Path(d) / f"r{i}.mcap").result.wall_s)
            times["without logging"].append(run(bare).result.wall_s)
            times["floor"].append(write_floor(Path(d) / f"f{i}.mcap", steps) * steps * 1e-6)
    best = {k: min(v) for k, v in times.items()}
    print(
        f"analytic world, PIDB K2, {DURATION:g} s at dt = 0.01 ({steps} steps), "
        f"best of {args.repeats} (median in brackets)"
    )
    for k, v in times.items():
        print(
            f"  {k:16s} {best[k] * 1e3:8.1f} ms  ({statistics.median(v) * 1e3:.1f})  "
            f"{best[k] / steps * 1e6:6.2f} µs/step"
        )
    rtf = DURATION / best["with logging"]
    recorder = best["with logging"] - best["without logging"]
    print(f"real-time factor with logging: {rtf:7.0f}×   (target ≥ 500×)")
    print(f"real-time factor without:      {DURATION / best['without logging']:7.0f}×")
    print(
        f"recorder cost in the run / floor: {recorder / best['floor']:5.2f}   (target ≤ 1.3)  "
        f"[{recorder / steps * 1e6:.2f} vs {best['floor'] / steps * 1e6:.2f} µs/step]"
    )


if __name__ == "__main__":
    main()
