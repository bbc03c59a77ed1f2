"""The paper's examples ("Applications Examples", "ISSf and IS3", almost-global example).

Every number asserted here comes from the paper or from a closed form, not from
this package's own output.
"""

import warnings

import numpy as np
import pytest
from scipy.optimize import brentq
from scipy.signal import place_poles

from bas_acc.core import (
    CRUISE_POINT,
    K1,
    K2,
    PAPER_POINT,
    BasGainWarning,
    InverseBarrier,
    LogBarrier,
    SafetyEmbeddedSystem,
    closed_loop_eigenvalues,
    input_constrained_system,
    lqr,
    pidb_eigenvalues,
    place,
)

S = 7.75**2  # h(0)^2 for the obstacle at (2, 2) radius 0.5: h(0) = 8 - 0.25 = 7.75
A_PLANT = np.array([[1.0, -5.0], [0.0, -1.0]])
B_PLANT = np.array([0.0, 1.0])


def obstacle_h(x):
    return np.array([(x[0] - 2) ** 2 + (x[1] - 2) ** 2 - 0.25])


def obstacle_grad(x):
    return np.array([[2 * (x[0] - 2), 2 * (x[1] - 2)]])


def linear_plant(x, u):
    return A_PLANT @ x + B_PLANT * u[0]


def plant_jac(x, u):
    return A_PLANT, B_PLANT[:, None]


@pytest.fixture(scope="module")
def example1():
    return SafetyEmbeddedSystem(
        f=linear_plant,
        h=obstacle_h,
        barrier=InverseBarrier(),
        gamma=1.0,
        x_eq=[0, 0],
        u_eq=[0],
        f_jac=plant_jac,
        h_grad=obstacle_grad,
    )


PAPER_A1 = np.array([[1, -5, 0], [0, -1, 0], [8 / S, -20 / S, -1]])
PAPER_B1 = np.array([[0], [1], [4 / S]])
PAPER_K1_EX1 = np.array([[-2.1143, 5.2857, -4.2902]])  # u = 2.1143 x1 - 5.2857 x2 + 4.2902 z


# ---------------------------------------------------------------- example 1
@pytest.mark.parametrize("method", ["analytic", "numeric"])
def test_ex1_linearization_equals_paper(example1, method):
    A, B = example1.linearize(method=method)
    np.testing.assert_allclose(A, PAPER_A1, atol=1e-8)
    np.testing.assert_allclose(B, PAPER_B1, atol=1e-8)


def test_ex1_paper_gain_places_poles():
    eig = closed_loop_eigenvalues(PAPER_A1, PAPER_B1, PAPER_K1_EX1)
    np.testing.assert_allclose(eig.real, [-3, -2, -1], atol=1e-3)
    np.testing.assert_allclose(eig.imag, 0, atol=1e-9)


def test_ex1_bas_mode_is_uncontrollable_and_scipy_gives_zero_bas_gain():
    # the brief expected a controllable 3-state system: it is not (rank 2), the mode -gamma
    # is fixed. scipy's place_poles still returns a gain, with a zero z-gain.
    C = np.hstack([PAPER_B1, PAPER_A1 @ PAPER_B1, PAPER_A1 @ PAPER_A1 @ PAPER_B1])
    assert np.linalg.matrix_rank(C) == 2
    for method in ("YT", "KNV0"):
        K = place_poles(PAPER_A1, PAPER_B1, [-1, -2, -3], method=method).gain_matrix
        np.testing.assert_allclose(K, [[-2.4, 5.0, 0.0]], atol=1e-9)
    # the paper's gain differs from it only along the uncontrollable direction:
    # K_x + k_z * grad(beta)(0) = [-2.4, 5], grad(beta)(0) = [4, 4] / 7.75^2
    eff = PAPER_K1_EX1[0, :2] + PAPER_K1_EX1[0, 2] * np.array([4.0, 4.0]) / S
    np.testing.assert_allclose(eff, [-2.4, 5.0], atol=1e-4)


def test_ex1_place_reproduces_paper_gain_with_its_bas_gain():
    K = place(PAPER_A1, PAPER_B1, [-1, -2, -3], bas_indices=[2], bas_gain=-4.2902)
    np.testing.assert_allclose(K, PAPER_K1_EX1, atol=5e-5)
    with pytest.warns(BasGainWarning):
        place(PAPER_A1, PAPER_B1, [-1, -2, -3], bas_indices=[2])


def _ex1_initial_conditions():
    # rings around the obstacle centre (2, 2), angles from -30 to 210 degrees, i.e.
    # everything except the sector below the obstacle (see test_ex1_unsafe_below_obstacle)
    for r in (0.75, 1.25, 2.0, 3.0):
        for th in np.radians(np.linspace(-30, 210, 30)):
            yield np.array([2 + r * np.cos(th), 2 + r * np.sin(th)])


