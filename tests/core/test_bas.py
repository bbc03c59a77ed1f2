import re

import numpy as np
import pytest

from bas_acc.core import (
    InverseBarrier,
    LogBarrier,
    aggregate_safety,
    aggregate_safety_gradient,
    barrier_state_from_state,
    barrier_state_rate,
)
from bas_acc.errors import ConfigError


def test_inverse_rate_matches_paper_formula():
    # paper ACC: zdot = -(z+b0)^2 * Lfh - gamma (z + b0 - 1/h)
    h, lie, z, b0, g = 10.0, 3.0, 0.2, 0.05, 1.5
    expected = -((z + b0) ** 2) * lie - g * (z + b0 - 1 / h)
    got = barrier_state_rate(InverseBarrier(), [h], [lie], [z], [b0], [g])
    assert got[0] == pytest.approx(expected)


def test_rate_vanishes_on_exact_barrier_state_when_h_constant():
    h = np.array([2.0, 5.0])
    b0 = np.array([0.1, 0.3])
    z = barrier_state_from_state(InverseBarrier(), h, b0)
    np.testing.assert_allclose(z, [0.5 - 0.1, 0.2 - 0.3])
    rate = barrier_state_rate(InverseBarrier(), h, [0.0, 0.0], z, b0, [1.0, 2.0])
    np.testing.assert_allclose(rate, 0.0, atol=1e-15)


def test_rate_equals_beta_dot_on_exact_barrier_state():
    # with z = beta - beta0 the gamma term vanishes and zdot = B'(h) * Lfh
    h, lie = 0.7, -2.0
    b = LogBarrier()
    z = barrier_state_from_state(b, [h], [0.4])
    rate = barrier_state_rate(b, [h], [lie], z, [0.4], [3.0])
    assert rate[0] == pytest.approx(-1.0 / (h * (1 + h)) * lie)


def test_multiple_states_with_different_operators():
    ops = [InverseBarrier(), LogBarrier()]
    rate = barrier_state_rate(ops, [1.0, 1.0], [1.0, 1.0], [0.0, 0.0], [1.0, np.log(2.0)], 1.0)
    np.testing.assert_allclose(rate, [-1.0, -0.5])


def test_aggregate_safety_closed_form():
    assert aggregate_safety([2.0, 2.0]) == pytest.approx(1.0)
    assert aggregate_safety([1.0, 2.0, 2.0]) == pytest.approx(0.5)
    assert aggregate_safety([3.0, -1.0]) <= 0.0


def test_aggregate_gradient_matches_finite_difference():
    def hs(x):
        return np.array([x[0] + 2.0, 3.0 - x[1], x[0] * x[1] + 4.0])

    def grads(x):
        return np.array([[1.0, 0.0], [0.0, -1.0], [x[1], x[0]]])

    x = np.array([0.3, -0.4])
    g = aggregate_safety_gradient(hs(x), grads(x))
    e = 1e-6
    num = [
        (aggregate_safety(hs(x + e * d)) - aggregate_safety(hs(x - e * d))) / (2 * e)
        for d in np.eye(2)
    ]
    np.testing.assert_allclose(g, num, rtol=1e-6)


def test_errors():
    with pytest.raises(
        ConfigError, match=re.escape("h must hold at least one constraint, got h=[]")
    ):
        aggregate_safety([])
    with pytest.raises(
        ConfigError, match=re.escape("barrier must be one operator or one per constraint, got 1")
    ):
        barrier_state_rate([InverseBarrier()], [1.0, 2.0], [0, 0], [0, 0], [0, 0], 1.0)
    with pytest.raises(ConfigError, match=re.escape("grad_h must have one row per constraint")):
        aggregate_safety_gradient([1.0, 2.0], [[1.0, 0.0]])
