import math

import pytest

from bas_acc.controllers.base import Command, Observation
from bas_acc.cosim.analytic import AnalyticWorld
from bas_acc.cosim.loop import simulate
from bas_acc.lead.scripted import Sinusoid
from bas_acc.vehicle import PAPER_VEHICLE, resistance


class HoldForce:
    """Keeps the wheel force at road load for the initial speed: a real, trivial controller."""

    name = "hold"

    def reset(self, observation: Observation) -> None:
        self.F = resistance(observation.v_f)

    def step(self, observation: Observation, dt: float) -> Command:
        # balance the current road load exactly: constant speed
        F = resistance(observation.v_f)
        return Command(u=(F - observation.F) / dt, F=F, a_cmd=0.0)

    def internal_state(self):
        return {"z": None, "beta": None}


def test_sinusoidal_lead_position_matches_its_integral():
    lead = Sinusoid(mean=15, amp=5, period=20)
    world = AnalyticWorld(initial=(15, 15, 100), lead=lead, dt=0.01)
    world.reset()
    res = simulate(world, HoldForce(), duration=37.0, tau_d=1.8)
    snap = world.observe()
    w = 2 * math.pi / 20
    x_lead = 100 + 15 * 37.0 + 5 / w * (1 - math.cos(w * 37.0))
    assert res.reason == "duration"
    assert snap.t == pytest.approx(37.0)
    assert snap.lead.x == pytest.approx(x_lead, abs=1e-6)


def test_follower_at_road_load_keeps_its_speed_and_the_gap_closes_linearly():
    world = AnalyticWorld(initial=(10, 18, 150), dt=0.01)
    res = simulate(world, HoldForce(), duration=10.0, tau_d=1.8)
    snap = world.observe()
    # the HoldForce ramp leaves tiny drift; the gap follows D0 + (v_l − v_f)·t
    assert snap.ego_v == pytest.approx(18.0, abs=1e-3)
    assert snap.D == pytest.approx(150 - 8 * 10, abs=1e-2)
    assert res.steps == 1000


def test_collision_ends_the_run_and_violation_is_reported():
    world = AnalyticWorld(initial=(10, 18, 60), dt=0.01)
    res = simulate(world, HoldForce(), duration=100.0, tau_d=1.8)
    assert res.reason == "collision"
    kinds = [e["kind"] for e in res.events]
    assert kinds.count("collision") == 1
    # h = 60 − 8t − 1.8·18 = 0 at t = 3.45 s; the collision at D = 0, t = 7.5 s
    start = next(e for e in res.events if e["kind"] == "violation")
    assert start["t"] == pytest.approx((60 - 1.8 * 18) / 8, abs=0.011)
    assert res.t_end == pytest.approx(7.5, abs=0.011)
    assert kinds[-1] == "end"


def test_analytic_world_contract():
    with AnalyticWorld(initial=(10, 18, 150), dt=0.05) as w:
        a = w.reset(seed=1)
        b = w.reset(seed=1)
        assert a == b
        assert isinstance(a.D, float) and a.D == 150.0
    w.close()  # twice is fine
    assert PAPER_VEHICLE.M == 1650.0


class HoldForceWithState(HoldForce):
    """HoldForce that reports a made-up barrier state through internal_state() only."""

    def step(self, observation: Observation, dt: float) -> Command:
        self._seen = (observation.t, observation.D)
        return super().step(observation, dt)

    def internal_state(self):
        t, D = self._seen
        return {"z": 2.0 * t, "beta": 1.0 / D, "other": 3.0}


def test_a_controller_without_barrier_state_is_logged_from_internal_state(tmp_path):
    # barrier_state() is optional: without it the loop logs internal_state()'s z and beta
    from bas_acc.log import Recorder, read_log

    assert not hasattr(HoldForceWithState(), "barrier_state")
    world = AnalyticWorld(initial=(10, 18, 150), dt=0.01)
    with Recorder(tmp_path / "run.mcap", {"tau_d": 1.8}) as rec:
        res = simulate(world, HoldForceWithState(), duration=2.0, tau_d=1.8, recorder=rec)
    log = read_log(tmp_path / "run.mcap")
    bas, gap = log.topic("/acc/bas"), log.topic("/acc/gap")
    assert res.steps == 200 and len(bas["t"]) == 201
    assert bas["z"] == pytest.approx(2.0 * bas["t"], abs=1e-12)
    assert bas["beta"] == pytest.approx(1.0 / gap["D"], rel=1e-12)
