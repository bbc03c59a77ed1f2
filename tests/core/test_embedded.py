import re

import numpy as np
import pytest

from bas_acc.core import (
    InverseBarrier,
    LogBarrier,
    SafetyEmbeddedSystem,
    input_constrained_system,
    linearize,
)
from bas_acc.errors import ConfigError, UnsafeInitialStateError


def pendulum(x, u):
    return np.array([x[1], -np.sin(x[0]) - 0.1 * x[1] + u[0]])


def pendulum_jac(x, u):
    return np.array([[0.0, 1.0], [-np.cos(x[0]), -0.1]]), np.array([[0.0], [1.0]])


def disk_h(x):
    return np.array([(x[0] - 1.0) ** 2 + (x[1] - 0.5) ** 2 - 0.2**2])


def disk_grad(x):
    return np.array([[2 * (x[0] - 1.0), 2 * (x[1] - 0.5)]])


def disk_hess(x):
    return np.array([[[2.0, 0.0], [0.0, 2.0]]])


@pytest.mark.parametrize("barrier", [InverseBarrier(), LogBarrier()])
def test_analytic_and_numeric_jacobians_agree(barrier):
    sys = SafetyEmbeddedSystem(
        f=pendulum,
        h=disk_h,
        barrier=barrier,
        gamma=2.0,
        x_eq=[0.0, 0.0],
        u_eq=[0.0],
        f_jac=pendulum_jac,
        h_grad=disk_grad,
    )
    assert sys.check_jacobians(atol=1e-7) < 1e-7


def test_jacobians_agree_away_from_equilibrium_with_hessian():
    sys = SafetyEmbeddedSystem(
        f=pendulum,
        h=disk_h,
        barrier=InverseBarrier(),
        gamma=1.0,
        x_eq=[0.3, -0.4],
        u_eq=[0.7],
        f_jac=pendulum_jac,
        h_grad=disk_grad,
        h_hess=disk_hess,
    )
    assert sys.jacobian_mismatch() < 1e-7


def test_generic_linearize_matches_closed_form():
    A, B = linearize(pendulum, [np.pi, 0.0], [0.0])
    np.testing.assert_allclose(A, [[0, 1], [1, -0.1]], atol=1e-8)
    np.testing.assert_allclose(B, [[0], [1]], atol=1e-10)


def test_paper_formula_for_linearized_bas_row():
    # Abar row = phi(b0) dh A + gamma dbeta, Bbar row = phi(b0) dh B (paper)
    A = np.array([[0.0, 1.0], [-2.0, -3.0]])
    B = np.array([0.0, 1.0])
    sys = SafetyEmbeddedSystem(
        f=lambda x, u: A @ x + B * u[0],
        h=disk_h,
        barrier=InverseBarrier(),
        gamma=0.5,
        x_eq=[0.0, 0.0],
        u_eq=[0.0],
    )
    h0 = 1.0 + 0.25 - 0.04
    dh = np.array([-2.0, -1.0])
    Ab, Bb = sys.linearize()
    np.testing.assert_allclose(Ab[2, :2], -(dh @ A) / h0**2 + 0.5 * (-dh / h0**2), rtol=1e-6)
    assert Ab[2, 2] == pytest.approx(-0.5)
    assert Bb[2, 0] == pytest.approx(-(dh @ B) / h0**2, rel=1e-6)


def test_integrated_z_equals_computed_z_from_default_initial_state():
    sys = SafetyEmbeddedSystem(
        f=pendulum, h=disk_h, barrier=InverseBarrier(), gamma=1.0, x_eq=[0.0, 0.0], u_eq=[0.0]
    )
    x0 = np.array([0.2, 1.0])
    t = np.linspace(0, 3, 31)

    def ctrl(t, xb):
        return np.array([-xb[0] - xb[1]])

    r1 = sys.simulate(ctrl, x0, 3.0, t_eval=t)
    r2 = sys.simulate(ctrl, x0, 3.0, t_eval=t, mode="computed")
    assert r1.completed and r2.completed
    np.testing.assert_allclose(r1.z, r2.z, atol=1e-6)
    np.testing.assert_allclose(r1.z[:, 0], 1.0 / r1.h[:, 0] - 1.0 / (1.25 - 0.04), atol=1e-6)


def test_mismatched_z0_converges_to_barrier():
    # paper Lemma 1: the error z + beta0 - beta decays (here h is almost constant)
    sys = SafetyEmbeddedSystem(
        f=lambda x, u: np.zeros(1),
        h=lambda x: np.array([1.0 + x[0]]),
        barrier=InverseBarrier(),
        gamma=2.0,
        x_eq=[0.0],
        u_eq=[0.0],
    )
    r = sys.simulate(lambda t, xb: np.zeros(1), [1.0], 5.0, z0=[0.3], t_eval=[5.0])
    # z_tilde(t) = z_tilde(0) e^{-gamma t}, z_tilde(0) = 0.3 - (0.5 - 1.0) = 0.8
    assert r.z[-1, 0] - (0.5 - 1.0) == pytest.approx(0.8 * np.exp(-10.0), abs=1e-6)


