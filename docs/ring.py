"""The ring with zero controlled vehicles: the three traffic metrics of bas_acc.analysis.traffic.

Runs ``sumo_configs/ring`` through libsumo with every vehicle SUMO-driven (the files
as they are), reads every vehicle's speed each step, and prints a Markdown table of
speed_std, braking_events and fuel_proxy over the wave (300–600 s) and over the whole run,
one row per seed, then the mean. Run: ``python docs/ring.py [--seeds 5] [--dt 0.1]``.

``python docs/ring.py --controlled [--seeds 5]`` prints the README's table (b) instead: real
``bas-acc`` runs of the ring (its dt, 600 s) with 0 controlled vehicles (``sumo-idm``: SUMO
drives ego too), 1 PIDB and 1 SUMO ACC, the ``traffic`` metrics of each log read back over
the wave (300-600 s), mean ± standard deviation over the seeds, the reductions against 0
controlled, and PIDB's headway in every run.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
from typing import Any

import numpy as np

from bas_acc.analysis.traffic import braking_events, fuel_proxy, speed_std
from bas_acc.cosim.scenarios import load_scenario

DURATION = 600.0  # [s]
WAVE_FROM = 300.0  # [s]: the wave has formed by then (tests/cosim/test_ring_wave.py)

#: the ring with 0 and 1 controlled vehicles (table b): label, run options. PIDB twice: as
#: the scenario sets it (v_d 6 m/s, τ_d 1 s) and with τ_d 5 s. PIDB's barrier state settles
#: where h ≈ τ_d·v_d (β0 = 1/(τ_d·v_d)), so τ_d sets the gap it keeps; v_d = 6 m/s lies above
#: every speed of the ring's flow, so the barrier, not the speed target, decides (README)
RING_RUNS = (
    ("0 (ego: SUMO's IDM, `sumo-idm`)", {"controller": "sumo-idm"}),
    ("1 PIDB K2, v_d 6 m/s, τ_d 1 s (the scenario's)", {"controller": "pidb"}),
    ("1 PIDB K2, v_d 6 m/s, τ_d 5 s", {"controller": "pidb", "tau_d": 5.0}),
    ("1 SUMO ACC (`sumo-acc`)", {"controller": "sumo-acc"}),
)


def ring_speeds(seed: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Times [s] and speeds [m/s] (time × vehicles) of the ring, all vehicles human-driven."""
    with contextlib.redirect_stdout(sys.stderr):
        import libsumo
    cfg = load_scenario("ring").sumocfg
    libsumo.start([
        "sumo", "-c", str(cfg), "--step-length", str(dt), "--step-method.ballistic", "true",
        "--seed", str(seed), "--no-step-log", "true", "--no-warnings", "true",
        "--collision.action", "warn", "--collision.mingap-factor", "0",
    ])  # fmt: skip
    try:
        libsumo.simulationStep()
        ids = sorted(libsumo.vehicle.getIDList())
        t, rows = [], []
        for _ in range(int(round(DURATION / dt))):
            libsumo.simulationStep()
            t.append(libsumo.simulation.getTime())
            rows.append([libsumo.vehicle.getSpeed(i) for i in ids])
    finally:
        libsumo.close()
    return np.array(t), np.array(rows)


def metrics(v: np.ndarray, dt: float) -> tuple[float, float, float]:
    """Speed std [m/s], braking events per vehicle-km travelled, fuel [l/100 km]."""
    vehicle_km = float(np.nansum(v[1:])) * dt / 1000.0  # the samples braking_events judges
    return speed_std(v), braking_events(v, dt) / vehicle_km, fuel_proxy(v, dt)


def _ring_log(folder: str, name: str, options: dict, seed: int, run_missing: bool = True) -> Any:
    """The log of one ring run: a complete one already in ``folder`` is read, else run.

    ``run_missing=False``: None instead of running.
    """
    from pathlib import Path

    from bas_acc.cosim.run import resolve_run_config, run
    from bas_acc.errors import LogError
    from bas_acc.log import read_log

    path = Path(folder) / name
    if path.is_file():
        try:
            log = read_log(path)
            ends = [e for e in log.events if e["kind"] == "end"]
            if not log.truncated and ends and ends[-1]["detail"].get("reason") == "duration":
                return log
        except LogError:
            pass
    if not run_missing:
        return None
    cfg = resolve_run_config(world="sumo", scenario="ring", duration=DURATION, seed=seed,
                             **options)  # fmt: skip
    return read_log(run(cfg, out=path).path)


