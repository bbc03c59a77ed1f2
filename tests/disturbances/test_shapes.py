"""bas_acc.disturbances.shapes: declared sup-norms bound the realizations; held draws."""

import numpy as np
import pytest
from disturbance_helpers import FAST, GRID, channel_specs, holds, samples, seeds
from hypothesis import example, given
from hypothesis import strategies as st

from bas_acc.disturbances import make_disturbance, parse_disturbance, realize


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