def test_unsafe_run_stops_with_reason():
    sys = SafetyEmbeddedSystem(
        f=lambda x, u: u,
        h=lambda x: np.array([1.0 - x[0]]),
        barrier=InverseBarrier(),
        gamma=1.0,
        x_eq=[0.0],
        u_eq=[0.0],
    )
    r = sys.simulate(lambda t, xb: np.array([1.0]), [0.0], 5.0, mode="computed")
    assert r.status == "unsafe"
    # x = t reaches h = 0 at t = 1
    t_hit = float(re.search(r"t=([0-9.e-]+)", r.reason).group(1))
    assert t_hit == pytest.approx(1.0, rel=1e-4)
    assert r.reason.startswith("unsafe: h <= 0 at t=")


def test_diverging_state_stops_with_reason():
    sys = SafetyEmbeddedSystem(
        f=lambda x, u: x,
        h=lambda x: np.array([1e12 - x[0]]),
        barrier=InverseBarrier(),
        gamma=1.0,
        x_eq=[0.0],
        u_eq=[0.0],
    )
    r = sys.simulate(lambda t, xb: np.zeros(1), [1.0], 100.0, state_bound=1e6)
    assert r.status == "diverged"
    t_hit = float(re.search(r"t=([0-9.e+-]+) s", r.reason).group(1))
    assert t_hit == pytest.approx(np.log(1e6), rel=1e-2)


def test_input_constrained_system_structure():
    sys = input_constrained_system(
        lambda x, u: np.array([x[0] + u[0]]),
        lambda x: np.array([3.0 - x[0]]),
        lambda u: np.array([2.0 - u[0], u[0] + 2.0]),
        barrier=InverseBarrier(),
        gamma=[1.0, 1.0, 1.0],
        x_eq=[0.0],
        u_eq=[0.0],
    )
    assert (sys.n_x, sys.n_z, sys.n_u) == (2, 3, 1)
    Ab, Bb = sys.linearize()
    np.testing.assert_allclose(Ab[:2, :2], [[1, 1], [0, 0]], atol=1e-9)
    np.testing.assert_allclose(Bb[:2, 0], [0, 1], atol=1e-9)
    # g1 = 2 - u: Bbar = phi(1/2) * (-1) = 1/4 ; g2 = u + 2: -1/4
    np.testing.assert_allclose(Bb[2:4, 0], [0.25, -0.25], rtol=1e-6)


def _sys(**kw):
    args = dict(
        f=lambda x, u: u,
        h=lambda x: np.array([1.0 - x[0]]),
        barrier=InverseBarrier(),
        gamma=1.0,
        x_eq=[0.0],
        u_eq=[0.0],
    )
    args.update(kw)
    return SafetyEmbeddedSystem(**args)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"gamma": -1.0}, "gamma must be > 0, got gamma=-1.0"),
        ({"gamma": [1.0, 2.0]}, "gamma must be a scalar or one value per constraint, got 2"),
        ({"x_eq": [np.nan]}, "x_eq must be finite, got x_eq=[nan]"),
        ({"x_eq": [2.0]}, "h(x_eq) must be > 0 to define beta0 = B(h(x_eq)), got h(x_eq)=[-1.0]"),
        (
            {"barrier": [InverseBarrier(), InverseBarrier()]},
            "barrier must be one operator or one per constraint, got 2 operators for 1",
        ),
        ({"barrier": "inverse"}, "barrier must implement BarrierOperator"),
    ],
)
def test_config_errors(kwargs, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        _sys(**kwargs)


def test_simulate_errors():
    sys = _sys()
    ctrl = lambda t, xb: np.zeros(1)  # noqa: E731
    with pytest.raises(
        UnsafeInitialStateError, match=re.escape("h(x0) must be > 0, got h(x0)=[-1.0]")
    ):
        sys.simulate(ctrl, [2.0], 1.0)
    with pytest.raises(ConfigError, match=re.escape("t_final must be > 0, got t_final=0.0")):
        sys.simulate(ctrl, [0.0], 0.0)
    with pytest.raises(ConfigError, match=re.escape("mode must be 'integrated' or 'computed'")):
        sys.simulate(ctrl, [0.0], 1.0, mode="exact")
    with pytest.raises(ConfigError, match=re.escape("method must be one of")):
        sys.simulate(ctrl, [0.0], 1.0, method="Euler")
    with pytest.raises(
        ConfigError, match=re.escape("analytic linearization needs f_jac and h_grad")
    ):
        sys.linearize(method="analytic")
    with pytest.raises(ConfigError, match=re.escape("method must be one of 'auto', 'analytic'")):
        sys.linearize(method="exact")
