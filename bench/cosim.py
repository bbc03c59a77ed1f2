"""SUMO co-simulation benchmark, side by side in one run (prints, asserts nothing).

For the SUMO scenarios ``paper`` and ``ring`` at dt = 0.01 s, µs per step of

(1) bare libsumo stepping of the scenario (``simulationStep`` in a loop, nothing else),
(1b) a minimal PIDB loop straight on libsumo (getLeader/getSpeed/getAcceleration,
     PIDB, follower model, setSpeed, simulationStep): the loop of (4) without the socket,
(2) the full co-simulation without logging
    (``run(resolve_run_config(world="sumo", scenario=..., record=False))``),
(3) the same with logging (MCAP),
(3p) (3) through libsumo's public API only (``SumoWorld`` calls the SWIG functions
     behind it, ``_libsumo.vehicle_getSpeed`` etc.; this is what that saves),
(4) the loop of (1b) through the TraCI socket (``traci.start``), as Flow and Plexe do,

and the ratios (2)/(1) (target ≤ 2), the real-time factor of (3) (target ≥ 300× on
paper), (3p)/(3) and (4)/(3) (target ≥ 30×). Then the highway world (highway-env
``highway-v0``, 25 vehicles, 10 Hz and 20 Hz against SUMO's 100 Hz): real-time factor
without and with logging, with logging and highway-env's own ``neighbour_vehicles``
(``fast_neighbours = false``), and highway-env's own share (its ``road.act`` +
``road.step`` alone).

libsumo holds one simulation per process, so the libsumo parts run one after the
other (each closes its simulation); TraCI runs SUMO in a subprocess and coexists
with libsumo. Each libsumo figure is the minimum of ``--repeats`` runs (the least
noisy figure on a shared machine); TraCI runs fewer steps (its per-step cost is what
counts). Usage::

    python bench/cosim.py [--repeats 3] [--traci-seconds 20] [--highway-seconds 60]
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import tempfile
import time
from pathlib import Path
from types import ModuleType
from typing import Any

from bas_acc.controllers import PIDB
from bas_acc.controllers.base import Observation
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.cosim.scenarios import load_scenario
from bas_acc.cosim.sumo import SumoWorld, sumo_binary
from bas_acc.vehicle import FollowerState, resistance, step_follower

__all__ = ["bare_stepping", "pidb_loop", "cosim_run", "highway_run", "main"]

DT = 0.01  # [s]
SCENARIOS = ("paper", "ring")


def _sumo_args(name: str) -> list[str]:
    """The SUMO command line SumoWorld uses for scenario ``name`` (binary name first)."""
    sc = load_scenario(name)
    return SumoWorld(sc.sumocfg, dt=DT, precheck=False).sumo_args()


def _libsumo() -> ModuleType:
    with contextlib.redirect_stdout(sys.stderr):
        import libsumo
    return libsumo


def bare_stepping(name: str, seconds: float) -> float:
    """µs per ``simulationStep`` of scenario ``name`` through libsumo, nothing else."""
    ls = _libsumo()
    ls.start(_sumo_args(name))
    try:
        n = int(round(seconds / DT))
        step = ls.simulationStep
        t0 = time.perf_counter()
        for _ in range(n):
            step()
        return (time.perf_counter() - t0) / n * 1e6
    finally:
        ls.close()


def pidb_loop(api: ModuleType, name: str, seconds: float) -> float:
    """µs per step of a minimal PIDB loop on ``api`` (``libsumo`` or ``traci``)."""
    sc = load_scenario(name)
    args = _sumo_args(name)
    if api.__name__ == "traci":
        args[0] = str(sumo_binary("sumo"))
    with contextlib.redirect_stdout(sys.stderr):  # traci prints its connection retries
        api.start(args)
    try:
        veh, sim = api.vehicle, api.simulation
        ego = sc.ego_id
        while ego not in sim.getDepartedIDList():
            api.simulationStep()
        veh.setSpeedMode(ego, 0)
        min_gap = veh.getMinGap(ego)
        ctrl = PIDB("K2", v_d=sc.v_desired, tau_d=sc.tau_d)

        def observe(F: float) -> Observation:
            v, a = veh.getSpeed(ego), veh.getAcceleration(ego)
            leader = veh.getLeader(ego, 1000.0)
            if not leader or not leader[0]:
                return Observation(sim.getTime(), v, a, F)
            lid, gap = leader
            return Observation(
                sim.getTime(), v, a, F, gap + min_gap, veh.getSpeed(lid),
                veh.getAcceleration(lid), lid,
            )  # fmt: skip

        v0 = veh.getSpeed(ego)
        fs = FollowerState(0.0, v0, resistance(v0))
        obs = observe(fs.F)
        ctrl.reset(obs)
        n = int(round(seconds / DT))
        t0 = time.perf_counter()
        for _ in range(n):
            cmd = ctrl.step(obs, DT)
            fs = step_follower(fs, cmd.u, DT)
            veh.setSpeed(ego, max(fs.v, 0.0))
            api.simulationStep()
            obs = observe(fs.F)
        return (time.perf_counter() - t0) / n * 1e6
    finally:
        api.close()


def cosim_run(record: bool, folder: Path, **options: Any) -> tuple[float, float]:
    """µs per step and real-time factor of ``bas_acc.cosim.run.run`` (the loop's own wall time)."""
    cfg = resolve_run_config(record=record, **options)
    out = run(cfg, out=folder / "bench.mcap" if record else None)
    r = out.result
    return r.wall_s / r.steps * 1e6, r.t_end / r.wall_s


def cosim_run_public_api(record: bool, folder: Path, **options: Any) -> tuple[float, float]:
    """:func:`cosim_run` with ``SumoWorld`` on libsumo's public API (no ``_libsumo`` module)."""
    import types

    from bas_acc.cosim.sumo import binding

    real = binding._libsumo

    def public_only() -> Any:
        return types.SimpleNamespace(**{k: v for k, v in vars(real()).items() if k != "_libsumo"})

    binding._libsumo = public_only
    try:
        return cosim_run(record, folder, **options)
    finally:
        binding._libsumo = real


def highway_run(
    record: bool, folder: Path, seconds: float, frequency: float, fast_neighbours: bool = True
) -> tuple[float, float]:
    """µs per control step and real-time factor of the highway world (PIDB K2)."""
    highway = {"env": "highway-v0", "vehicles_count": 25, "simulation_frequency": frequency,
               "fast_neighbours": fast_neighbours}  # fmt: skip
    return cosim_run(record, folder, world="highway", duration=seconds, highway=highway)


def highway_env_alone(seconds: float, frequency: float, fast: bool) -> float:
    """ms per highway-env step of ``road.act`` + ``road.step`` alone (25 vehicles).

    ``fast``: with the highway world's vectorized ``neighbour_vehicles`` (same results).
    """
    import gymnasium as gym
    import highway_env  # noqa: F401

    from bas_acc.cosim.highway import _use_fast_neighbours

    conf = {"vehicles_count": 25, "simulation_frequency": frequency, "policy_frequency": frequency}
    env = gym.make("highway-v0", render_mode=None, config=conf)
    env.reset(seed=0)
    road = env.unwrapped.road
    if fast:
        _use_fast_neighbours(road)
    n = int(round(seconds * frequency))
    t0 = time.perf_counter()
    for _ in range(n):
        road.act()
        road.step(1.0 / frequency)
    env.close()
    return (time.perf_counter() - t0) / n * 1e3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--traci-seconds", type=float, default=20.0)
    ap.add_argument("--highway-seconds", type=float, default=60.0)
    a = ap.parse_args()
    import traci

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for name in SCENARIOS:
            seconds = load_scenario(name).duration
            bare = min(bare_stepping(name, seconds) for _ in range(a.repeats))
            minimal = min(pidb_loop(_libsumo(), name, seconds) for _ in range(a.repeats))
            runs = [cosim_run(False, folder, world="sumo", scenario=name) for _ in range(a.repeats)]
            logged, public = [], []
            for _ in range(a.repeats):  # interleaved: the two differ by a few per cent
                logged.append(cosim_run(True, folder, world="sumo", scenario=name))
                public.append(cosim_run_public_api(True, folder, world="sumo", scenario=name))
            nolog_us, nolog_rtf = min(runs)
            log_us, log_rtf = min(logged)
            public_us = min(public)[0]
            traci_us = pidb_loop(traci, name, a.traci_seconds)
            rows.append((name, bare, minimal, nolog_us, log_us, public_us, traci_us, log_rtf))

        print(
            f"SUMO scenarios, dt = {DT} s, µs/step "
            f"(min of {a.repeats}; TraCI {a.traci_seconds:g} s)"
        )
        head = ("scenario", "(1) bare", "(1b) PIDB", "(2) cosim", "(3) +log", "(3p) public",
                "(4) TraCI", "(2)/(1)", "(2)/(1b)", "RTF (3)", "(3p)/(3)", "(4)/(3)",
                "(4)/(1b)")  # fmt: skip
        print(("{:<9}" + "{:>11}" * 12).format(*head))
        for name, bare, minimal, nolog, log, public, tr, log_rtf in rows:
            print(
                (
                    "{:<9}" + "{:>11.1f}" * 6 + "{:>10.2f}x" * 2 + "{:>10.0f}x" + "{:>10.3f}x"
                    + "{:>10.1f}x" * 2
                ).format(
                    name, bare, minimal, nolog, log, public, tr, nolog / bare, nolog / minimal,
                    log_rtf, public / log, tr / log, tr / minimal,
                )
            )  # fmt: skip
        print("targets: (2)/(1) <= 2, RTF (3) >= 300x on paper, (4)/(3) >= 30x")

        print(
            f"\nhighway world: highway-v0, 25 vehicles, PIDB K2, "
            f"{a.highway_seconds:g} s, SUMO 100 Hz"
        )
        print(("{:<14}" + "{:>13}" * 6 + "{:>30}").format(
            "highway-env", "µs/step", "RTF", "µs/step+log", "RTF +log", "+log, hw nb",
            "hw nb/ours", "env alone"))  # fmt: skip
        for freq in (10.0, 20.0):
            us, rtf = highway_run(False, folder, a.highway_seconds, freq)
            logged, own = [], []
            for _ in range(a.repeats):  # interleaved: ours against highway-env's neighbours
                logged.append(highway_run(True, folder, a.highway_seconds, freq))
                own.append(highway_run(True, folder, a.highway_seconds, freq, False))
            us_log, rtf_log = min(logged)
            us_own = min(own)[0]
            alone = [
                highway_env_alone(min(a.highway_seconds, 20.0), freq, f) for f in (False, True)
            ]
            share = alone[1] * 1e3 * freq * DT  # µs of highway-env per control step
            cells = (f"{freq:g} Hz", us, rtf, us_log, rtf_log, us_own, us_own / us_log,
                     f"{alone[0]:.1f} / {alone[1]:.1f} ms ({share:.0f} µs/step)")  # fmt: skip
            fmt = ("{:<14}" + "{:>13.0f}" + "{:>12.1f}x" + "{:>13.0f}" + "{:>12.1f}x"
                   + "{:>13.0f}" + "{:>12.2f}x" + "{:>30}")  # fmt: skip
            print(fmt.format(*cells))
        print("target: highway RTF >= 10x; 'hw nb': the whole logged run with highway-env's own")
        print("neighbour_vehicles (fast_neighbours = false); 'env alone': road.act + road.step")
        print("per highway-env step, highway-env's neighbour search / the world's vectorized one")


if __name__ == "__main__":
    main()
