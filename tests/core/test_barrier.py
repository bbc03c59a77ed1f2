import math
import re

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from bas_acc.core import BarrierOperator, InverseBarrier, LogBarrier

etas = st.floats(min_value=1e-3, max_value=1e3)


def test_inverse_closed_forms():
    b = InverseBarrier()
    assert b.value(4.0) == 0.25
    assert b.derivative(2.0) == -0.25
    assert b.inverse(0.25) == 4.0
    assert b.phi(3.0) == -9.0
    assert b.phi_prime(3.0) == -6.0


def test_log_closed_forms():
    b = LogBarrier()
    assert b.value(1.0) == pytest.approx(math.log(2.0))
    assert b.derivative(1.0) == pytest.approx(-0.5)
    assert b.inverse(math.log(2.0)) == pytest.approx(1.0)
    # phi(y) = 2 - 2 cosh(y); at y = log 2: 2 - (2 + 1/2) = -1/2 = B'(1)
    assert b.phi(math.log(2.0)) == pytest.approx(-0.5)
    assert b.phi_prime(0.0) == 0.0


@pytest.mark.parametrize("barrier", [InverseBarrier(), LogBarrier()])
@given(eta=etas)
def test_inverse_and_composition(barrier, eta):
    y = barrier.value(eta)
    assert barrier.inverse(y) == pytest.approx(eta, rel=1e-9)
    assert barrier.phi(y) == pytest.approx(barrier.derivative(eta), rel=1e-8)


@pytest.mark.parametrize("barrier", [InverseBarrier(), LogBarrier()])
@given(eta=etas)
def test_derivative_matches_central_difference(barrier, eta):
    step = 1e-6 * eta
    num = (barrier.value(eta + step) - barrier.value(eta - step)) / (2 * step)
    assert barrier.derivative(eta) == pytest.approx(num, rel=1e-5)


@pytest.mark.parametrize("barrier", [InverseBarrier(), LogBarrier()])
def test_phi_prime_matches_central_difference(barrier):
    for y in (0.1, 0.5, 2.0):
        num = (barrier.phi(y + 1e-6) - barrier.phi(y - 1e-6)) / 2e-6
        assert barrier.phi_prime(y) == pytest.approx(num, rel=1e-6)


@pytest.mark.parametrize("barrier", [InverseBarrier(), LogBarrier()])
def test_blows_up_at_boundary(barrier):
    assert barrier.value(1e-9) > 10.0
    assert np.all(np.diff(barrier.value(np.array([1e-3, 1e-2, 1e-1, 1.0]))) < 0)


def test_protocol_accepts_user_barrier():
    class Shifted:
        name = "shifted"

        def value(self, eta):
            return 1.0 / np.asarray(eta) + 1.0

        def derivative(self, eta):
            return -1.0 / np.asarray(eta) ** 2

        def inverse(self, y):
            return 1.0 / (np.asarray(y) - 1.0)

        def phi(self, y):
            return -((np.asarray(y) - 1.0) ** 2)

        def phi_prime(self, y):
            return -2.0 * (np.asarray(y) - 1.0)

    assert isinstance(Shifted(), BarrierOperator)
    assert isinstance(InverseBarrier(), BarrierOperator)
    assert not isinstance(object(), BarrierOperator)
    assert re.fullmatch("inverse|log", InverseBarrier().name)
