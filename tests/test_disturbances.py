import json
import math
import pickle
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from bas_acc.disturbances import (
    Decaying,
    Uniform,
    make_disturbance,
    parse_disturbance,
    perturb_lead,
    realize,
)
from bas_acc.errors import ConfigError
from bas_acc.lead.scripted import Brake, Constant
from bas_acc.vehicle import FollowerState, step_follower

FAST = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow])
GRID = np.arange(0, 20001) * 0.001  # 0 .. 20 s, dense

# ------------------------------------------------------------------ strategies

amps = st.floats(0.0, 1e5, allow_nan=False)
holds = st.integers(1, 2000).map(lambda n: n / 1000.0)  # 1 ms .. 2 s
periods = st.floats(0.05, 30.0)
seeds = st.integers(0, 2**32)


@st.composite
def shape_specs(draw):
    """A random single-term shape spec, as text."""
    kind = draw(st.sampled_from(["uniform", "decaying", "sine", "step", "pulse", "gauss", "bias"]))
    a, h = draw(amps), draw(holds)
    if kind == "uniform":
        return f"uniform(amp={a!r}, hold={h!r})"
    if kind == "decaying":
        return f"decaying(amp={a!r}, hold={h!r}, rate={draw(st.floats(0, 5))!r})"
    if kind == "sine":
        return f"sine(amp={a!r}, period={draw(periods)!r}, phase={draw(st.floats(-7, 7))!r})"
    if kind == "step":
        return f"step(amp={a!r}, at={draw(st.floats(0, 25))!r})"
    if kind == "pulse":
        p = draw(periods)
        w = p * draw(st.floats(0.01, 1.0))
        return f"pulse(amp={a!r}, period={p!r}, width={w!r}, at={draw(st.floats(0, 5))!r})"
    if kind == "gauss":
        return f"gauss(sigma={a!r}, clip={draw(amps)!r}, hold={h!r})"
    return f"bias(value={draw(st.floats(-1e5, 1e5))!r})"


channels = st.sampled_from(["actuator", "sensor_D", "sensor_v"])


@st.composite
def channel_specs(draw):
    terms = draw(st.lists(shape_specs(), min_size=1, max_size=3))
    return f"{draw(channels)}:" + "+".join(terms)


def samples(ds, t):
    return np.array([ds.sample(float(x)) for x in t])


# ------------------------------------------------------------------ sup-norms


@FAST
@given(spec=channel_specs(), seed=seeds)
@example(  # found by hypothesis in CI: over the float sum by 5e-12 at 3.3e4
    spec="actuator:gauss(sigma=7532.0, clip=28972.062748292254, hold=0.001)+bias(value=3796.0)"
    "+gauss(sigma=1.0, clip=1.1605961890672916, hold=0.001)",
    seed=0,
)
def test_realized_sup_never_exceeds_declared_sup_norm(spec, seed):
    ds = make_disturbance([spec], seed=seed, dt=0.01)
    (channel,) = ds.sup_norms()
    slot = {"actuator": 0, "sensor_D": 1, "sensor_v": 2}[channel]
    d = realize(ds, GRID, [seed])[channel][0]
    # the terms are summed in floating point: allow rounding relative to the size (a sum
    # near 3e4 is off by more than 1e-12 after three additions)
    assert np.max(np.abs(d)) <= ds.sup_norms()[channel] * (1 + 1e-12) + 1e-12
    # the scalar path too, on a coarser grid
    s = samples(ds, GRID[::37])[:, slot]
    assert np.max(np.abs(s)) <= ds.describe()[0]["sup_norm"] * (1 + 1e-12) + 1e-12


@FAST
@given(amp=st.floats(1e-3, 1e6), hold=holds, seed=seeds)
def test_uniform_comes_close_to_its_bound(amp, hold, seed):
    # 400 independent draws: P(all |u| < 0.9) = 0.9**400 ~ 5e-19
    ds = make_disturbance([f"actuator:uniform(amp={amp!r}, hold={hold!r})"], seed=seed)
    t = (np.arange(400) + 0.5) * hold
    d = realize(ds, t, [seed])["actuator"][0]
    assert np.max(np.abs(d)) >= 0.9 * amp
    assert len(np.unique(d)) == 400  # one fresh draw per block


@FAST
@given(
    amp=st.floats(0.0, 1e6),
    hold=holds,
    rate=st.floats(0.0, 3.0),
    seed=seeds,
)
def test_decaying_is_bounded_by_its_envelope(amp, hold, rate, seed):
    ds = make_disturbance([f"actuator:decaying(amp={amp!r}, hold={hold!r}, rate={rate!r})"],
                          seed=seed)  # fmt: skip
    t = GRID[::7]
    d = samples(ds, t)[:, 0]
    envelope = amp * np.exp(-rate * t)  # independent of the module's code
    assert np.all(np.abs(d) <= envelope * (1 + 1e-12))


