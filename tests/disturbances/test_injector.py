"""bas_acc.disturbances.injector: seeding, realize equals sample, actuator_force, describe."""

import json
import math
import pickle
import re

import numpy as np
import pytest
from disturbance_helpers import (
    FAST,
    channel_specs,
    holds,
    samples,
    seeds,
    shape_specs,
)
from hypothesis import given
from hypothesis import strategies as st

from bas_acc.disturbances import Decaying, Uniform, make_disturbance, perturb_lead, realize
from bas_acc.errors import ConfigError
from bas_acc.lead.scripted import Constant
from bas_acc.vehicle import FollowerState, step_follower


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
