"""SumoWorld against real libsumo and the shipped networks (no mocks).

Independent checks read SUMO directly through libsumo (positions, lengths,
speeds) and recompute what the world reports.
"""

import re
import shutil
import subprocess
import sys

import pytest

from bas_acc.cosim.scenarios import SCENARIO_ROOT, load_scenario
from bas_acc.cosim.sumo import SumoWorld
from bas_acc.cosim.world import World, WorldSnapshot
from bas_acc.errors import ConfigError, WorldError, WorldFatalError
from bas_acc.vehicle import FollowerState

libsumo = pytest.importorskip("libsumo")  # installed by the test extra; never skipped in CI


def cfg(name: str):
    return SCENARIO_ROOT / name / f"{name}.sumocfg"


@pytest.fixture(autouse=True)
def _no_world_left_open():
    yield
    if SumoWorld._open is not None:
        SumoWorld._open.close()


def command(v: float) -> FollowerState:
    return FollowerState(x=0.0, v=v, F=0.0)


def independent_gap(ego: str, lead: str) -> float | None:
    """Bumper gap from lane positions and the lead's length, if both share a lane."""
    vh = libsumo.vehicle
    if vh.getLaneID(ego) != vh.getLaneID(lead):
        return None
    return vh.getLanePosition(lead) - vh.getLength(lead) - vh.getLanePosition(ego)


def follow(snap: WorldSnapshot, v_max: float) -> float:
    """A crude speed rule so ego does not run into cut-ins (not a controller under test)."""
    if snap.lead is None or snap.D > 50.0:
        return v_max
    return max(0.0, min(v_max, snap.lead.v + (snap.D - 30.0) / 5.0))


@pytest.mark.parametrize(
    ("name", "v_max", "seconds"),
    [
        ("paper", 18.0, 3.0),
        ("ring", 1.0, 3.0),
        ("emergency_brake", 30.0, 3.0),
        ("highway_merge", 25.0, 60.0),
    ],
)
def test_gap_speeds_and_accelerations_match_sumo(name, v_max, seconds):
    with SumoWorld(cfg(name)) as w:
        assert isinstance(w, World)
        s = w.reset()
        assert isinstance(s, WorldSnapshot) and s.ended is None
        checked = 0
        for _ in range(int(round(seconds / w.dt))):
            v_cmd = follow(s, v_max)
            w.apply(command(v_cmd))
            w.step()
            s = w.observe()
            assert s.ended is None
            vh = libsumo.vehicle
            assert s.t == pytest.approx(libsumo.simulation.getTime())
            assert s.ego_v == vh.getSpeed("ego") == v_cmd
            assert s.ego_a == pytest.approx(vh.getAcceleration("ego"), abs=1e-9)
            if s.lead is None:
                continue
            assert s.lead.x == pytest.approx(s.ego_x + s.D, abs=1e-9)
            assert s.lead.v == vh.getSpeed(s.lead.id)
            assert s.lead.a == pytest.approx(vh.getAcceleration(s.lead.id), abs=1e-6)
            gap = independent_gap("ego", s.lead.id)
            if gap is not None:
                assert s.D == pytest.approx(gap, abs=1e-6)
                checked += 1
        assert checked > 100, "too few steps with ego and lead on one lane"


def test_paper_initial_state_and_geometry():
    with SumoWorld(cfg("paper")) as w:
        s = w.reset()
        paper = load_scenario("paper").initial
        assert (s.lead.v, s.ego_v, s.D) == (paper.v_lead, paper.v_ego, paper.gap)
        assert s.ego_x == libsumo.vehicle.getPosition("ego")[0]  # straight road along +x
        assert (w.ego_length, w.ego_min_gap) == (5.0, 2.5)


