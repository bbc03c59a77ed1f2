import json
import re

import numpy as np
import pytest

from bas_acc.core import (
    CRUISE_POINT,
    K1,
    K2,
    PAPER_POINT,
    AccLinearizationPoint,
    acc_embedded_system,
    cruise_point,
    paper_point,
    parse_gains,
    pidb_control,
    pidb_eigenvalues,
)
from bas_acc.errors import ConfigError
from bas_acc.vehicle import PAPER_VEHICLE


def hand_jacobian(gains, *, vf, lie_h, beta0, gamma=1.0, tau=1.8, c=1.0):
    """Closed-loop Jacobian on (v_f, D, int_e, a_f, z), written out from the paper's equations."""
    kp, ki, kd, kb = gains
    M, f1, f2 = 1650.0, 5.0, 0.25
    A = np.zeros((5, 5))
    A[0, 3] = 1.0  # v_f' = a_f
    A[1, 0] = -1.0  # D' = v_l - v_f
    A[2, 0] = 1.0  # (int e)' = v_f - v_d
    A[3] = [-kp / M, 0.0, -ki / M, -(kd + f1 + c * f2 * vf) / M, -kb / M]
    # z' = -(z+b0)^2 (v_l - v_f - tau a_f) - gamma (z + b0 - 1/(D - tau v_f))
    A[4] = [
        beta0**2 + gamma * tau * beta0**2,
        -gamma * beta0**2,
        0.0,
        tau * beta0**2,
        -2 * beta0 * lie_h - gamma,
    ]
    return A


def test_presets_and_parse():
    assert K1 == (50000.0, 5.0, 50000.0, 50000.0)
    assert K2 == (1000.0, 5.0, 5000.0, 50000.0)
    assert parse_gains("K1") == K1
    assert parse_gains(" k2 ") == K2
    assert parse_gains("1,2,3.5,4e3") == (1.0, 2.0, 3.5, 4000.0)


@pytest.mark.parametrize("text", ["K3", "1,2,3", "1,2,x,4", "", "1,2,3,4,5"])
def test_parse_gains_errors(text):
    with pytest.raises(
        ConfigError,
        match=re.escape(f"gains must be K1, K2 or four numbers KP,KI,KD,KB, got gains={text!r}"),
    ):
        parse_gains(text)


def test_parse_gains_non_finite():
    with pytest.raises(ConfigError, match=re.escape("gains must be finite, got gains='1,2,inf,4'")):
        parse_gains("1,2,inf,4")


def test_points():
    assert PAPER_POINT.h(1.8) == pytest.approx(39.6)
    assert PAPER_POINT.lie_h(1.8) == pytest.approx(22.0)
    assert CRUISE_POINT.h(1.8) == pytest.approx(39.6)
    assert CRUISE_POINT.lie_h(1.8) == 0.0
    assert paper_point(2.0, 10.0).h(2.0) == pytest.approx(20.0)
    assert cruise_point(2.0, 10.0).v_l == 10.0


def test_embedded_system_jacobians_agree():
    for drag in ("paper", "exact"):
        sys = acc_embedded_system(drag_rate=drag)
        assert sys.check_jacobians(atol=1e-8) < 1e-8


def test_pidb_control_law():
    xb = np.array([20.0, 23.0, 100.0, 0.5, 0.1, 0.01])
    # -(KP*1 + KI*0.5 + KD*0.1 + KB*0.01) for K2
    assert pidb_control(K2, xb) == pytest.approx(-(1000 + 2.5 + 500 + 500))


