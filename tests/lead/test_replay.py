"""``mcap(path=RUN.mcap)``: a logged run's lead replayed in the analytic world.

Judged against real runs: a SUMO run's follower is reproduced by replaying its lead
with the same controller, an analytic run's exactly; logs written by the real
recorder with lead changes, gaps and a late lead show where a replay ends; hostile
files are refused before anything runs.
"""

from __future__ import annotations

import math
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from mcap.writer import Writer

from bas_acc.analysis import summarize
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.errors import ConfigError
from bas_acc.lead.parse import parse_lead_profile
from bas_acc.lead.replay import McapReplay, replay_mcap
from bas_acc.log import Recorder, read_log

TAU = 1.8


def lead_of(path) -> str:
    return f"mcap(path={path})"


# -- real runs: SUMO and analytic, replayed ------------------------------------------------


@pytest.fixture(scope="module", params=["paper", "emergency_brake"])
def sumo_log(request, tmp_path_factory):
    path = tmp_path_factory.mktemp("sumo") / f"{request.param}.mcap"
    run(resolve_run_config(world="sumo", scenario=request.param, gains="K2"), out=path)
    return read_log(path)


def test_replaying_a_sumo_runs_lead_reproduces_its_follower(sumo_log, tmp_path):
    cfg = resolve_run_config(world="analytic", lead=lead_of(sumo_log.path), gains="K2")
    # the defaults come from the log: its span, the follower's first step, its v_d and τ_d
    ego, gap = sumo_log.topic("/ego/state"), sumo_log.topic("/acc/gap")
    assert cfg.duration == pytest.approx(sumo_log.topic("/lead/state")["t"][-1])
    assert cfg.initial == (sumo_log.topic("/lead/state")["v"][0], ego["v"][0], gap["D"][0])
    assert cfg.v_desired == sumo_log.run_config["v_desired"]
    assert cfg.tau_d == sumo_log.run_config["tau_d"]
    replay = read_log(run(cfg, out=tmp_path / "replay.mcap").path)
    a = replay.topic("/ego/state")
    v_sumo = np.interp(a["t"], ego["t"], ego["v"])
    # the cross-validation tolerance of tests/cosim/test_end_to_end.py (analytic vs SUMO)
    rms = float(np.sqrt(np.mean((v_sumo - a["v"]) ** 2)))
    assert rms < 0.1
    assert summarize(replay)["min_h_m"] == pytest.approx(summarize(sumo_log)["min_h_m"], rel=0.01)
    assert a["t"][-1] == pytest.approx(ego["t"][-1])
    # the replayed lead is the logged one, at every step
    np.testing.assert_allclose(
        replay.topic("/lead/state")["v"], sumo_log.topic("/lead/state")["v"], atol=1e-9
    )
    assert sumo_log.path.name in replay.attachments


def test_replaying_a_highway_env_runs_lead_reproduces_its_follower(tmp_path):
    logged = read_log(run(resolve_run_config(world="highway", duration=5.0),
                          out=tmp_path / "hw.mcap").path)  # fmt: skip
    cfg = resolve_run_config(world="analytic", lead=lead_of(logged.path))
    replay = read_log(run(cfg, out=tmp_path / "replay.mcap").path)
    a, h = replay.topic("/ego/state"), logged.topic("/ego/state")
    v_logged = np.interp(a["t"], h["t"], h["v"])
    assert a["t"][-1] == pytest.approx(5.0)
    assert float(np.sqrt(np.mean((v_logged - a["v"]) ** 2))) < 0.1  # as for SUMO


def test_replaying_an_analytic_run_gives_the_same_run(tmp_path):
    brake = "brake(v=30, decel=8, at=10, hold=5)"  # every kink on the 10 ms grid
    spec = dict(world="analytic", initial="30,30,80", gains="K2", duration=40.0)
    first = read_log(run(resolve_run_config(lead=brake, **spec), out=tmp_path / "a.mcap").path)
    cfg = resolve_run_config(world="analytic", lead=lead_of(first.path), gains="K2")
    assert cfg.initial == (30.0, 30.0, 80.0) and cfg.duration == pytest.approx(40.0)
    again = read_log(run(cfg, out=tmp_path / "b.mcap").path)
    # piecewise-linear speed integrates to the same positions: the same follower to rounding
    for topic, field in (("/ego/state", "v"), ("/acc/gap", "D"), ("/acc/control", "u")):
        np.testing.assert_allclose(again.topic(topic)[field], first.topic(topic)[field],
                                   rtol=0, atol=1e-6)  # fmt: skip


def test_other_controllers_run_on_the_replayed_lead(sumo_log, tmp_path):
    cfg = resolve_run_config(world="analytic", lead=lead_of(sumo_log.path), controller="idm")
    out = run(cfg, out=tmp_path / "idm.mcap")
    assert out.result.reason == "duration"
    assert read_log(out.path).run_config["lead"] == lead_of(sumo_log.path)


# -- where a replay ends: logs from the real recorder ---------------------------------------