@pytest.mark.parametrize("method", ["euler", "ballistic"])
def test_commanded_speed_is_realised_exactly(method):
    speeds = [18.0, 17.25, 19.5, 0.0, 3.125, 22.0, 21.999]
    with SumoWorld(cfg("paper"), step_method=method) as w:
        w.reset()
        for v in speeds:
            x0 = libsumo.vehicle.getLanePosition("ego")
            v0 = libsumo.vehicle.getSpeed("ego")
            w.apply(command(v))
            w.step()
            assert libsumo.vehicle.getSpeed("ego") == v
            # Euler: x += v_new·dt; ballistic: x += (v_old + v_new)/2·dt
            dx = v * 0.01 if method == "euler" else 0.5 * (v0 + v) * 0.01
            assert libsumo.vehicle.getLanePosition("ego") - x0 == pytest.approx(dx, abs=1e-9)
            assert w.observe().ego_x == pytest.approx(libsumo.vehicle.getLanePosition("ego"))


def test_ring_positions_continue_across_edges():
    """ego_x keeps growing around the 230-m ring (odometer), and D stays SUMO's gap + minGap."""
    with SumoWorld(cfg("ring"), dt=0.1) as w:
        s0 = w.reset()
        for _ in range(400):
            w.apply(command(max(0.0, min(s0.lead.v, w.observe().D - 3.0))))
            w.step()
        s = w.observe()
        leader, gap = libsumo.vehicle.getLeader("ego", 100.0)
        assert s.lead.id == leader and s.D == pytest.approx(gap + 2.0)
        assert s.ego_x == pytest.approx(s0.ego_x + libsumo.vehicle.getDistance("ego"))


def test_missing_ego_is_a_one_line_config_error():
    msg = "ego 'x' is not in the routes of paper.sumocfg (vehicles: ego, lead)"
    with pytest.raises(ConfigError, match=re.escape(msg)):
        SumoWorld(cfg("paper"), ego_id="x")
    with pytest.raises(ConfigError, match=re.escape("flows: main, onramp")):
        SumoWorld(cfg("highway_merge"), ego_id="x")
    with pytest.raises(ConfigError, match=re.escape("ego_type 'nope' is not a vType")):
        SumoWorld(cfg("paper"), ego_model="sumo", ego_type="nope")
    with pytest.raises(ConfigError, match="ego_model must be 'external' or 'sumo'"):
        SumoWorld(cfg("paper"), ego_model="carla")


def test_one_simulation_at_a_time_close_twice_and_restart():
    a = SumoWorld(cfg("paper"))
    b = SumoWorld(cfg("ring"))
    a.reset()
    msg = "libsumo runs one simulation per process and paper.sumocfg is open; close() that world"
    with pytest.raises(WorldFatalError, match=re.escape(msg)):
        b.reset()
    a.close()
    a.close()
    s = b.reset()  # libsumo restarts in-process once the first is closed
    assert s.lead.id == "v01"
    b.close()
    with pytest.raises(WorldError, match="not running"):
        b.step()
    s = a.reset()  # and the first can be reset again
    assert s.D == 150.0
    a.close()


def test_ego_that_never_departs_is_a_world_error(tmp_path):
    folder = tmp_path / "blocked"
    shutil.copytree(SCENARIO_ROOT / "paper", folder)
    rou = folder / "paper.rou.xml"
    rou.write_text(
        rou.read_text().replace(
            'departPos="10.0" departSpeed="18.0"', 'departPos="165.0" departSpeed="18.0"'
        )
    )
    w = SumoWorld(folder / "paper.sumocfg", depart_timeout=1.0)
    with pytest.raises(WorldError, match=re.escape("ego 'ego' did not depart by t=1.01 s")):
        w.reset()
    assert SumoWorld._open is None


def test_collision_from_sumo_ends_the_run():
    """Ego holds 30 m/s while the lead brakes to a stop: SUMO reports the collision."""
    with SumoWorld(cfg("emergency_brake")) as w:
        s = w.reset()
        events, prev = [], s
        while s.ended is None and s.t < 30.0:
            prev = s
            w.apply(command(30.0))
            events += w.step()
            s = w.observe()
        assert s.ended == "collision"
        kinds = [e.kind for e in events]
        assert kinds.count("collision") == 1
        (col,) = [e for e in events if e.kind == "collision"]
        assert (col.detail["collider"], col.detail["victim"]) == ("ego", "lead")
        assert col.t == s.t
        assert prev.D > 0.0 >= s.D  # bumpers met in this very step, not at minGap
        with pytest.raises(WorldError, match="the world has ended"):
            w.step()


