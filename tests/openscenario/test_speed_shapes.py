"""A lead through a cubic, a sinusoidal and a linear-by-distance speed change, against closed forms.

``data/shapes.xosc`` chains the transitions with the storyboard's triggers: simulation
time (rising edge), an action's end transition with a delay, a speed condition on the
lead itself (which overwrites the running event). The expected speeds are computed
here from the file's numbers, on the run's step times.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from bas_acc.config import resolve_run_config
from bas_acc.cosim.run import run
from bas_acc.log.reader import read_log

SHAPES = Path(__file__).parent / "data" / "shapes.xosc"
DT = 0.01


def expected_lead_speed(t_grid):
    """The file's lead speed on ``t_grid`` and the times the brake starts and the run ends."""
    v = np.full_like(t_grid, 20.0)
    # cubic from 20 to 12 m/s over 4 s, from t = 2 s (SimulationTime >= 2, rising)
    tau = np.clip((t_grid - 2.0) / 4.0, 0.0, 1.0)
    cubic = 20.0 - 8.0 * (3 * tau**2 - 2 * tau**3)
    v = np.where(t_grid >= 2.0, cubic, v)
    # sinusoidal +6 m/s at a peak acceleration of 2 m/s²: T = pi * 6 / (2 * 2), from the
    # cubic's end (t = 6 s) + the condition's delay of 1 s
    t_sin, T_sin = 7.0, math.pi * 6.0 / 4.0

    def sinus(t):
        tau = np.clip((t - t_sin) / T_sin, 0.0, 1.0)
        return 12.0 + 6.0 * (1.0 - np.cos(np.pi * tau)) / 2.0

    v = np.where(t_grid >= t_sin, sinus(t_grid), v)
    # linear to 20/4 m/s over 50 m, from the first step where the lead is above 17.9 m/s
    k = np.argmax((t_grid >= t_sin) & (sinus(t_grid) > 17.9))
    t_b, v_b = t_grid[k], float(sinus(t_grid[k]))
    T_lin = 50.0 / ((v_b + 5.0) / 2.0)
    lin = v_b + (5.0 - v_b) * np.clip((t_grid - t_b) / T_lin, 0.0, 1.0)
    v = np.where(t_grid >= t_b, lin, v)
    t_done = t_grid[np.argmax(t_grid >= t_b + T_lin - 1e-9)]
    return v, t_b, t_done + 2.0  # the stop trigger: completeState + 2 s


def test_lead_speed_follows_each_shape(tmp_path):
    out = tmp_path / "shapes.mcap"
    cfg = resolve_run_config(world="openscenario", scenario_file=str(SHAPES), dt=DT,
                             out=str(out))  # fmt: skip
    result = run(cfg).result
    assert result.reason == "stop_trigger"
    log = read_log(out)
    lead = log.topic("/lead/state")
    t, v = lead["t"], lead["v"]
    grid = np.round(t / DT) * DT
    expected, t_brake, t_end = expected_lead_speed(grid)
    np.testing.assert_allclose(v, expected, atol=1e-9)
    assert log.duration_s == pytest.approx(t_end, abs=1e-6)
    events = [e for e in log.events if e["kind"] == "storyboard"]
    by = {(e["detail"]["name"], e["detail"]["transition"]): e["t"] for e in events}
    assert by[("SlowCubic", "start")] == pytest.approx(2.0, abs=1e-9)
    assert by[("FasterSinusoidal", "start")] == pytest.approx(7.0, abs=1e-9)
    assert by[("BrakeLinear", "start")] == pytest.approx(t_brake, abs=1e-9)
    assert by[("Faster", "stop")] == pytest.approx(t_brake, abs=1e-9)  # overwritten
    # the ego's controller is active from t = 0: PIDB, not the file, drives it
    assert by[("ActivateController", "activate")] == 0.0


def test_init_places_the_lead_at_the_freespace_gap():
    """LongitudinalDistanceAction freespace: lead rear bumper 60 m ahead of the ego's front."""
    from bas_acc.cosim.world import world_class

    cfg = resolve_run_config(world="openscenario", scenario_file=str(SHAPES), record=False)
    world = world_class("openscenario").from_config(cfg)
    snap = world.reset()
    assert snap.D == pytest.approx(60.0, abs=1e-12)
    # the ego's front: s = 10 plus the box's front (centre 1.5 + length 5 / 2)
    assert snap.ego_x == pytest.approx(10.0 + 1.5 + 2.5, abs=1e-12)
    assert snap.lead.x == pytest.approx(snap.ego_x + 60.0, abs=1e-12)
    assert (snap.ego_v, snap.lead.v) == (18.0, 20.0)
