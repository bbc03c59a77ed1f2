"""End-to-end runs through `bas_acc.cosim.run`, judged on the MCAP log read back."""

import json
import re

import numpy as np
import pytest

from bas_acc.analysis import summarize
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.errors import ConfigError, UnsafeInitialStateError
from bas_acc.log import read_log

TAU = 1.8


@pytest.fixture(scope="module")
def k2_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("run") / "k2.mcap"
    run(resolve_run_config(world="analytic", gains="K2"), out=path)
    return read_log(path)


def test_logged_h_is_gap_minus_tau_times_speed(k2_log):
    gap, ego = k2_log.topic("/acc/gap"), k2_log.topic("/ego/state")
    assert np.array_equal(gap["t"], ego["t"])
    np.testing.assert_allclose(gap["h"], gap["D"] - TAU * ego["v"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(gap["time_headway"], gap["D"] / ego["v"], rtol=1e-12)


def test_gap_is_the_integral_of_the_speed_difference(k2_log):
    lead, ego, gap = (
        k2_log.topic("/lead/state"),
        k2_log.topic("/ego/state"),
        k2_log.topic("/acc/gap"),
    )
    t = ego["t"]
    dv = lead["v"] - ego["v"]
    integral = np.concatenate(([0.0], np.cumsum(0.5 * (dv[1:] + dv[:-1]) * np.diff(t))))
    # trapezoid vs the RK4/Simpson integration inside the worlds: O(dt²·|ȧ|)
    np.testing.assert_allclose(gap["D"] - gap["D"][0], integral, atol=2e-3)


def test_paper_scenario_k2_is_safe_and_settles_behind_the_lead(k2_log):
    gap, ego, lead = (
        k2_log.topic("/acc/gap"),
        k2_log.topic("/ego/state"),
        k2_log.topic("/lead/state"),
    )
    assert gap["h"].min() > 0.0
    assert ego["v"].max() > 22.0 - 0.5  # cruises towards v_d while the road is free
    tail = ego["t"] > 80.0
    assert np.abs(ego["v"][tail] - lead["v"][tail]).max() < 0.05
    assert (gap["D"][tail] / ego["v"][tail]).min() >= TAU
    s = summarize(k2_log)
    assert s["violations"]["count"] == 0 and s["collisions"] == 0
    assert s["duration_s"] == pytest.approx(100.0)


def test_pid_without_barrier_violates_the_headway(tmp_path):
    out = run(
        resolve_run_config(world="analytic", controller="pid", duration=30.0),
        out=tmp_path / "p.mcap",
    )
    s = summarize(read_log(out.path))
    assert s["violations"]["count"] >= 1 and s["min_h_m"] < 0.0


def test_sumo_and_analytic_worlds_agree_on_the_paper_scenario(tmp_path, k2_log):
    out = run(
        resolve_run_config(world="sumo", scenario="paper", gains="K2"), out=tmp_path / "s.mcap"
    )
    sumo = read_log(out.path)
    a, s = k2_log.topic("/ego/state"), sumo.topic("/ego/state")
    # SUMO inserts ego during its first step: its clock starts one dt later
    v_sumo = np.interp(a["t"], s["t"] - s["t"][0], s["v"])
    rms = float(np.sqrt(np.mean((v_sumo - a["v"]) ** 2)))
    assert rms < 0.1
    min_h_a, min_h_s = summarize(k2_log)["min_h_m"], summarize(sumo)["min_h_m"]
    assert min_h_s == pytest.approx(min_h_a, rel=0.01)


def test_unsafe_initial_state_is_refused_before_the_run():
    with pytest.raises(UnsafeInitialStateError, match=re.escape("initial state must be safe")):
        resolve_run_config(world="analytic", initial="10,18,30")


def test_bad_gains_are_refused_before_the_run():
    with pytest.raises(ConfigError, match=re.escape("gains must be K1, K2 or four numbers")):
        resolve_run_config(world="analytic", gains="fast")


def test_cli_run_json_prints_one_object(cli, tmp_path):
    p = cli.process(
        "run",
        "--world",
        "analytic",
        "--duration",
        "20",
        "--out",
        str(tmp_path / "a.mcap"),
        "--json",
    )
    assert p.returncode == 0, p.stderr
    obj = json.loads(p.stdout)
    assert obj["path"] == str(tmp_path / "a.mcap")
    for key in (
        "duration_s",
        "topics",
        "min_h_m",
        "min_time_headway_s",
        "violations",
        "collisions",
        "max_abs_z",
        "max_abs_accel_g",
        "config",
    ):
        assert key in obj
    assert obj["topics"]["/ego/state"] == 2001


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--dt", "-1"), "error: dt must be in (0, 1] s, got dt=-1.0"),
        (
            ("--gains", "1,2"),
            "error: gains must be K1, K2 or four numbers KP,KI,KD,KB, got gains='1,2'",
        ),
        (("--initial", "10,18,20"), "error: initial state must be safe"),
        (
            ("--world", "moon"),
            "error: world must be one of analytic, highway, openscenario, sumo or "
            "package.module:Class, got world='moon'",
        ),
        (("--scenario", "nowhere", "--world", "sumo"), "error: unknown scenario 'nowhere'"),
    ],
)
def test_cli_bad_input_is_one_line_and_exit_2(cli, tmp_path, args, message):
    p = cli.process("run", "--world", "analytic", *args, "--out", str(tmp_path / "x.mcap"))
    assert p.returncode == 2
    assert p.stderr.strip().startswith(message) and p.stderr.strip().count("\n") == 0
    assert p.stdout == ""