def test_ex1_nonlinear_closed_loop_is_safe_and_stabilizing(example1):
    K = PAPER_K1_EX1[0]
    n = 0
    for x0 in _ex1_initial_conditions():
        r = example1.simulate(lambda t, xb: np.array([-K @ xb]), x0, 20.0, rtol=1e-6, atol=1e-9)
        assert r.completed, (x0, r.reason)
        assert r.h.min() > 0
        assert np.linalg.norm(r.x[-1]) < 1e-3, x0
        n += 1
    assert n == 120


def test_ex1_unsafe_below_obstacle(example1):
    # finding: the z feedback has a fixed sign (u = +4.29 z pushes x2 up), so from
    # below the obstacle the paper's law drives the state into it
    K = PAPER_K1_EX1[0]
    r = example1.simulate(lambda t, xb: np.array([-K @ xb]), [2.0, 1.0], 5.0)
    assert r.status == "unsafe"


# ---------------------------------------------------------------- example 2
PAPER_K_EX2 = np.array([[-2.12, 5.29, -0.101, 2.67, -24.97, -4.29]]) * 1e3


@pytest.fixture(scope="module")
def example2():
    return input_constrained_system(
        linear_plant,
        obstacle_h,
        lambda u: np.array([5 - u[0], u[0] + 5]),
        barrier=InverseBarrier(),
        gamma=[1.8, 1.4, 1.0],
        x_eq=[0, 0],
        u_eq=[0],
        f_jac=plant_jac,
        h_grad=obstacle_grad,
        g_grad=lambda u: np.array([[-1.0], [1.0]]),
    )


def test_ex2_linearization_equals_paper(example2):
    A = np.zeros((6, 6))
    A[0, :2] = [1, -5]
    A[1, 1:3] = [-1, 1]
    A[3, 2:4] = [1.8 / 25, -1.8]
    A[4, 2], A[4, 4] = -1.4 / 25, -1.4
    A[5, :3] = [8 / S, -20 / S, 4 / S]
    A[5, 5] = -1
    B = np.array([[0, 0, 1, 1 / 25, -1 / 25, 0]]).T
    Ab, Bb = example2.linearize()
    np.testing.assert_allclose(Ab, A, atol=1e-10)
    np.testing.assert_allclose(Bb, B, atol=1e-10)
    np.testing.assert_allclose(example2.linearize(method="numeric")[0], A, atol=1e-7)


def test_ex2_place_reproduces_paper_gain(example2):
    Ab, Bb = example2.linearize()
    poles = [-2, -3, -1000, -1.8, -1.4, -1]  # the three BaS modes -gamma_i are fixed
    K = place(Ab, Bb, poles, bas_indices=[3, 4, 5], bas_gain=PAPER_K_EX2[0, 3:])
    # the state part agrees with the paper's 3-digit rounding
    np.testing.assert_allclose(K[0, :3], PAPER_K_EX2[0, :3], rtol=6e-3)
    # the paper's rounded gain still gives a stable loop, near the requested poles
    eig = closed_loop_eigenvalues(Ab, Bb, PAPER_K_EX2).real
    np.testing.assert_allclose(eig, [-1000, -3, -2, -1.8, -1.4, -1], rtol=2.5e-2)


@pytest.mark.parametrize("x0", [(4.0, 4.0), (-2.0, 2.0), (1.0, 4.0)])
def test_ex2_input_constraints_hold_where_law1_exceeds_them(example1, example2, x0):
    K1x = PAPER_K1_EX1[0]
    r1 = example1.simulate(lambda t, xb: np.array([-K1x @ xb]), x0, 20.0, rtol=1e-7, atol=1e-9)
    assert np.abs(r1.u).max() > 5.0  # the unconstrained law needs more than the limit
    K = PAPER_K_EX2[0]
    r = example2.simulate(
        lambda t, xb: np.array([-K @ xb]),
        np.array([*x0, 0.0]),
        20.0,
        method="LSODA",
        rtol=1e-8,
        atol=1e-10,
    )
    assert r.completed, r.reason
    assert np.abs(r.x[:, 2]).max() < 5.0
    assert r.h.min() > 0
    assert np.linalg.norm(r.x[-1, :3]) < 1e-2


