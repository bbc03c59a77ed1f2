"""bas_acc.disturbances.parse: values with M and g, canonical text, hold=0, exact errors."""

import re

import pytest

from bas_acc.disturbances import make_disturbance, parse_disturbance
from bas_acc.errors import ConfigError


def test_constants_resolve():
    assert parse_disturbance("actuator:uniform(amp=10*M*g, hold=0.1)").terms[0].amp == 161865.0
    assert parse_disturbance("actuator:uniform(amp=M*g/2, hold=.1)").terms[0].amp == (
        1650 * 9.81 / 2
    )
    assert parse_disturbance("sensor_v:bias(value=-1.5e-1)").terms[0].value == -0.15
    assert parse_disturbance(" sensor_D : gauss( sigma = 0.5 , clip=1.5 ) + bias(value=0.2) ")


def test_canonical_spec_parses_back_to_the_same_disturbance():
    text = "sensor_D:gauss(sigma=0.5, clip=1.5)+pulse(amp=2, period=3, width=0.5)"
    cd = parse_disturbance(text, dt=0.01)
    assert parse_disturbance(cd.spec) == cd
    assert cd.spec == (
        "sensor_D:gauss(sigma=0.5, clip=1.5, hold=0.01)+pulse(amp=2, period=3, width=0.5, at=0)"
    )


def test_hold_zero_means_one_draw_per_control_step():
    ds = make_disturbance(["actuator:uniform(amp=1)"], seed=3, dt=0.02)
    assert ds.describe()[0]["terms"][0]["hold"] == 0.02
    d = [ds.sample(k * 0.02)[0] for k in range(200)]
    assert len(set(d)) == 200
    assert (
        make_disturbance(["actuator:uniform(amp=1)"], seed=3).describe()[0]["terms"][0]["hold"]
        == 0.01
    )  # DEFAULT_DT without a dt


ERRORS = [
    (
        "actuatr:uniform(amp=1)",
        "disturbance channel must be one of actuator, actuator_force, sensor_D, sensor_v, lead, "
        "got 'actuatr' in 'actuatr:uniform(amp=1)'",
    ),
    (
        "actuator:unifrom(amp=1)",
        "disturbance shape on actuator must be one of uniform, decaying, sine, step, pulse, "
        "gauss, bias, got 'unifrom' in 'actuator:unifrom(amp=1)'",
    ),
    (
        "lead:uniform(amp=1)",
        "lead behaviour must be one of brake, stopgo, got 'uniform' in 'lead:uniform(amp=1)'",
    ),
    (
        "actuator:uniform(amplitude=1)",
        "disturbance uniform takes amp, hold, got parameter 'amplitude' in "
        "'actuator:uniform(amplitude=1)'",
    ),
    (
        "actuator:uniform(hold=1)",
        "disturbance uniform is missing amp (required: amp; optional: hold) in "
        "'actuator:uniform(hold=1)'",
    ),
    (
        "lead:brake(at=3)",
        "disturbance lead brake is missing decel, hold (required: at, decel, hold; "
        "optional: accel) in 'lead:brake(at=3)'",
    ),
    (
        "actuator:uniform(amp=-1)",
        "disturbance uniform amp must be a finite number >= 0, got amp=-1.0 in "
        "'actuator:uniform(amp=-1)'",
    ),
    (
        "sensor_D:gauss(sigma=1, clip=2, hold=-0.1)",
        "disturbance gauss hold must be a finite number >= 0, got hold=-0.1 in "
        "'sensor_D:gauss(sigma=1, clip=2, hold=-0.1)'",
    ),
    (
        "actuator:sine(amp=1, period=0)",
        "disturbance sine period must be a finite number > 0, got period=0.0 in "
        "'actuator:sine(amp=1, period=0)'",
    ),
    (
        "actuator:pulse(amp=1, period=1, width=2)",
        "disturbance pulse width must be in (0, period=1], got width=2.0 in "
        "'actuator:pulse(amp=1, period=1, width=2)'",
    ),
    (
        "lead:brake(at=1, decel=0, hold=1)",
        "disturbance lead brake decel must be a finite number > 0, got decel=0.0 in "
        "'lead:brake(at=1, decel=0, hold=1)'",
    ),
    (
        "actuator:uniform(amp=1, amp=2)",
        "disturbance uniform amp given twice in 'actuator:uniform(amp=1, amp=2)'",
    ),
    (
        "actuator:uniform(amp=x)",
        "disturbance uniform amp must be a number or a product/quotient of numbers, M and g, "
        "got amp='x' in 'actuator:uniform(amp=x)'",
    ),
    (
        "actuator:uniform(amp=2+3)",
        "disturbance uniform amp must be a number or a product/quotient of numbers, M and g, "
        "got amp='2+3' in 'actuator:uniform(amp=2+3)'",
    ),
    (
        "actuator:uniform(amp=__import__('os'))",
        "disturbance spec must be CHANNEL:SHAPE(NAME=VALUE, ...)[+SHAPE(...)], "
        "got \"uniform(amp=__import__('os'))\" at column 10 in \"actuator:uniform(amp=__import__('os'))\"",  # noqa: E501
    ),
    (
        "actuator:uniform(amp=1/0)",
        "disturbance uniform amp divides by zero in 'actuator:uniform(amp=1/0)'",
    ),
    (
        "actuator:uniform(amp=1e400)",
        "disturbance uniform amp must be finite, got amp=inf in 'actuator:uniform(amp=1e400)'",
    ),
    (
        "actuator:uniform(amp 1)",
        "disturbance uniform parameters must be NAME=VALUE, got 'amp 1' in "
        "'actuator:uniform(amp 1)'",
    ),
    (
        "actuator uniform(amp=1)",
        "disturbance spec must be CHANNEL:SHAPE(NAME=VALUE, ...)[+SHAPE(...)], "
        "got 'actuator uniform(amp=1)'",
    ),
    (
        "actuator:uniform(amp=1",
        "disturbance spec must be CHANNEL:SHAPE(NAME=VALUE, ...)[+SHAPE(...)], "
        "got 'uniform(amp=1' at column 10 in 'actuator:uniform(amp=1'",
    ),
    (
        "actuator:uniform(amp=1)+",
        "disturbance spec must be CHANNEL:SHAPE(NAME=VALUE, ...)[+SHAPE(...)], "
        "got end of text in 'actuator:uniform(amp=1)+'",
    ),
    (
        "actuator:uniform(amp=1) junk",
        "disturbance spec must be CHANNEL:SHAPE(NAME=VALUE, ...)[+SHAPE(...)], "
        "got 'junk' at column 25 in 'actuator:uniform(amp=1) junk'",
    ),
    (
        "sensor_vl:bias(value=1)",
        "disturbance channel sensor_vl (measured lead speed) is not supported yet: the loop's "
        "Disturbance.sample returns (actuator, sensor_D, sensor_v), got 'sensor_vl:bias(value=1)'",
    ),
]


@pytest.mark.parametrize(("spec", "message"), ERRORS, ids=[s for s, _ in ERRORS])
def test_bad_spec_messages(spec, message):
    with pytest.raises(ConfigError, match=re.escape(message) + "$"):
        make_disturbance([spec], seed=0, dt=0.01)