def _highway_run(seed: int, seconds: float = 60.0):
    with SumoWorld(cfg("highway_merge"), seed=seed, dt=0.1) as w:
        s = w.reset()
        t_end = s.t + seconds
        events = []
        while s.t < t_end and s.ended is None:
            w.apply(command(follow(s, 25.0)))
            events += w.step()
            s = w.observe()
        return [
            (round(e.t, 6), e.detail["old_id"], e.detail["new_id"])
            for e in events
            if e.kind == "lead_changed"
        ]


def test_highway_merge_cut_ins_are_seeded_and_deterministic():
    first = _highway_run(seed=7)
    assert len(first) >= 1
    assert _highway_run(seed=7) == first
    assert _highway_run(seed=8) != first


def test_reset_seed_overrides_constructor_seed():
    w = SumoWorld(cfg("highway_merge"), seed=1, dt=0.1)
    assert w.sumo_args()[-2:] == ["--seed", "1"]
    assert w.sumo_args(seed=5)[-2:] == ["--seed", "5"]

    def traffic(seed):
        w.reset(seed=seed)
        for _ in range(200):
            w.apply(None)
            w.step()
        vh = libsumo.vehicle
        state = sorted((v, round(vh.getLanePosition(v), 6)) for v in vh.getIDList())
        w.close()
        return state

    assert traffic(5) == traffic(5)
    assert traffic(5) != traffic(None)  # None: the constructor's seed 1


def test_sumo_acc_baseline_follows_the_lead_in_paper():
    with SumoWorld(cfg("paper"), ego_model="sumo") as w:
        s = w.reset()
        assert libsumo.vehicle.getTypeID("ego") == "ego_acc"
        assert libsumo.vehicle.getSpeedMode("ego") != 0
        with pytest.raises(WorldError, match=re.escape("apply(None)")):
            w.apply(command(10.0))
        min_d = s.D
        while s.t < 100.0:
            w.apply(None)
            w.step()
            s = w.observe()
            assert s.ended is None
            min_d = min(min_d, s.D)
            assert s.ego_a == pytest.approx(libsumo.vehicle.getAcceleration("ego"), abs=1e-9)
        assert min_d > 5.0
        assert s.ego_v == pytest.approx(10.0, abs=0.2)  # settled behind the 10 m/s lead


def test_apply_none_hands_ego_back_to_sumo():
    with SumoWorld(cfg("paper")) as w:
        w.reset()
        w.apply(command(5.0))
        w.step()
        assert w.observe().ego_v == 5.0
        for _ in range(100):
            w.apply(None)
            w.step()
        assert w.observe().ego_v > 5.0  # Krauss accelerates again