# ---------------------------------------------------------------- ISSf case study
def test_issf_case_study_bound():
    sys = SafetyEmbeddedSystem(
        f=lambda x, u: np.array([-x[0] + x[0] ** 2 * u[0]]),
        h=lambda x: np.array([2 - x[0]]),
        barrier=InverseBarrier(),
        gamma=1.0,
        x_eq=[0.0],
        u_eq=[0.0],
        h_grad=lambda x: np.array([[-1.0]]),
    )
    # uniformly distributed, exponentially decreasing, held 10 ms, sup-norm 9.585
    rng = np.random.default_rng(7)
    hold, T = 0.01, 10.0
    tk = np.arange(int(T / hold) + 1) * hold
    w = rng.uniform(-1.0, 1.0, tk.size) * np.exp(-0.5 * tk)
    w *= 9.585 / np.abs(w).max()

    def d(t):
        return w[min(int(t / hold), w.size - 1)]

    kz = 2.0
    r = sys.simulate(
        lambda t, xb: np.array([-kz * xb[1] + d(t)]),
        [1.6],
        T,
        max_step=hold / 2,
        rtol=1e-8,
        atol=1e-10,
    )
    assert r.completed, r.reason
    assert r.x.max() < 2.0
    z = r.z[:, 0]
    # closed form of the paper: z = 0.5 x / (2 - x) when z(0) = 1/(2 - x0) - 1/2
    np.testing.assert_allclose(z, 0.5 * r.x[:, 0] / (2 - r.x[:, 0]), atol=1e-6)
    # paper's gain alpha_u(|d|) = (|d| + 0.5)/K_z for |d| >= 0.5; V = z^2/2 decreases
    # whenever |z| > alpha_u, so |z(t)| <= max(|z(0)|, alpha_u(||d||_inf)) for all t
    alpha_u = (9.585 + 0.5) / kz
    assert z[0] == pytest.approx(2.0)
    assert np.abs(z).max() <= max(abs(z[0]), alpha_u)
    assert abs(z[-1]) < 1e-3  # d decays, so z -> 0


# ---------------------------------------------------------------- almost-global example
def test_almost_global_safe_stabilization():
    b0 = 1 / 3.75
    kappa = 1.0
    sys = SafetyEmbeddedSystem(
        f=lambda x, u: u,
        h=lambda x: np.array([(x[0] - 2) ** 2 + x[1] ** 2 - 0.25]),
        barrier=InverseBarrier(),
        gamma=1.0,
        x_eq=[0.0, 0.0],
        u_eq=[0.0, 0.0],
        h_grad=lambda x: np.array([[2 * (x[0] - 2), 2 * x[1]]]),
    )
    assert sys.beta_offset[0] == pytest.approx(b0)

    def ctrl(t, xb):
        x, z = xb[:2], xb[2]
        g_z = -((z + b0) ** 2) * np.array([2 * (x[0] - 2), 2 * x[1]])
        return -x - kappa * g_z * z

    # saddle on the half-line: x' = -x + 2 kappa z (z + b0)^2 (x - 2) = 0, z = 1/h - b0
    def on_line(x):
        z = 1 / ((x - 2) ** 2 - 0.25) - b0
        return -x + 2 * kappa * z * (z + b0) ** 2 * (x - 2)

    saddle = brentq(on_line, 2.5 + 1e-6, 10.0)
    for X in np.linspace(-1, 5, 13):
        for Y in np.linspace(-2, 2, 9):
            x0 = np.array([X, Y])
            if sys.safety(x0)[0] <= 0.05:
                continue
            r = sys.simulate(ctrl, x0, 30.0, rtol=1e-6, atol=1e-10)
            assert r.completed and r.h.min() > 0, (x0, r.reason)
            if Y == 0.0 and X > 2.5:
                assert r.x[-1, 0] == pytest.approx(saddle, abs=1e-4)
                assert abs(r.x[-1, 1]) < 1e-9
            else:
                assert np.linalg.norm(r.x[-1]) < 1e-3, x0


# ---------------------------------------------------------------- two robots
DELTA = 0.1
START = np.array([-1.0, 0.1, 1.0, -0.1])
TARGET = np.array([1.0, -0.1, -1.0, 0.1])


def robots_h(x):
    xi, xj = x[:2], x[2:]
    return np.array(
        [np.sum((xi - xj) ** 2) - DELTA**2, np.sum(xi**2) - 0.25**2, np.sum(xj**2) - 0.25**2]
    )


def robots_grad(x):
    xi, xj = x[:2], x[2:]
    d = xi - xj
    return np.array([[*(2 * d), *(-2 * d)], [*(2 * xi), 0, 0], [0, 0, *(2 * xj)]])


@pytest.fixture(scope="module")
def robots():
    return SafetyEmbeddedSystem(
        f=lambda x, u: u,
        h=robots_h,
        barrier=LogBarrier(),
        gamma=1.0,
        x_eq=TARGET,
        u_eq=np.zeros(4),
        f_jac=lambda x, u: (np.zeros((4, 4)), np.eye(4)),
        h_grad=robots_grad,
    )


