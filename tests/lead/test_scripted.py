import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from bas_acc.errors import ConfigError
from bas_acc.lead.parse import parse_lead_profile
from bas_acc.lead.scripted import (
    Brake,
    Constant,
    Cycle,
    Piecewise,
    Sinusoid,
    Steps,
)


def test_brake_distance_matches_closed_form():
    p = Brake(v=30, decel=8, at=10, hold=5, accel=2)
    # stopping distance v²/(2·decel) during the brake phase
    t_stop = 10 + 30 / 8
    dist = quad(lambda t: p.speed_accel(t)[0], 10, t_stop, limit=200)[0]
    assert dist == pytest.approx(30**2 / (2 * 8), rel=1e-6)
    assert p.speed_accel(t_stop + 1)[0] == 0.0
    assert p.speed_accel(1e4) == (30, 0.0)


def test_acceleration_is_the_derivative_of_speed():
    for p in (
        Brake(),
        Sinusoid(mean=15, amp=5, period=20),
        Steps(t=(5, 20), v=(10, 15, 5), accel=2),
    ):
        for t in np.linspace(0.3, 60, 97):
            v1, a = p.speed_accel(t)
            v2, _ = p.speed_accel(t + 1e-6)
            if abs((v2 - v1) / 1e-6 - a) > 1e-3:  # allowed only at a kink
                assert abs(p.speed_accel(t - 1e-3)[1] - p.speed_accel(t + 1e-3)[1]) > 0


def test_cycle_from_csv(tmp_path):
    f = tmp_path / "cycle.csv"
    f.write_text("time,speed\n0,0\n10,20\n20,20\n")
    c = Cycle.from_csv(f)
    assert c.speed_accel(5) == (10.0, 2.0)
    assert c.speed_accel(30) == (20.0, 0.0)
    f.write_text("0,0\n10,-1\n")
    message = "speed must be in [0, 100] m/s, got -1.0 at t=10.0"
    with pytest.raises(ConfigError, match=re.escape(message)):
        Cycle.from_csv(f)


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("warp(v=3)", "lead must be one of constant, steps, sinusoid, brake, piecewise, cycle"),
        ("constant(speed=3)", "lead constant takes v, got 'speed=3'"),
        ("brake(decel=-1)", "lead brake decel must be a finite number > 0 and <= 100"),
        ("sinusoid(mean=5, amp=6)", "lead sinusoid amp must be <= mean"),
        ("steps(t=1;2, v=3)", "lead steps need one more speed than times"),
        ("constant(v=fast)", "lead values must be numbers"),
        ("cycle(path=/nonexistent.csv)", "lead cycle path must be an existing CSV file"),
    ],
)
def test_bad_specs(spec, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        parse_lead_profile(spec)


def test_piecewise_distance_is_the_trapezoid_area():
    p = parse_lead_profile("piecewise(t=0;5;8.75;12.75;27.75, v=30;30;0;0;30)")
    dist = quad(lambda t: p.speed_accel(t)[0], 0, 40, points=[5, 8.75, 12.75, 27.75], limit=200)[0]
    area = 30 * 5 + 0.5 * 30 * 3.75 + 0 + 0.5 * 30 * 15 + 30 * (40 - 27.75)
    assert dist == pytest.approx(area, rel=1e-9)
    assert parse_lead_profile(p.spec) == p


def test_spec_round_trips():
    for spec in (
        "constant(v=12)",
        "sinusoid(mean=15, amp=5, period=20)",
        "brake(v=30, decel=8, at=10, hold=5, accel=2)",
    ):
        p = parse_lead_profile(spec)
        assert parse_lead_profile(p.spec) == p
    assert math.isclose(parse_lead_profile("constant").v0(), 10.0)


@settings(max_examples=200, deadline=None)
@given(
    st.lists(st.floats(min_value=0.001, max_value=1e4), min_size=2, max_size=5, unique=True),
    st.lists(st.floats(min_value=0.0, max_value=60.0), min_size=6, max_size=6),
    st.floats(min_value=1e-3, max_value=20.0),
)
def test_spec_round_trips_every_float(times, speeds, x):
    # the text form is logged as the resolved run configuration: it must give back the
    # very profile, not one rounded to a few digits
    times = sorted(times)
    profiles = [
        Steps(t=tuple(times), v=tuple(speeds[: len(times) + 1]), accel=x),
        Piecewise(times=(0.0, *times), speeds=tuple(speeds[: len(times) + 1])),
        Sinusoid(mean=speeds[0] + x, amp=x, period=times[-1]),
        Brake(v=speeds[0], decel=x, at=times[0], hold=times[-1], accel=x),
        Constant(v=speeds[1]),
    ]
    for p in profiles:
        assert parse_lead_profile(p.spec) == p, p.spec