def controlled_table(
    seeds: int, folder: str, only: set[int] | None = None, cached: bool = False
) -> str:
    """Table (b): the traffic metrics of real runs over the wave, and PIDB's headway.

    ``only``: run just these rows of :data:`RING_RUNS` (their logs stay in ``folder`` for
    a later call, which reads them instead of running again) and return no table.
    ``cached``: run nothing, use the seeds whose logs are in ``folder`` (the table says
    which).
    """
    from bas_acc.analysis import summarize
    from bas_acc.analysis.summary import traffic_of

    keys = ("speed_std_mps", "braking_events_per_vehicle_km", "fuel_proxy", "mean_speed_mps")
    got: dict[str, dict[int, list[float]]] = {}
    headway = []
    for i, (label, options) in enumerate(RING_RUNS):
        if only is not None and i not in only:
            continue
        rows: dict[int, list[float]] = {}
        for seed in range(seeds):
            name = f"ring-{options['controller']}-{options.get('tau_d', '')}-{seed}.mcap"
            log = _ring_log(folder, name, options, seed, run_missing=not cached)
            if log is None:
                continue
            wave = traffic_of(log, t_from=WAVE_FROM)
            rows[seed] = [wave[k] for k in keys]
            s = summarize(log)
            if options["controller"] == "pidb":
                headway.append((seed, s["min_h_m"], s["violations"]["count"], s["collisions"],
                                s["end_reason"], s["tau_d_s"]))  # fmt: skip
            print(label, seed, rows[seed], file=sys.stderr, flush=True)
        got[label] = rows
    if only is not None:
        return ""
    base = got[RING_RUNS[0][0]]
    lines = [
        "| vehicles controlled | seeds | speed std [m/s] | braking events per vehicle-km | "
        "fuel [l/100 km] | mean speed [m/s] | change vs 0 controlled (std / braking / fuel) |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, by_seed in got.items():
        values = np.array(list(by_seed.values()))
        m = values.mean(axis=0)
        sd = values.std(axis=0, ddof=1) if len(values) > 1 else np.zeros(4)  # over seeds
        cells = [f"{m[i]:.2f} ± {sd[i]:.2f}" for i in range(4)]
        same = np.array([base[s] for s in by_seed])  # 0 controlled, the same seeds
        change = (values[:, :3] / same[:, :3] - 1).mean(axis=0) * 100
        delta = " / ".join(f"{c:+.0f} %" for c in change) if by_seed is not base else "—"
        shown = ", ".join(map(str, by_seed))
        lines.append(f"| {label} | {shown} | {' | '.join(cells)} | {delta} |")
    lines += ["", "| PIDB run: seed | min h [m] | violations | collisions | end | τ_d [s] |",
              "|---|---|---|---|---|---|"]  # fmt: skip
    for seed, min_h, n, c, end, tau in headway:
        lines.append(f"| {seed} | {min_h:.3f} | {n} | {c} | {end} | {tau:g} |")
    lines.append("\n(spread: standard deviation over the seeds; change: mean over the seeds of "
                 "each seed's ratio to the same seed with 0 controlled)")  # fmt: skip
    return "\n".join(lines)


def main() -> None:
    """Print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--dt", type=float, default=0.1)
    ap.add_argument("--controlled", action="store_true", help="table (b): real runs")
    ap.add_argument("--folder", help="table (b): keep the logs here (and reuse complete ones)")
    ap.add_argument("--only", help="table (b): run only these rows (0-based, comma-separated)")
    ap.add_argument("--cached", action="store_true", help="table (b): only the logs in --folder")
    args = ap.parse_args()
    if args.controlled:
        import tempfile

        only = None if args.only is None else {int(i) for i in args.only.split(",")}
        if args.folder is not None:
            print(controlled_table(args.seeds, args.folder, only, args.cached))
            return
        with tempfile.TemporaryDirectory() as folder:
            print(controlled_table(args.seeds, folder, only))
        return
    print(
        "| seed | speed std [m/s] (wave / whole) | braking events per vehicle-km "
        "(wave / whole) | fuel [l/100 km] (wave / whole) | mean speed [m/s] (wave) |"
    )
    print("|---|---|---|---|---|")
    rows = []
    for seed in range(args.seeds):
        t, v = ring_speeds(seed, args.dt)
        wave = v[t >= WAVE_FROM]
        row = (*metrics(wave, args.dt), *metrics(v, args.dt), float(wave.mean()))
        rows.append(row)
        print(_line(str(seed), row))
    print(_line("mean", tuple(np.mean(rows, axis=0))))
    v_eq = 3.454  # [m/s] the ring's uniform flow (tests/cosim/test_ring_wave.py)
    uniform = np.full((1000, 22), v_eq)
    print(
        f"| uniform flow at {v_eq} m/s (no wave) | {speed_std(uniform):.2f} | "
        f"{braking_events(uniform, args.dt):.2f} | {fuel_proxy(uniform, args.dt):.1f} | "
        f"{v_eq:.2f} |"
    )


def _line(label: str, r: tuple[float, ...]) -> str:
    return (f"| {label} | {r[0]:.2f} / {r[3]:.2f} | {r[1]:.2f} / {r[4]:.2f} | "
            f"{r[2]:.1f} / {r[5]:.1f} | {r[6]:.2f} |")  # fmt: skip


if __name__ == "__main__":
    main()