def test_sum_sup_norm_merges_biases():
    cd = parse_disturbance("sensor_D:gauss(sigma=0.5, clip=1.5)+bias(value=0.2)+bias(value=-0.5)")
    assert cd.sup_norm == pytest.approx(1.5 + 0.3)
    assert parse_disturbance("sensor_v:gauss(sigma=0, clip=2)").sup_norm == 0.0
    ds = make_disturbance(
        ["actuator:sine(amp=3, period=2)", "actuator:step(amp=4, at=1)", "sensor_v:bias(value=-1)"],
        seed=0,
    )
    assert ds.sup_norms() == {"actuator": 7.0, "sensor_v": 1.0}


# ------------------------------------------------------------------ seeding


@FAST
@given(spec=channel_specs(), seed=seeds)
def test_same_seed_same_realization_whatever_the_call_pattern(spec, seed):
    t = np.sort(np.random.default_rng(seed % 1000).uniform(0, 20, 300))
    a = samples(make_disturbance([spec], seed=seed), t)
    b = samples(make_disturbance([spec], seed=seed), t[::-1])[::-1]  # sampled backwards
    c = make_disturbance([spec], seed=seed)
    c.sample(17.3)  # extra calls change nothing
    assert np.array_equal(a, b)
    assert np.array_equal(a, samples(c, t))


@FAST
@given(amp=st.floats(1e-3, 1e6), hold=holds, seed=seeds)
def test_different_seeds_differ(amp, hold, seed):
    spec = [f"sensor_D:uniform(amp={amp!r}, hold={hold!r})"]
    t = np.arange(50) * hold
    r = realize(spec, t, [seed, seed + 1])["sensor_D"]
    assert not np.array_equal(r[0], r[1])


@FAST
@given(
    kind=st.sampled_from(["uniform", "gauss", "decaying"]),
    amp=st.floats(1e-3, 1e6),
    hold=holds,
    seed=seeds,
)
def test_realization_independent_of_sampling_grid(kind, amp, hold, seed):
    extra = {"uniform": "", "gauss": f", clip={amp!r}", "decaying": ", rate=0.1"}[kind]
    first = "sigma" if kind == "gauss" else "amp"
    spec = [f"actuator:{kind}({first}={amp!r}, hold={hold!r}{extra})"]
    coarse = make_disturbance(spec, seed=seed, dt=0.01)
    fine = make_disturbance(spec, seed=seed, dt=0.001)
    # the step times each world produces: k·dt
    a = [coarse.sample(k * 0.01)[0] for k in range(2000)]
    b = [fine.sample(j * 0.001)[0] for j in range(20000)][::10]
    assert a == b


def test_stream_is_numpys_pcg64_of_seed_channel_term_chunk():
    # independent of the module: the documented derivation, straight from NumPy
    ds = make_disturbance(["actuator:uniform(amp=2, hold=0.5)"], seed=42)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([42, 1, 0, 0])))
    u = -1.0 + 2.0 * rng.random(3)
    assert [ds.sample(t)[0] for t in (0.0, 0.5, 1.2)] == list(2 * u)
    assert ds.describe()[0]["terms"][0]["stream"] == [42, 1, 0]


def test_other_channels_and_biases_leave_a_realization_unchanged():
    t = np.arange(0, 10, 0.01)
    base = realize(["actuator:uniform(amp=5, hold=0.1)"], t, [7])["actuator"]
    more = realize(
        ["sensor_D:uniform(amp=1)", "actuator:bias(value=1)+uniform(amp=5, hold=0.1)"], t, [7]
    )["actuator"]
    assert np.allclose(more - 1.0, base, rtol=0, atol=1e-14)
    # an amplitude sweep with one seed scales one realization
    big = realize(["actuator:uniform(amp=50, hold=0.1)"], t, [7])["actuator"]
    assert np.allclose(big, 10 * base, rtol=1e-15, atol=0)


def test_a_set_pickles_to_the_same_realization():
    ds = make_disturbance(["sensor_v:gauss(sigma=0.2, clip=0.5, hold=0.05)"], seed=11, dt=0.01)
    again = pickle.loads(pickle.dumps(ds))
    t = np.arange(0, 5, 0.01)
    assert np.array_equal(samples(ds, t), samples(again, t))


def test_hold_zero_means_one_draw_per_control_step():
    ds = make_disturbance(["actuator:uniform(amp=1)"], seed=3, dt=0.02)
    assert ds.describe()[0]["terms"][0]["hold"] == 0.02
    d = [ds.sample(k * 0.02)[0] for k in range(200)]
    assert len(set(d)) == 200
    assert (
        make_disturbance(["actuator:uniform(amp=1)"], seed=3).describe()[0]["terms"][0]["hold"]
        == 0.01
    )  # DEFAULT_DT without a dt