def test_import_is_light_and_stdout_stays_clean():
    code = (
        "import sys\n"
        "import bas_acc.cosim.sumo as m\n"
        "assert 'libsumo' not in sys.modules\n"
        f"w = m.SumoWorld({str(cfg('paper'))!r}); w.reset(); w.step(); w.close()\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout == ""


def test_scripted_lead_follows_the_profile_exactly():
    """emergency_brake: 30 m/s, then −8 m/s² from t = 5 s to a stop (paper-style scripted lead)."""
    with SumoWorld(cfg("emergency_brake")) as w:
        s = w.reset()
        while s.t < 12.0:
            w.apply(command(follow(s, 30.0)))
            w.step()
            s = w.observe()
            assert s.ended is None
            lead_v = libsumo.vehicle.getSpeed("lead")
            expected = min(30.0, max(0.0, 30.0 - 8.0 * (s.t - 5.0)))
            assert lead_v == pytest.approx(expected, abs=1e-9)
            if 5.05 < s.t < 8.7:
                assert libsumo.vehicle.getAcceleration("lead") == pytest.approx(-8.0, abs=1e-6)


def test_bad_commands_are_refused():
    with SumoWorld(cfg("paper")) as w:
        w.reset()
        with pytest.raises(WorldError, match=re.escape("commanded ego speed must be finite")):
            w.apply(command(float("nan")))
        w.apply(command(-0.5))  # a follower that would roll back stops
        w.step()
        assert w.observe().ego_v == 0.0


def test_broken_inputs(tmp_path):
    folder = tmp_path / "broken"
    shutil.copytree(SCENARIO_ROOT / "paper", folder)
    net = folder / "paper.net.xml"
    net.rename(folder / "moved.net.xml")
    with pytest.raises(ConfigError, match=re.escape("paper.sumocfg names a missing file:")):
        SumoWorld(folder / "paper.sumocfg")
    net.write_text("<net><garbage")  # libsumo itself would segfault on this
    with pytest.raises(ConfigError, match=re.escape(f"malformed XML in {net}")):
        SumoWorld(folder / "paper.sumocfg")
    net.write_text("<net/>")  # well-formed, but SUMO 1.28 segfaults on it
    with pytest.raises(
        ConfigError, match=re.escape("SUMO cannot load paper.sumocfg: SUMO crashed")
    ):
        SumoWorld(folder / "paper.sumocfg")
    rou = folder / "paper.rou.xml"
    net.write_text((SCENARIO_ROOT / "paper" / "paper.net.xml").read_text())
    rou.write_text(rou.read_text().replace('edges="road"', 'edges="nowhere"'))
    with pytest.raises(ConfigError, match=re.escape("SUMO cannot load paper.sumocfg: ")):
        SumoWorld(folder / "paper.sumocfg")
    w = SumoWorld(folder / "paper.sumocfg", precheck=False)
    with pytest.raises(WorldError, match=re.escape("SUMO failed to start paper.sumocfg")):
        w.reset()
    assert SumoWorld._open is None
    with SumoWorld(cfg("paper")) as ok:  # the process can go on
        assert ok.reset().D == 150.0


def test_reset_starts_afresh():
    with SumoWorld(cfg("paper")) as w:
        w.reset()
        for _ in range(50):
            w.apply(command(5.0))
            w.step()
        s = w.reset()
        assert s.t == 0.01 and s.ego_v == 18.0 and s.D == 150.0
        assert s.ego_a == libsumo.vehicle.getAcceleration("ego") == 0.0
        assert s.lead.a == libsumo.vehicle.getAcceleration("lead") == 0.0


def test_paper_gap_agrees_with_the_closed_form():
    """Lead at 10 m/s, ego 18 -> 12 m/s in the first step, then held: D(t) = 150 − 2·(t − t0)
    less the ballistic first step's extra (18 − 12)/2·dt."""
    with SumoWorld(cfg("paper")) as w:
        s0 = w.reset()
        for _ in range(500):
            w.apply(command(12.0))
            w.step()
        s = w.observe()
        first = 0.5 * (18.0 - 12.0) * 0.01
        assert s.t - s0.t == pytest.approx(5.0)
        assert s.D == pytest.approx(150.0 - 2.0 * 5.0 - first, abs=1e-9)
        assert s.ego_x == pytest.approx(s0.ego_x + 12.0 * 5.0 + first, abs=1e-9)
        assert s.lead.x == pytest.approx(s0.lead.x + 10.0 * 5.0, abs=1e-9)


def test_same_seed_same_snapshots_and_plain_types():
    def run(seed):
        with SumoWorld(cfg("highway_merge"), seed=seed, dt=0.1) as w:
            s = w.reset()
            out = [s]
            for _ in range(300):
                w.apply(command(follow(s, 25.0)))
                w.step()
                s = w.observe()
                out.append(s)
            return out

    a, b = run(3), run(3)
    assert a == b
    for s in a:
        assert all(type(x) is float for x in (s.t, s.ego_x, s.ego_v, s.ego_a))
        if s.lead is not None:
            assert type(s.lead.id) is str and type(s.D) is float
