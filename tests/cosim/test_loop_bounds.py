"""Bounded work before and in the step loop: an ego that cannot depart, and the stop flag.

An ego whose depart is at or after the sumocfg's ``end`` used to make ``reset()``
step SUMO for minutes; now it is refused at once, before SUMO starts. A signal
under ``signals_deferred()`` ends the loop after a whole step, in process.
"""

from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bas_acc.cosim.analytic import AnalyticWorld
from bas_acc.cosim.loop import simulate
from bas_acc.cosim.run import build_controller, resolve_run_config
from bas_acc.cosim.scenarios import load_scenario
from bas_acc.cosim.sumo import SumoWorld, sumocfg_end
from bas_acc.errors import ConfigError
from bas_acc.interrupt import PENDING, signals_deferred
from bas_acc.log import Recorder, read_log

ROOT = Path(__file__).resolve().parents[2]
PAPER = load_scenario("paper").sumocfg.parent


def _late(tmp_path: Path, depart: str, end: str | None = "600") -> Path:
    """A copy of the paper scenario whose ego departs at ``depart`` and whose end is ``end``."""
    folder = tmp_path / "late"
    folder.mkdir()
    shutil.copy(PAPER / "paper.net.xml", folder)
    routes = (PAPER / "paper.rou.xml").read_text()
    ego = '<vehicle id="ego" type="ego_external" route="r_road" depart="0.00"'
    assert ego in routes
    (folder / "late.rou.xml").write_text(routes.replace(ego, ego.replace("0.00", depart)))
    cfg = (PAPER / "paper.sumocfg").read_text().replace("paper.rou.xml", "late.rou.xml")
    cfg = cfg.replace('<end value="600"/>', f'<end value="{end}"/>' if end is not None else "")
    (folder / "late.sumocfg").write_text(cfg)
    return folder / "late.sumocfg"


@pytest.mark.parametrize(
    ("depart", "end", "message"),
    [
        ("1e6", "600", "ego 'ego' departs at t=1e+06 s, not before the end of late.sumocfg "
                       "(end=600 s): it would never drive; give it a depart in [0, 600) s"),
        ("600", "600", "ego 'ego' departs at t=600 s, not before the end of late.sumocfg"),
    ],
)  # fmt: skip
def test_an_ego_departing_after_the_end_is_refused_before_sumo_starts(
    tmp_path, depart, end, message
):
    path = _late(tmp_path, depart, end)
    assert sumocfg_end(path) == float(end)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match="^" + re.escape(message)):
        SumoWorld(path, precheck=False)
    assert time.perf_counter() - t0 < 1.0  # no stepping


def test_the_cli_refuses_it_in_seconds_with_one_line(tmp_path):
    path = _late(tmp_path, "1e6")
    env = dict(os.environ, PYTHONPATH=str(ROOT), TMPDIR=str(tmp_path))
    t0 = time.monotonic()
    res = subprocess.run(
        [sys.executable, "-m", "bas_acc.cli", "run", "--sumo-config", str(path), "--duration",
         "5", "--out", str(tmp_path / "x.mcap")],
        env=env, capture_output=True, text=True, timeout=60,
    )  # fmt: skip
    assert res.returncode == 2 and time.monotonic() - t0 < 30
    assert res.stderr.startswith("error: ego 'ego' departs at t=1e+06 s, not before the end")
    assert res.stderr.count("\n") == 1 and not (tmp_path / "x.mcap").exists()


def test_a_depart_later_than_the_run_allows_is_refused(tmp_path):
    path = _late(tmp_path, "200", end=None)  # no end: SUMO would step until ego departs
    assert sumocfg_end(path) is None
    with pytest.raises(ConfigError, match=re.escape("200 s after the begin of late.sumocfg")):
        SumoWorld(path, precheck=False, max_depart_wait=100.0)
    world = SumoWorld(path, precheck=False, max_depart_wait=300.0)  # within: accepted
    assert world.ego_depart == 200.0


def _paper_run(tmp_path: Path, name: str):
    cfg = resolve_run_config(world="analytic", duration=5.0)
    world = AnalyticWorld(initial=cfg.initial, dt=cfg.dt)
    path = tmp_path / name
    with Recorder(path, cfg.to_dict()) as rec:
        result = simulate(
            world, build_controller(cfg), duration=cfg.duration, tau_d=cfg.tau_d, recorder=rec
        )
    return result, read_log(path)


def test_a_signal_under_signals_deferred_ends_the_loop_after_a_whole_step(tmp_path):
    with signals_deferred() as stop:
        os.kill(os.getpid(), signal.SIGTERM)  # handled at once, in this (the main) thread
        assert PENDING == [signal.SIGTERM]
        result, log = _paper_run(tmp_path, "stopped.mcap")
    assert stop.signum == signal.SIGTERM and PENDING == []
    assert result.reason == "interrupted" and result.steps == 0
    assert result.events[-1]["detail"] == {"reason": "interrupted", "steps": 0, "signal": "SIGTERM"}
    assert not log.truncated and log.counts["/ego/state"] == log.counts["/acc/control"] == 1
    # outside the block nothing is pending: the next run is whole
    result, log = _paper_run(tmp_path, "whole.mcap")
    assert result.reason == "duration" and log.counts["/ego/state"] == 501
