import re
import warnings

import numpy as np
import pytest

from bas_acc.core import BasGainWarning, closed_loop_eigenvalues, controllable_subspace, lqr, place
from bas_acc.errors import ConfigError


def test_lqr_scalar_closed_form():
    a, b, q, r = 2.0, 3.0, 5.0, 7.0
    K, S, E = lqr([[a]], [[b]], [[q]], [[r]])
    root = np.sqrt(a * a + b * b * q / r)
    assert S[0, 0] == pytest.approx(r * (a + root) / b**2)
    assert K[0, 0] == pytest.approx((a + root) / b)
    assert E[0] == pytest.approx(-root)


def test_lqr_double_integrator_closed_form():
    K, _, E = lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), [[1.0]])
    np.testing.assert_allclose(K, [[1.0, np.sqrt(3.0)]], rtol=1e-9)
    # s^2 + sqrt(3) s + 1
    np.testing.assert_allclose(np.sort_complex(E), np.sort_complex(np.roots([1, np.sqrt(3), 1])))


def test_closed_loop_eigenvalues_closed_form():
    eig = closed_loop_eigenvalues([[0, 1], [0, 0]], [[0], [1]], [[2.0, 3.0]])
    np.testing.assert_allclose(eig.real, [-2.0, -1.0])


def test_place_controllable_pair():
    K = place([[0, 1], [0, 0]], [[0], [1]], [-1, -2])
    # s^2 + 3 s + 2 -> K = [2, 3]
    np.testing.assert_allclose(K, [[2.0, 3.0]], rtol=1e-9)


# A toy embedded system with an uncontrollable BaS mode: z-row = c A + gamma c, Bz = c B
A0 = np.array([[0.0, 1.0], [1.0, 0.0]])
B0 = np.array([[0.0], [1.0]])
c = np.array([[0.3, -0.2]])
gamma = 1.5
A_BAR = np.block([[A0, np.zeros((2, 1))], [c @ A0 + gamma * c, np.array([[-gamma]])]])
B_BAR = np.vstack([B0, c @ B0])


def test_bas_mode_is_uncontrollable():
    Tc, Tu = controllable_subspace(A_BAR, B_BAR)
    assert Tc.shape[1] == 2
    w = Tu[:, 0] / Tu[2, 0]
    np.testing.assert_allclose(w, [-0.3, 0.2, 1.0], atol=1e-9)  # w = z - c x


def test_place_with_explicit_bas_gain():
    K = place(A_BAR, B_BAR, [-1.5, -2, -3], bas_indices=[2], bas_gain=7.0)
    assert K[0, 2] == pytest.approx(7.0, rel=1e-12)  # solved, so exact only to rounding
    # effective x-gain K_x + k_z c places eig(A0 - B0 K_eff) at {-2, -3}: K_eff = [7, 5]
    np.testing.assert_allclose(K[0, :2] + 7.0 * c[0], [7.0, 5.0], rtol=1e-9)
    np.testing.assert_allclose(closed_loop_eigenvalues(A_BAR, B_BAR, K).real, [-3, -2, -1.5])


def test_place_default_rule_warns_and_is_min_norm():
    with pytest.warns(BasGainWarning, match="bas_gain not given"):
        K = place(A_BAR, B_BAR, [-1.5, -2, -3], bas_indices=[2])
    Tc, Tu = controllable_subspace(A_BAR, B_BAR)
    assert abs((K @ Tu).item()) < 1e-12
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        K2 = place(A_BAR, B_BAR, [-1.5, -2, -3], bas_indices=[2], bas_gain="min_norm")
    np.testing.assert_allclose(K, K2)


def test_zero_bas_gain_warns():
    # the "BaS" state 1 is decoupled and uncontrollable at its own pole -2: the
    # minimum-norm gain has no BaS component at all, which must not pass silently
    A = np.array([[1.0, 0.0], [0.0, -2.0]])
    B = np.array([[1.0], [0.0]])
    with pytest.warns(BasGainWarning, match="zero BaS gain"):
        K = place(A, B, [-1.0, -2.0], bas_indices=[1], bas_gain="min_norm")
    np.testing.assert_allclose(K, [[2.0, 0.0]], atol=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"poles": [-1, -2]}, "poles must hold 3 values, got 2"),
        ({"poles": [-1, -2, -3]}, "poles must include every uncontrollable eigenvalue"),
        ({"poles": [-1.5, -2, -3], "bas_gain": 1.0}, "bas_gain needs bas_indices"),
        ({"poles": [-1.5, -2, -3], "bas_indices": [5]}, "bas_indices must be in [0, 2], got 5"),
        (
            {"poles": [-1.5, -2, -3], "bas_indices": [2], "bas_gain": "big"},
            "bas_gain must be a number, an array or 'min_norm', got 'big'",
        ),
    ],
)
def test_place_errors(kwargs, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        place(A_BAR, B_BAR, **kwargs)


def test_matrix_errors():
    with pytest.raises(ConfigError, match=re.escape("A must be square, got A.shape=(1, 2)")):
        closed_loop_eigenvalues([[1.0, 2.0]], [[1.0]], [[1.0]])
    with pytest.raises(
        ConfigError, match=re.escape("K must have shape (1, 2), got K.shape=(1, 3)")
    ):
        closed_loop_eigenvalues(np.eye(2), [[1.0], [0.0]], [[1.0, 2.0, 3.0]])
    with pytest.raises(ConfigError, match=re.escape("R must be positive definite")):
        lqr(np.eye(1), [[1.0]], [[1.0]], [[-1.0]])
    with pytest.raises(ConfigError, match=re.escape("bas_gain can only be chosen when")):
        place([[0, 1], [0, 0]], [[0], [1]], [-1, -2], bas_indices=[1], bas_gain=1.0)
