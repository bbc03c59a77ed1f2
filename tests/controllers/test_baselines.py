"""PID, CLF-CBF-QP and IDM in the paper scenario: outcomes, not copies of our own output."""

from __future__ import annotations

import math
import re

import pytest
from acc_plant import M_G, TAU, V_D, run_closed_loop

from bas_acc.controllers import CBFQP, IDM, PID, IDMParams, Observation, idm_acceleration
from bas_acc.errors import ConfigError
from bas_acc.vehicle import resistance

V_L = 10.0


# ---------------------------------------------------------------- PID
@pytest.mark.parametrize("gains", ["K1", "K2"])
def test_pid_without_barrier_violates_the_headway(closed_loop, gains):
    tr = closed_loop(f"pid-{gains}", lambda: PID(gains))
    assert tr.min_h < 0.0
    assert min(tr.D) < 0.0  # it drives through the lead: nothing in the law looks ahead
    assert max(tr.v_f) == pytest.approx(V_D, abs=0.1)


def test_pid_free_road_steady_state_force_is_the_road_load():
    tr = run_closed_loop(PID("K1"), duration=60.0, v_l=None)
    assert tr.F[-1] == pytest.approx(0.1 + 5.0 * V_D + 0.25 * V_D**2, abs=0.5)


def test_pid_takes_three_gains_and_reports_no_barrier():
    c = PID((1000.0, 5.0, 5000.0))
    assert c.gains == (1000.0, 5.0, 5000.0)
    assert PID("K2").gains == (1000.0, 5.0, 5000.0)
    s = c.internal_state()
    assert s["z"] is None and s["beta"] is None


def test_pid_bad_gains():
    with pytest.raises(
        ConfigError,
        match=re.escape("gains must be K1, K2 or three numbers KP,KI,KD, got gains='abc'"),
    ):
        PID("abc")


# ---------------------------------------------------------------- CLF-CBF-QP
@pytest.fixture(scope="module")
def cbf_run(closed_loop):
    ctrl = CBFQP()
    return ctrl, closed_loop("cbf-qp", lambda: ctrl)


def test_cbf_qp_keeps_the_headway_with_bounded_force(cbf_run):
    ctrl, tr = cbf_run
    # Ames et al.'s law settles on the boundary h = 0 (to the QP's tolerance, ~1e-8 m)
    assert tr.min_h > -1e-6
    assert tr.min_time_headway > TAU - 1e-6
    assert tr.max_abs_F <= 0.3 * M_G + 1e-6
    assert ctrl.infeasible_steps == 0


def test_cbf_qp_tracks_vd_then_the_lead(cbf_run):
    _, tr = cbf_run
    free = [i for i in range(len(tr.t)) if tr.h(i) > 10.0]
    assert min(abs(tr.v_f[i] - V_D) for i in free) < 1.0
    assert tr.v_f[-1] == pytest.approx(V_L, abs=0.01)
    assert tr.D[-1] / tr.v_f[-1] == pytest.approx(TAU, abs=1e-3)


def test_cbf_qp_margin_keeps_h_above_it():
    tr = run_closed_loop(CBFQP(margin=1.0, solver="osqp"), duration=40.0)
    assert tr.min_h > 1.0 - 1e-3
    assert tr.max_abs_F <= 0.3 * M_G + 1e-6


def test_cbf_qp_free_road_approaches_vd():
    """The relaxed CLF with the min-force cost approaches v_d only slowly near it: the
    optimal extra force is ~2 p_sc λ |e|³, so after 20 s the speed is still ~0.5 m/s short."""
    tr = run_closed_loop(CBFQP(), duration=20.0, v_l=None)
    assert all(b >= a - 1e-9 for a, b in zip(tr.v_f, tr.v_f[1:], strict=False))
    assert V_D - 0.6 < tr.v_f[-1] < V_D
    assert tr.max_abs_F <= 0.3 * M_G + 1e-6


def test_cbf_qp_infeasible_qp_brakes_fully():
    c = CBFQP(barrier="headway")
    obs = Observation(t=0.0, v_f=30.0, a_f=0.0, F=resistance(30.0), D=55.0, v_l=0.0, a_l=0.0)
    c.reset(obs)
    cmd = c.step(obs, 0.01)  # h = 1 m closing at 30 m/s: no force within bounds can help
    assert c.infeasible_steps == 1
    assert cmd.F == pytest.approx(-0.3 * M_G)
    assert cmd.saturated


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tau_d": -1.0}, "tau_d must be > 0, got tau_d=-1.0"),
        ({"cbf_rate": 0.0}, "cbf_rate must be > 0, got cbf_rate=0.0"),
        ({"barrier": "x"}, "barrier must be force or headway, got barrier='x'"),
        ({"solver": "quadprog"}, "solver must be one of clarabel, osqp, got solver='quadprog'"),
        ({"margin": -1.0}, "margin must be >= 0, got margin=-1.0"),
    ],
)
def test_cbf_qp_bad_configuration(kwargs, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        CBFQP(**kwargs)


# ---------------------------------------------------------------- IDM
def test_idm_follows_without_collision(closed_loop):
    tr = closed_loop("idm", IDM)
    assert min(tr.D) > 2.0  # never closer than the jam distance s0
    assert tr.min_h > 0.0
    assert tr.v_f[-1] == pytest.approx(V_L, abs=0.01)


def test_idm_acceleration_closed_forms():
    p = IDMParams()
    assert idm_acceleration(0.0, None, None, p) == pytest.approx(1.0)  # a on an empty road
    assert idm_acceleration(22.0, None, None, p) == pytest.approx(0.0)  # at v0
    # equilibrium gap behind a lead at the same speed v: s_e = (s0 + vT)/sqrt(1 - (v/v0)^4)
    v = 10.0
    s_e = (2.0 + v * 1.8) / math.sqrt(1 - (v / 22.0) ** 4)
    assert idm_acceleration(v, s_e, v, p) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"tau_d": 0.0}, "tau_d must be > 0, got tau_d=0.0"),
        ({"v_d": -3.0}, "v_d must be > 0, got v_d=-3.0"),
        ({"idm": IDMParams}, "idm must be an IDMParams, got idm=<class"),
    ],
)
def test_idm_bad_configuration(kwargs, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        IDM(**kwargs)


def test_idm_params_bad_values():
    with pytest.raises(ConfigError, match=re.escape("S0 must be >= 0, got S0=-1.0")):
        IDMParams(S0=-1.0)
    with pytest.raises(ConfigError, match=re.escape("DELTA must be > 0, got DELTA=0")):
        IDMParams(DELTA=0)
