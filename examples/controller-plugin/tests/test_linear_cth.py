"""The plugin's own CI: bas_acc's checker, then what only this controller promises."""

import pytest
from bas_acc_linear_cth import LinearCTH

from bas_acc.controllers import Observation
from bas_acc.errors import ConfigError
from bas_acc.testing import check_controller
from bas_acc.vehicle import resistance


def test_it_keeps_the_controller_contract():
    """What every bas_acc run relies on, checked by bas_acc itself."""
    check_controller(LinearCTH)  # the declared defaults
    check_controller(LinearCTH, k1=0.3, s0=4.0)


def test_a_bad_gain_is_refused_before_anything_runs():
    """The declared domain of k1 (> 0) is checked by its Option."""
    with pytest.raises(ConfigError, match=r"k1 must be > 0"):
        check_controller(LinearCTH, k1=0.0)


def test_at_the_cth_gap_and_the_leads_speed_it_commands_no_acceleration():
    """The law's equilibrium: D = s0 + tau*v at the lead's speed."""
    c = LinearCTH(v_d=30.0, tau_d=1.8, k1=0.23, k2=0.07, kv=0.4, s0=2.0, a_max=2.0, a_brake=4.0)
    v = 20.0
    obs = Observation(t=0.0, v_f=v, a_f=0.0, F=resistance(v), D=2.0 + 1.8 * v, v_l=v, a_l=0.0)
    c.reset(obs)
    assert c.step(obs, 0.01).a_cmd == pytest.approx(0.0, abs=1e-9)
