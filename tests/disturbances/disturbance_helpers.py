"""Helpers of the disturbance tests: hypothesis settings and spec strategies, sampling."""

import numpy as np
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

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