DT = 0.1
STEPS = 50  # t = 0 .. 4.9 s


def write_log(path, lead_at, *, v_lead=lambda t: 10.0 + t, config=None):
    """A 5 s log at 10 Hz: ``lead_at(t)`` is the lead's id (None: no lead) at each step."""
    rec = Recorder(path, {"tau_d": TAU, "dt": DT, "duration": 4.9, **(config or {})}).start()
    prev = None
    for i in range(STEPS):
        t = round(i * DT, 9)
        lead = lead_at(t)
        if lead != prev and i > 0:
            rec.event(t, "lead_changed", {"old_id": prev, "new_id": lead})
        prev = lead
        v_f = 12.0 + 0.5 * t
        D = 60.0 - t if lead is not None else None
        rec.record_step(
            t, ego_x=v_f * t, ego_v=v_f, ego_a=0.5, ego_F=300.0, lead_id=lead,
            lead_x=None if lead is None else v_f * t + D, lead_v=v_lead(t), lead_a=1.0,
            D=D, time_headway=None if D is None else D / v_f,
            h=None if D is None else D - TAU * v_f, z=None, beta=None, u=0.0, F_cmd=300.0,
            a_cmd=0.5, saturated=False, d_actuator=0.0, d_sensor_D=0.0, d_sensor_v=0.0,
        )  # fmt: skip
    rec.event(4.9, "end", {"reason": "duration", "steps": STEPS - 1})
    rec.finish()
    return path


@pytest.mark.parametrize(
    ("lead_at", "span", "source"),
    [
        (lambda t: "a" if t < 2.0 - 1e-9 else "b", 1.9,
         "the lead changes from 'a' to 'b' at t=2.000 s"),
        (lambda t: None if 2.0 - 1e-9 < t < 3.0 - 1e-9 else "a", 1.9,
         "no lead from t=2.000 s to t=3.000 s; the replay follows 'a' to t=1.900 s"),
        (lambda t: "a" if t < 3.05 else None, 3.0, "no lead after t=3.000 s"),
        (lambda t: "a", 4.9, "'a' ahead to the end of the log"),
    ],
)  # fmt: skip
def test_the_replay_follows_the_first_lead_while_it_is_ahead(tmp_path, lead_at, span, source):
    path = write_log(tmp_path / "run.mcap", lead_at)
    replay = replay_mcap(path)
    assert replay.span == pytest.approx(span)
    assert source in replay.source
    cfg = resolve_run_config(world="analytic", lead=lead_of(path))
    assert cfg.duration == pytest.approx(span)
    message = f"duration must be at most {replay.span:g} s, the span of lead {lead_of(path)}"
    with pytest.raises(ConfigError, match=re.escape(message)):
        resolve_run_config(world="analytic", lead=lead_of(path), duration=span + 0.5)


def test_a_lead_that_appears_late_starts_the_replay_there(tmp_path):
    path = write_log(tmp_path / "late.mcap", lambda t: None if t < 1.0 - 1e-9 else "a")
    replay = replay_mcap(path)
    assert replay.times[0] == 0.0 and replay.span == pytest.approx(3.9)
    assert replay.speed_accel(0.0) == (pytest.approx(11.0), 1.0)  # the lead at t = 1 s
    assert "from t=1.000 s of the log" in replay.source
    cfg = resolve_run_config(world="analytic", lead=lead_of(path))
    assert cfg.initial == pytest.approx((11.0, 12.5, 59.0))  # ego and gap at t = 1 s


def test_speed_is_linear_between_samples_and_the_acceleration_as_logged(tmp_path):
    path = write_log(tmp_path / "run.mcap", lambda t: "a", v_lead=lambda t: 10.0 + t * t)
    replay = replay_mcap(path)
    v, a = replay.speed_accel(0.25)  # between the samples at 0.2 (10.04) and 0.3 (10.09)
    assert v == pytest.approx(10.065) and a == 1.0  # the logged a, not the slope 0.5
    assert replay.speed_accel(0.3) == (pytest.approx(10.09), 1.0)


def test_v_desired_and_tau_default_to_the_logged_runs_unless_given(tmp_path):
    path = write_log(tmp_path / "run.mcap", lambda t: "a", config={"v_desired": 15.0})
    cfg = resolve_run_config(world="analytic", lead=lead_of(path))
    assert (cfg.v_desired, cfg.tau_d) == (15.0, TAU)
    cfg = resolve_run_config(
        world="analytic", lead=lead_of(path), v_desired=20.0, initial="10,10,100", duration=2.0
    )
    assert (cfg.v_desired, cfg.initial, cfg.duration) == (20.0, (10.0, 10.0, 100.0), 2.0)