def test_robots_lqr_about_target_runs_into_obstacle(robots):
    # finding: with one LQR gain from the linearization at the target, the BaS feedback
    # pushes each robot along grad h at its target, i.e. towards the obstacle on the way
    A, B = robots.linearize()
    K, _, E = lqr(A, B, np.eye(7), np.eye(4))
    assert np.all(E.real < 0)
    xe = robots.x_bar_eq
    r = robots.simulate(lambda t, xb: -K @ (xb - xe), START, 10.0)
    assert r.status == "unsafe"


def test_robots_swap_with_relinearized_lqr(robots):
    # LQR (Q = I7, R = I4) recomputed about the current state at each evaluation
    xe = robots.x_bar_eq
    b0 = robots.beta_offset

    def ctrl(t, xb):
        # closed form of the linearization at x (f = u, z = beta(x) - beta0, u = 0):
        # A = [[0, 0], [gamma B'(h) dh, -gamma I]], B = [[I], [B'(h) dh]], B'(h) = -1/(h(1+h))
        x = xb[:4]
        h = robots_h(x)
        dbeta = (-1.0 / (h * (1.0 + h)))[:, None] * robots_grad(x)
        A = np.zeros((7, 7))
        A[4:, :4] = dbeta
        A[4:, 4:] = -np.eye(3)
        B = np.vstack([np.eye(4), dbeta])
        K, _, _ = lqr(A, B, np.eye(7), np.eye(4))
        return -K @ (xb - xe)

    # the closed form agrees with the package's linearization at some state
    x_test = np.array([-0.5, 0.4, 0.6, -0.3])
    local = SafetyEmbeddedSystem(
        f=robots.f,
        h=robots_h,
        barrier=LogBarrier(),
        gamma=1.0,
        x_eq=x_test,
        u_eq=np.zeros(4),
        beta0=b0,
        f_jac=robots.f_jac,
        h_grad=robots_grad,
    )
    A_pkg, B_pkg = local.linearize()
    hx = robots_h(x_test)
    np.testing.assert_allclose(
        B_pkg[4:], (-1.0 / (hx * (1.0 + hx)))[:, None] * robots_grad(x_test), rtol=1e-9
    )

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = robots.simulate(ctrl, START, 40.0, mode="computed", rtol=1e-6, atol=1e-9)
    assert r.completed, r.reason
    np.testing.assert_allclose(r.x[-1], TARGET, atol=1e-3)
    dist = np.linalg.norm(r.x[:, :2] - r.x[:, 2:], axis=1)
    assert dist.min() > DELTA
    assert np.linalg.norm(r.x[:, :2], axis=1).min() > 0.25
    assert np.linalg.norm(r.x[:, 2:], axis=1).min() > 0.25


# ---------------------------------------------------------------- ACC
PAPER_EIGS = {
    "K1": ["-29.2765", "-2.1121", "-1.0349", "-0.0004"],
    "K2": ["-2.7977", "-2.133", "-0.1987", "-0.0217"],
}
GAINS = {"K1": K1, "K2": K2}


@pytest.mark.parametrize("name", ["K1", "K2"])
def test_acc_eigenvalues_at_paper_point_within_half_percent(name):
    paper = np.array([float(v) for v in PAPER_EIGS[name]])
    out = pidb_eigenvalues(GAINS[name], gamma=1.0, point=PAPER_POINT)
    ours = np.sort([e[0] for e in out["eigenvalues"]])
    assert all(abs(e[1]) < 1e-12 for e in out["eigenvalues"])
    np.testing.assert_allclose(ours, np.sort(paper), rtol=5e-3)


@pytest.mark.parametrize("name", ["K1", "K2"])
def test_acc_exact_drag_rate_matches_every_printed_digit(name):
    out = pidb_eigenvalues(GAINS[name], point=PAPER_POINT, drag_rate="exact")
    ours = np.sort([e[0] for e in out["eigenvalues"]])
    for value, text in zip(ours, sorted(PAPER_EIGS[name], key=float), strict=True):
        decimals = len(text.split(".")[1])
        assert abs(value - float(text)) <= 0.5 * 10.0**-decimals, (value, text)


def test_acc_cruise_point_barrier_mode_is_minus_gamma():
    for gains in (K1, K2):
        eig = [e[0] for e in pidb_eigenvalues(gains, point=CRUISE_POINT)["eigenvalues"]]
        assert min(abs(e + 1.0) for e in eig) < 1e-3
        assert min(abs(e + 2.1121) for e in eig) > 0.5