@pytest.mark.parametrize("point", [PAPER_POINT, CRUISE_POINT])
@pytest.mark.parametrize("gains", [K1, K2])
@pytest.mark.parametrize(("drag", "c"), [("paper", 1.0), ("exact", 2.0)])
def test_eigenvalues_match_hand_built_jacobian(point, gains, drag, c):
    out = pidb_eigenvalues(gains, point=point, drag_rate=drag)
    A = hand_jacobian(gains, vf=point.v_f, lie_h=point.lie_h(1.8), beta0=1 / 39.6, c=c)
    hand = np.sort(np.linalg.eigvals(A).real)
    hand = hand[np.abs(hand) > 1e-9]  # drop the conserved D + int_e mode
    ours = np.sort([e[0] for e in out["eigenvalues"]])
    np.testing.assert_allclose(ours, hand, rtol=1e-9)
    assert out["linearization"]["zero_mode"]["removed"] is True


def test_barrier_mode_closed_form():
    # z row decouples to leading order: barrier mode ~ -gamma - 2 beta0 L_f h
    out = pidb_eigenvalues(K1, gamma=1.0)
    eig = [e[0] for e in out["eigenvalues"]]
    expected = -1.0 - 2.0 / 39.6 * 22.0
    assert min(abs(e - expected) for e in eig) < 1e-3
    out_cruise = pidb_eigenvalues(K1, point=CRUISE_POINT)
    assert min(abs(e[0] + 1.0) for e in out_cruise["eigenvalues"]) < 1e-3


def test_eigenvalue_report_is_json_and_explicit():
    out = pidb_eigenvalues(K2, gamma=1.0)
    text = json.dumps(out, allow_nan=False)
    back = json.loads(text)
    assert back["gains"] == list(K2)
    assert back["gamma"] == 1.0
    lin = back["linearization"]
    assert lin["v_f"] == 22.0 and lin["v_l"] == 44.0 and lin["D"] == pytest.approx(79.2)
    assert lin["beta0"] == pytest.approx(1 / 39.6)
    assert lin["L_f_h"] == pytest.approx(22.0)
    assert lin["states_kept"] == ["v_f", "D", "int_e", "a_f", "z"]
    assert len(back["eigenvalues"]) == 4


def test_acc_errors():
    with pytest.raises(ConfigError, match=re.escape("gamma must be > 0, got gamma=-1.0")):
        pidb_eigenvalues(K1, gamma=-1.0)
    with pytest.raises(ConfigError, match=re.escape("tau_d must be > 0, got tau_d=0.0")):
        acc_embedded_system(tau_d=0.0)
    with pytest.raises(ConfigError, match=re.escape("drag_rate must be 'paper' or 'exact'")):
        acc_embedded_system(drag_rate="approx")
    with pytest.raises(ConfigError, match=re.escape("point must be safe, h = D - tau_d*v_f > 0")):
        acc_embedded_system(point=AccLinearizationPoint(v_l=20.0, v_f=20.0, D=10.0))
    with pytest.raises(ConfigError, match=re.escape("v_f must be a finite number, got v_f=nan")):
        AccLinearizationPoint(v_l=1.0, v_f=float("nan"), D=10.0)
    with pytest.raises(ConfigError, match=re.escape("gains must be four finite numbers")):
        pidb_eigenvalues((1.0, 2.0, 3.0))
    assert PAPER_VEHICLE.M == 1650.0


@pytest.mark.parametrize("gains", [K1, K2])
def test_paper_scenario_keeps_time_headway(gains):
    # paper scenario: v_l = 10 (constant), v_f(0) = 18, D(0) = 150, v_d = 22 > v_l
    sys = acc_embedded_system()
    r = sys.simulate(
        lambda t, xb: np.array([pidb_control(gains, xb)]),
        [10.0, 18.0, 150.0, 0.0, 0.0],
        60.0,
        method="LSODA",
        rtol=1e-8,
        atol=1e-10,
    )
    assert r.completed, r.reason
    assert r.h.min() > 0
    assert np.min(r.x[:, 2] / r.x[:, 1]) > 1.8  # time headway D / v_f above tau_d
    assert r.x[-1, 1] == pytest.approx(10.0, abs=0.05)  # ends following the lead's speed