def test_the_spec_round_trips_and_the_file_is_a_run_input(tmp_path):
    path = write_log(tmp_path / "run.mcap", lambda t: "a")
    replay = parse_lead_profile(lead_of(path))
    assert isinstance(replay, McapReplay) and parse_lead_profile(replay.spec) == replay
    p = subprocess.run(
        [sys.executable, "-m", "bas_acc.cli", "run", "--world", "analytic",
         "--lead", lead_of(path), "--out", str(path)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 2
    assert "out must not be an input file" in p.stderr and p.stderr.count("\n") == 1


# -- hostile files ------------------------------------------------------------------------


SCHEMA = b'{"type":"object","properties":{"t":{"type":"number"}}}'


def _foreign(path, topic="/camera", schema=SCHEMA, body=b'{"t": 0.0}'):
    """An MCAP from another program: mcap's own writer, one JSON channel."""
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("other.Thing", "jsonschema", schema)
        cid = w.register_channel(topic, "json", sid)
        for i in range(3):
            w.add_message(cid, log_time=i * 10**8, data=body, publish_time=i * 10**8)
        w.finish()
    return path


@pytest.fixture(scope="module")
def good_log(tmp_path_factory):
    path = tmp_path_factory.mktemp("good") / "good.mcap"
    run(resolve_run_config(world="analytic", duration=20.0), out=path)
    return path


def _case(name, tmp_path, good_log):
    p = tmp_path / f"{name}.mcap"
    if name == "missing":
        return tmp_path / "none.mcap"
    if name == "directory":
        return tmp_path
    if name == "text":
        p.write_text("time,speed\n0,10\n")
    elif name == "empty":
        p.write_bytes(b"")
    elif name == "foreign":
        _foreign(p)
    elif name == "foreign_lead":
        _foreign(p, topic="/lead/state", body=b'{"t": 0.0}')
    elif name == "no_lead":
        write_log(p, lambda t: None)
    elif name == "nan":
        write_log(p, lambda t: "a", v_lead=lambda t: math.nan if t > 0.45 else 10.0)
    elif name == "negative":
        write_log(p, lambda t: "a", v_lead=lambda t: -1.0 if t > 0.45 else 10.0)
    elif name == "one_step":
        write_log(p, lambda t: "a" if t < 0.05 else "b")
    elif name == "truncated":
        data = good_log.read_bytes()
        p.write_bytes(data[: len(data) // 2])
    elif name == "corrupt":
        data = bytearray(good_log.read_bytes())
        data[len(data) // 2] ^= 0x08
        p.write_bytes(bytes(data))
    return p


@pytest.mark.parametrize(
    ("name", "message"),
    [
        ("missing", "lead mcap path must be an existing MCAP file, got path="),
        ("directory", "lead mcap path must be an existing MCAP file, got path="),
        ("text", "not an MCAP file (bad magic bytes)"),
        ("empty", "file is empty"),
        ("foreign", "foreign.mcap has no /lead/state messages: no lead to replay"),
        ("foreign_lead", "/lead/state schema has no field 'id'"),
        ("no_lead", "no_lead.mcap has no /lead/state messages"),
        ("nan", "/lead/state v must be a speed in [0, 100] m/s at every replayed step, got null "
                "at t=0.500 s"),
        ("negative", "got -1 m/s at t=0.500 s"),
        ("one_step", "the first lead 'a' is logged for one step only"),
        ("truncated", "truncated.mcap is truncated (its writer was killed;"),
        ("corrupt", "corrupt.mcap: corrupt chunk at byte"),
    ],
)  # fmt: skip
def test_hostile_logs_are_refused_at_config_time(tmp_path, good_log, name, message):
    path = _case(name, tmp_path, good_log)
    with pytest.raises(ConfigError, match=re.escape(message)) as err:
        resolve_run_config(world="analytic", lead=lead_of(path))
    assert "\n" not in str(err.value)


def test_a_repaired_copy_of_a_killed_run_is_replayed_up_to_the_kill(tmp_path, good_log):
    from bas_acc.log import repair_log

    cut = _case("truncated", tmp_path, good_log)
    replay = replay_mcap(repair_log(cut))
    killed_at = read_log(cut).duration_s  # the last complete record of the cut file
    assert 1.0 < replay.span <= killed_at + 1e-9 < 20.0


@pytest.mark.parametrize("name", ["text", "corrupt"])
def test_the_cli_refuses_a_bad_replay_with_one_line_exit_2(tmp_path, good_log, name):
    path = _case(name, tmp_path, good_log)
    out = tmp_path / "out.mcap"
    p = subprocess.run(
        [sys.executable, "-m", "bas_acc.cli", "run", "--world", "analytic",
         "--lead", lead_of(path), "--out", str(out)],
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert p.returncode == 2, p.stderr
    assert p.stderr.startswith("error: lead mcap") and p.stderr.count("\n") == 1, p.stderr
    assert not out.exists()


def test_a_copied_log_is_read_again_not_served_from_a_stale_cache(tmp_path):
    path = write_log(tmp_path / "run.mcap", lambda t: "a")
    assert replay_mcap(path).span == pytest.approx(4.9)
    other = write_log(tmp_path / "other.mcap", lambda t: "a" if t < 2.0 - 1e-9 else "b")
    shutil.copyfile(other, path)
    assert replay_mcap(path).span == pytest.approx(1.9)