# ------------------------------------------------------------------ realize


@FAST
@given(
    specs=st.lists(channel_specs(), min_size=1, max_size=3),
    force=st.one_of(st.none(), shape_specs()),
    seed_list=st.lists(seeds, min_size=1, max_size=4),
)
def test_realize_equals_sample_elementwise(specs, force, seed_list):
    if force is not None:
        specs = [*specs, f"actuator_force:{force}"]
    t = np.arange(0, 1500) * 0.01
    r = realize(specs, t, seed_list, dt=0.01)
    for i, s in enumerate(seed_list):
        got = samples(make_disturbance(specs, seed=s, dt=0.01), t)
        for j, name in enumerate(("actuator", "sensor_D", "sensor_v")):
            assert np.array_equal(got[:, j], r[name][i]), name


# ------------------------------------------------------------------ actuator_force


def test_actuator_force_is_carried_exactly_by_the_integrated_force():
    dt = 0.01
    spec = ["actuator_force:step(amp=800, at=1.5)+uniform(amp=300, hold=0.25)+bias(value=50)"]
    ds = make_disturbance(spec, seed=5, dt=dt)
    n = 1000
    t = np.arange(n + 1) * dt
    # the loop: F(k+1) = F(k) + dt·u(k), here with a zero command
    fs, F = FollowerState(0.0, 20.0, 100.0), [100.0]
    for k in range(n):
        fs = step_follower(fs, ds.sample(k * dt)[0], dt)
        F.append(fs.F)
    offset = np.array(F) - 100.0
    # independent closed form of d_F at the step times t_k > 0 (d_F(0) = 0: enters in step 1)
    rng = np.random.Generator(np.random.PCG64(np.random.SeedSequence([5, 2, 0, 0])))
    u = 300 * (-1.0 + 2.0 * rng.random(100))[np.floor(t / 0.25 + 1e-9).astype(int)]
    expected = np.where(t >= 1.5, 800.0, 0.0) + u + 50.0
    expected[0] = 0.0
    assert np.allclose(offset, expected, rtol=0, atol=1e-9)
    assert np.allclose(realize(ds, t, [5])["actuator_force"][0], expected, rtol=0, atol=1e-12)
    entry = ds.describe()[0]
    assert entry["sup_norm"] == 1150.0 and entry["u_sup_norm_bound"] == 2 * 1150.0 / dt


# ------------------------------------------------------------------ lead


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


# ------------------------------------------------------------------ parser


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


def test_describe_is_strict_json():
    ds = make_disturbance(
        [
            "actuator:uniform(amp=10*M*g, hold=0.1)",
            "sensor_D:gauss(sigma=0.5, clip=1.5)+bias(value=0.2)",
            "sensor_v:sine(amp=0.3, period=5)",
            "actuator_force:step(amp=100, at=2)",
            "lead:brake(at=30, decel=6, hold=3)",
        ],
        seed=9,
        dt=0.01,
    )
    out = json.loads(json.dumps(ds.describe(), allow_nan=False))
    assert [e["channel"] for e in out] == [
        "actuator", "sensor_D", "sensor_v", "actuator_force", "lead"
    ]  # fmt: skip
    assert out[0]["terms"][0] == {
        "shape": "uniform", "amp": 161865.0, "hold": 0.1, "sup_norm": 161865.0,
        "stream": [9, 1, 0],
    }  # fmt: skip
    assert out[1]["sup_norm"] == pytest.approx(1.7)
    assert ds.sup_norms()["actuator"] == 161865.0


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


def test_bad_arguments():
    with pytest.raises(ConfigError, match=re.escape("seed must be an integer >= 0, got seed=-1")):
        make_disturbance(["actuator:bias(value=1)"], seed=-1)
    with pytest.raises(ConfigError, match=re.escape("dt must be a finite number > 0 [s], got")):
        make_disturbance(["actuator:bias(value=1)"], seed=0, dt=0)
    with pytest.raises(
        ConfigError,
        match=re.escape(
            "disturbance channel actuator_force needs the control period: pass dt to "
            "make_disturbance, got dt=None for 'actuator_force:bias(value=1)'"
        ),
    ):
        make_disturbance(["actuator_force:bias(value=1)"], seed=0)
    with pytest.raises(
        ConfigError,
        match=re.escape("disturbance uniform hold must be a finite number > 0, got hold=0"),
    ):
        Uniform(amp=1.0, hold=0)
    with pytest.raises(ConfigError, match=re.escape("disturbance decaying rate must be")):
        Decaying(amp=1.0, hold=0.1, rate=math.nan)
    with pytest.raises(ConfigError, match=re.escape("perturb_lead takes lead specs only")):
        perturb_lead(Constant(v=1.0), ["actuator:bias(value=1)"])
