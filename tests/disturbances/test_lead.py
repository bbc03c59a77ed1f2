"""bas_acc.disturbances.lead: lead events against closed forms, and in the analytic world."""

import numpy as np
import pytest
from scipy.integrate import quad

from bas_acc.disturbances import make_disturbance, perturb_lead
from bas_acc.lead.scripted import Brake, Constant
from bas_acc.vehicle import FollowerState


def test_brake_lowers_the_speed_at_the_right_time_and_keeps_it_nonnegative():
    lead = perturb_lead(Constant(v=20.0), ["lead:brake(at=5, decel=4, hold=2)"], seed=0)
    assert lead.speed_accel(4.999) == (20.0, 0.0)
    assert lead.speed_accel(5.5) == (pytest.approx(18.0), -4.0)
    assert lead.speed_accel(10.5) == (0.0, 0.0)  # stopped at 5 + 20/4 = 10, holds until 12
    assert lead.speed_accel(13.0) == (pytest.approx(2.0), 2.0)  # back at accel=2
    assert lead.speed_accel(30.0) == (20.0, 0.0)
    t = np.linspace(0, 40, 4001)
    assert min(lead.speed_accel(x)[0] for x in t) >= 0.0
    # on a profile that itself brakes: never faster than the profile, never negative
    both = perturb_lead(Brake(v=30, decel=8, at=10, hold=5), ["brake(at=12, decel=3, hold=1)"])
    for x in t:
        v, _ = both.speed_accel(x)
        assert 0.0 <= v <= Brake(v=30, decel=8, at=10, hold=5).speed_accel(x)[0]
    assert "lead:brake(at=12, decel=3, hold=1, accel=2)" in both.spec


def test_analytic_world_drives_a_perturbed_lead():
    from bas_acc.cosim.analytic import AnalyticWorld

    lead = perturb_lead(Constant(v=20.0), ["lead:brake(at=5, decel=4, hold=2)"])
    world = AnalyticWorld(initial=(20.0, 0.0, 100.0), lead=lead, dt=0.01)
    snap = world.reset()
    for _ in range(3000):
        world.apply(FollowerState(0.0, 0.0, 0.0))
        world.step()
        snap = world.observe()
    # cruise 5 s, stop from 20 m/s at 4 m/s², stand 2 s, back at 2 m/s², cruise to T = 30 s
    closed = 20 * 5 + 20**2 / (2 * 4) + 20**2 / (2 * 2) + 20 * (30 - 22)
    assert snap.lead.x - 100.0 == pytest.approx(closed, abs=1e-6)


def test_brake_distance_matches_closed_form():
    lead = perturb_lead(Constant(v=20.0), ["lead:brake(at=5, decel=4, hold=2, accel=2)"])
    T = 40.0
    dist = quad(lambda t: lead.speed_accel(t)[0], 0, T, points=[5, 10, 12, 22], limit=200)[0]
    # cruise 5 s, stop from 20 at 4 m/s², stand 2 s, back to 20 at 2 m/s², cruise to T
    closed = 20 * 5 + 20**2 / (2 * 4) + 0 + 20**2 / (2 * 2) + 20 * (T - 22)
    assert dist == pytest.approx(closed, rel=1e-9)


def test_stopgo_stops_and_goes_with_consistent_acceleration():
    lead = perturb_lead(Constant(v=10.0), ["lead:stopgo(period=20, amp=15)"])
    t = np.linspace(0, 60, 6001)
    v = np.array([lead.speed_accel(x)[0] for x in t])
    assert v.min() == 0.0 and v.max() == 10.0
    assert lead.speed_accel(10.0)[0] == 0.0  # deepest point of the first wave
    gentle = perturb_lead(Constant(v=10.0), ["lead:stopgo(period=20, amp=4, at=3)"])
    assert gentle.speed_accel(13.0)[0] == pytest.approx(6.0)
    dist = quad(lambda x: gentle.speed_accel(x)[0], 3, 23)[0]
    assert dist == pytest.approx(10 * 20 - 4 * 20 / 2)  # mean reduction amp/2 over a period
    for x in np.linspace(3.1, 40, 50):
        dv = (gentle.speed_accel(x + 1e-6)[0] - gentle.speed_accel(x - 1e-6)[0]) / 2e-6
        assert dv == pytest.approx(gentle.speed_accel(x)[1], abs=1e-5)


def test_disturbance_set_exposes_lead_specs_for_the_world():
    ds = make_disturbance(
        ["lead:brake(at=30, decel=6, hold=3)+stopgo(period=10, amp=2)", "actuator:bias(value=1)"],
        seed=1,
    )
    assert [e.name for e in ds.lead_specs] == ["brake", "stopgo"]
    assert ds.sample(31.0) == (1.0, 0.0, 0.0)  # lead events do not enter sample()
    lead = perturb_lead(Constant(v=25.0), ds.lead_specs, seed=1)
    assert lead.speed_accel(29.0)[0] < 25.0 and lead.speed_accel(33.0)[0] < 25.0 - 17.0
    lead_entry = ds.describe()[0]
    assert lead_entry["sup_norm"] is None and "sup_norms" not in ds.sup_norms()
