"""The ring's ``traffic`` from a run's log equals the metrics of an independent libsumo loop.

The run is ``bas-acc run --world sumo --scenario ring --controller sumo-idm`` (zero
controlled vehicles: SUMO drives all 22; dt 0.05 s, 300 s). The independent loop starts the same
configuration through libsumo with the same options, hands ego to the same vType, reads
every vehicle's speed every 10th step (10 Hz, as ``/traffic``) and computes the spread, the
braking events and the fuel here with plain numpy (the fuel rate itself is
:func:`~bas_acc.analysis.traffic.fuel_rate`, which ``tests/analysis/test_traffic.py``
checks against SUMO's own HBEFA3). SUMO is deterministic, so the figures agree to
rounding: within 1e-9 (relative). Then PIDB on the same ring keeps h > 0.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from bas_acc.analysis.traffic import fuel_rate
from bas_acc.cosim.scenarios import SCENARIO_ROOT

libsumo = pytest.importorskip("libsumo")

DT = 0.05  # [s] (the scenario's is 0.01: this is 5x cheaper, and still samples every 2nd step)
DURATION = 300.0  # [s]: the wave has formed (within about 150 s)
SEED = 1
EVERY = 2  # steps between samples: 10 Hz


def _run(cli, tmp_path, *options) -> dict:
    path = tmp_path / "ring.mcap"
    res = cli("run", "--world", "sumo", "--scenario", "ring", "--seed", SEED, "--out", path,
              "--json", *options)  # fmt: skip
    assert res.exit_code == 0, res.output
    run_summary = json.loads(res.stdout)
    res = cli("inspect", path, "--json")
    assert res.exit_code == 0, res.output
    return {"run": run_summary, "inspect": json.loads(res.stdout)}


def independent_ring() -> tuple[list[tuple[str, ...]], np.ndarray]:
    """Every vehicle's id and speed at 10 Hz from ego's insertion on, straight from libsumo."""
    libsumo.start([
        "sumo", "-c", str(SCENARIO_ROOT / "ring" / "ring.sumocfg"), "--step-length", str(DT),
        "--step-method.ballistic", "true", "--seed", str(SEED), "--collision.action", "warn",
        "--collision.mingap-factor", "0", "--time-to-teleport", "-1", "--no-step-log", "true",
        "--no-warnings", "true",
    ])  # fmt: skip
    try:
        libsumo.simulationStep()  # everyone departs at 0: in the network after one step
        libsumo.vehicle.setType("ego", "ego_idm")  # what --controller sumo-idm does
        libsumo.vehicle.setLaneChangeMode("ego", 0)
        ids, rows = [], []
        for step in range(int(round(DURATION / DT)) + 1):
            if step:
                libsumo.simulationStep()
            if step % EVERY == 0:
                names = tuple(libsumo.vehicle.getIDList())
                ids.append(names)
                rows.append([libsumo.vehicle.getSpeed(n) for n in names])
    finally:
        libsumo.close()
    assert all(n == ids[0] for n in ids) and len(ids[0]) == 22
    return ids, np.array(rows)


def test_traffic_equals_an_independent_libsumo_loop(cli, tmp_path):
    out = _run(
        cli, tmp_path, "--controller", "sumo-idm", "--dt", str(DT), "--duration", str(DURATION)
    )
    _, v = independent_ring()
    dt = DT * EVERY
    n = v.shape[1]
    spread = np.sqrt(((v - v.mean(axis=1, keepdims=True)) ** 2).sum(axis=1) / n).mean()
    a = np.diff(v, axis=0) / dt
    events = int(((a[1:] < -0.5) & (a[:-1] >= -0.5)).sum())
    fuel_l = fuel_rate(v[1:], a).sum() * dt / 1000 / 742.0
    km = v[1:].sum() * dt / 1000
    for source in ("run", "inspect"):
        traffic = out[source]["traffic"]
        assert traffic["samples"] == len(v) and traffic["vehicles"] == 22
        assert traffic["speed_std_mps"] == pytest.approx(spread, rel=1e-9)
        assert traffic["braking_events"] == events
        assert traffic["vehicle_km"] == pytest.approx(km, rel=1e-9)
        assert traffic["fuel_proxy"] == pytest.approx(fuel_l / km * 100, rel=1e-9)
    assert events > 44  # the wave brakes: more than twice per vehicle in 300 s
    assert spread > 1.0


def test_pidb_keeps_its_headway_in_the_ring(cli, tmp_path):
    """One PIDB (the scenario's v_d, τ_d, dt) among 21 human drivers as the wave forms: h > 0."""
    out = _run(cli, tmp_path, "--controller", "pidb", "--duration", "120")["inspect"]
    assert out["min_h_m"] > 0 and out["violations"]["count"] == 0 and out["collisions"] == 0
    assert out["end_reason"] == "duration" and out["verdict"] == "pass"
    assert out["traffic"]["vehicles"] == 22
