"""Monte Carlo of the analytic world: scenario-steps per second, vectorized vs the one-run loop.

    .venv/bin/python bench/montecarlo.py [--realizations 10000] [--duration 100] [--loop-runs 5]

Side by side in one process, on the paper scenario with PIDB K2 and a uniform
actuator disturbance of ‖d‖∞ = 1·M·g redrawn every 10 ms (every run lasts the
full duration): the one-run loop (``bas_acc.cosim.loop.simulate``, no
recorder), the vectorized batch end to end (disturbance realization included,
overlapped with the compiled kernel in one helper thread), the kernel alone
(undisturbed, nothing to realize) and the same kernel uncompiled. A
scenario-step is one control step of one realization.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from bas_acc.config import make_run_config
from bas_acc.cosim.loop import simulate
from bas_acc.cosim.run import build_controller, build_world
from bas_acc.cosim.vectorized import simulate_batch
from bas_acc.disturbances import make_disturbance

SPEC = "actuator:uniform(amp=1*M*g, hold=0.01)"


def loop_rate(cfg, seeds):
    steps, wall = 0, 0.0
    for s in seeds:
        dist = make_disturbance(cfg.disturbances, seed=s, dt=cfg.dt)
        world, ctrl = build_world(cfg, dist), build_controller(cfg)
        t0 = time.perf_counter()
        res = simulate(world, ctrl, duration=cfg.duration, tau_d=cfg.tau_d, disturbance=dist)
        wall += time.perf_counter() - t0
        steps += res.steps + 1
    return steps / wall, steps, wall


def batch_rate(cfg, n, **kw):
    b = simulate_batch(cfg, range(n), **kw)
    steps = int(b.steps.sum()) + n
    return steps / b.wall_s, steps, b.wall_s, b


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--realizations", type=int, default=10_000)
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--loop-runs", type=int, default=5)
    args = ap.parse_args()
    cfg = make_run_config(world="analytic", controller="pidb", gains="K2", duration=args.duration,
                          disturbances=(SPEC,), record=False)  # fmt: skip
    quiet = make_run_config(cfg, disturbances=())
    n = args.realizations
    print(f"paper scenario, PIDB K2, {SPEC}, {args.duration:g} s at {1 / cfg.dt:g} Hz")

    t0 = time.perf_counter()
    simulate_batch(make_run_config(cfg, duration=0.1), [0])
    print(f"numba compile or cache load: {time.perf_counter() - t0:.2f} s (once per process)")

    r_loop, s_loop, w_loop = loop_rate(cfg, range(args.loop_runs))
    print(f"one-run loop        {args.loop_runs:6d} runs  {s_loop:11,d} steps  {w_loop:7.2f} s  "
          f"{r_loop:12,.0f} steps/s")  # fmt: skip
    r_py, s_py, w_py, _ = batch_rate(make_run_config(cfg, duration=10.0), 4, use_numba=False)
    print(f"kernel, no numba    {4:6d} runs  {s_py:11,d} steps  {w_py:7.2f} s  "
          f"{r_py:12,.0f} steps/s  (10 s runs)")  # fmt: skip
    r_k, s_k, w_k, _ = batch_rate(quiet, n)
    print(f"kernel, undisturbed {n:6d} runs  {s_k:11,d} steps  {w_k:7.2f} s  "
          f"{r_k:12,.0f} steps/s")  # fmt: skip
    r_b, s_b, w_b, b = batch_rate(cfg, n)
    print(f"vectorized, all in  {n:6d} runs  {s_b:11,d} steps  {w_b:7.2f} s  "
          f"{r_b:12,.0f} steps/s")  # fmt: skip
    assert set(b.reasons()) == {"duration"}, set(b.reasons())
    print(f"ratio vectorized/loop: {r_b / r_loop:,.0f}x end to end, {r_k / r_loop:,.0f}x kernel; "
          f"numba/python kernel: {r_k / r_py:,.0f}x")  # fmt: skip
    print(f"target 1e7 steps/s (1e8 steps in < 10 s): {'met' if r_b >= 1e7 else 'NOT met'} "
          f"end to end ({w_b * 1e8 / s_b:.1f} s per 1e8 steps)")  # fmt: skip
    print(f"min h over {n} realizations: {np.min(b.min_h):.3f} m; max |z|: "
          f"{np.nanmax(b.max_abs_z):.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
