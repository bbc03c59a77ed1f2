"""HighwayWorld against real highway-env and real libsumo (no mocks).

Independent checks read highway-env's vehicles directly (centre positions,
``LENGTH``, ``road.neighbour_vehicles``) and SUMO's gap from the snapshots, and
compare them on every control step.
"""

import math
import re

import pytest

from bas_acc.controllers import PIDB
from bas_acc.cosim.highway import HighwayConfig, HighwayWorld
from bas_acc.cosim.loop import simulate
from bas_acc.cosim.sumo import SumoWorld
from bas_acc.cosim.world import World, WorldSnapshot
from bas_acc.errors import ConfigError, WorldError
from bas_acc.vehicle import FollowerState

pytest.importorskip("highway_env")  # installed by the test extra; never skipped in CI

TAU = 1.8
SEED = 4
OPTIONS = {"env": "highway-v0", "vehicles_count": 25, "lanes_count": 4}


@pytest.fixture(autouse=True)
def _no_world_left_open():
    yield
    if SumoWorld._open is not None:
        SumoWorld._open.close()


class Checked:
    """A World wrapper that checks, on every step, SUMO's gap against highway-env's.

    highway-env's gap is computed here from its vehicles: centres ``position[0]`` and
    ``LENGTH``, bumper to bumper ``Δx − (L_lead + L_ego)/2``. highway-env moves its
    vehicles at constant velocity over a step (explicit Euler), so between its steps
    its positions are interpolated linearly between the states before and after.
    Optionally forces a cut-in at ``cut_in_at`` [s] through highway-env's own
    lane-change controller (an adjacent vehicle's ``target_lane_index``).
    """

    def __init__(self, world: HighwayWorld, controller=None, cut_in_at: float | None = None):
        self.world = world
        self.dt = world.dt
        self.controller = controller
        self.cut_in_at = cut_in_at
        self.forced: str | None = None
        self.max_gap_error = 0.0
        self.checked_steps = 0
        self.lead_ids_checked = 0
        self.braking_in_violation = 0

    # highway-env's own view --------------------------------------------------
    def _env(self):
        return self.world.env.unwrapped

    def _positions(self) -> dict[str, tuple[float, float]]:
        return {
            self.labels[id(v)]: (float(v.position[0]), float(v.LENGTH))
            for v in self._env().road.vehicles
            if id(v) in self.labels
        }

    def _ego_label(self) -> str:
        return self.labels[id(self._env().controlled_vehicles[0])]

    def reset(self, *, seed=None) -> WorldSnapshot:
        snap = self.world.reset(seed=seed)
        road = self._env().road
        self.labels = {id(v): f"hw_{i}" for i, v in enumerate(road.vehicles)}
        self.n_vehicles = len(road.vehicles)
        self.ratio = self.world.ratio
        self.n = 0
        self.before = self.after = self._positions()
        self._check(snap)
        return snap

    def _check(self, snap: WorldSnapshot) -> None:
        """Gap agreement at step ``self.n`` (highway-env state: see class docstring)."""
        N, j = self.ratio, self.n % self.ratio
        ego = self._ego_label()
        if j == 0:
            self.before = self.after = self._positions()  # highway-env is at SUMO's time
            pos = self.before
        else:
            f = j / N
            pos = {
                k: (self.before[k][0] + (self.after[k][0] - self.before[k][0]) * f, L)
                for k, (_, L) in self.after.items()
                if k in self.before
            }
        if snap.lead is None:
            return
        (x_l, L_l), (x_e, L_e) = pos[snap.lead.id], pos[ego]
        gap = x_l - x_e - (L_l + L_e) / 2
        err = abs(snap.D - gap)
        self.max_gap_error = max(self.max_gap_error, err)
        assert err <= 0.5, f"t={snap.t:.2f}: SUMO gap {snap.D:.3f} m, highway-env {gap:.3f} m"
        self.checked_steps += 1

    # the World protocol -------------------------------------------------------
    def observe(self) -> WorldSnapshot:
        return self.world.observe()

    def apply(self, follower: FollowerState | None) -> None:
        snap = self.world.observe()
        if snap.D is not None and snap.D - TAU * snap.ego_v <= 0 and self.controller is not None:
            assert self.controller.recovering, f"t={snap.t:.2f}: h <= 0 but PIDB not recovering"
            assert follower.v < snap.ego_v, f"t={snap.t:.2f}: h <= 0 and not braking"
            self.braking_in_violation += 1
        self.world.apply(follower)

    def step(self):
        u = self._env()
        N = self.ratio
        if self.n % N == 0:
            ego = u.controlled_vehicles[0]
            snap = self.world.observe()
            # highway-env's ego is slaved to SUMO's follower at each of its steps
            assert ego.position[0] + ego.LENGTH / 2 == pytest.approx(snap.ego_x, abs=1e-9)
            assert ego.speed == pytest.approx(snap.ego_v, abs=1e-12)
            assert ego.heading == 0.0
            front, _ = u.road.neighbour_vehicles(ego, ego.lane_index)
            if self.cut_in_at is not None and self.forced is None and snap.t >= self.cut_in_at:
                self._force_cut_in(ego)
            lane_before = ego.lane_index
        events = self.world.step()
        self.n += 1
        if (self.n - 1) % N == 0:
            assert u.controlled_vehicles[0].lane_index == lane_before  # ego keeps its lane
            self.after = self._positions()
            snap = self.world.observe()
            x_front = snap.ego_x
            ok = front is not None and front.position[0] - front.LENGTH / 2 > x_front + 1.0
            if ok and snap.lead is not None:
                # the mirrored lead is the vehicle highway-env has in front of its ego
                assert snap.lead.id == self.labels[id(front)]
                self.lead_ids_checked += 1
        self._check(self.world.observe())
        return events

    def _force_cut_in(self, ego) -> None:
        """Put highway-env's farthest vehicle in an adjacent lane 12 m ahead of ego, at ego's
        speed, and let highway-env's own lane-change controller steer it into ego's lane."""
        road = self._env().road
        x_front = ego.position[0] + ego.LENGTH / 2
        for side in road.network.side_lanes(ego.lane_index):
            lane = road.network.get_lane(side)
            x = x_front + 12.0 + 2.5
            if any(v.lane_index == side and abs(v.position[0] - x) < 15.0 for v in road.vehicles):
                continue
            v = max(road.vehicles, key=lambda o: o.position[0])
            v.position = lane.position(x, 0.0)
            v.heading = 0.0
            v.speed = v.target_speed = ego.speed
            v.on_state_update()
            v.target_lane_index = ego.lane_index
            self.forced = self.labels[id(v)]
            return

    def close(self) -> None:
        self.world.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


@pytest.fixture(scope="module")
def pidb_run():
    """One seeded 60-s PIDB K2 run in highway-v0 (25 vehicles) with a forced cut-in."""
    world = HighwayWorld(OPTIONS, dt=0.01)
    pidb = PIDB("K2")
    checked = Checked(world, controller=pidb, cut_in_at=30.0)
    with checked:
        first = checked.reset(seed=SEED)
        result = simulate(checked, pidb, duration=60.0, tau_d=TAU, initial=first, seed=SEED)
    return checked, result


def test_sumo_and_highway_env_gaps_agree_on_every_step(pidb_run):
    checked, result = pidb_run
    assert result.reason == "duration" and result.steps == 6000
    assert checked.n_vehicles >= 21  # ego + at least 20 highway-env vehicles
    assert checked.checked_steps >= 5000  # a lead almost all the time
    assert checked.max_gap_error <= 0.5
    assert checked.lead_ids_checked >= 500
    changes = [e for e in result.events if e["kind"] == "lead_changed"]
    assert len(changes) >= 1
    for e in changes:
        assert e["detail"]["old_id"] != e["detail"]["new_id"]
        assert e["detail"]["reason"] in ("cut_in", "lead_left", "lead_appeared")


def test_pidb_safe_except_after_unsafe_cut_in_and_recovers(pidb_run):
    checked, result = pidb_run
    events = result.events
    assert not [e for e in events if e["kind"] == "collision"]
    assert checked.forced is not None  # the forced cut-in happened
    cut_ins = [
        e for e in events if e["kind"] == "lead_changed" and e["detail"]["new_id"] == checked.forced
    ]
    assert cut_ins and cut_ins[0]["detail"]["reason"] == "cut_in"
    starts = [e for e in events if e["kind"] == "violation" and e["detail"]["state"] == "start"]
    ends = [e for e in events if e["kind"] == "violation" and e["detail"]["state"] == "end"]
    assert starts, "the forced cut-in should start inside the unsafe set"
    for e in starts:
        assert e["detail"]["cause"] == "cut_in"
        assert e["detail"]["h"] <= 0
    assert len(ends) == len(starts)  # h recovers every time: no open violation at the end
    assert checked.braking_in_violation > 0


def lead_change_times(seed: int, duration: float = 20.0) -> list[tuple[float, str | None]]:
    with HighwayWorld(OPTIONS, dt=0.01) as world:
        first = world.reset(seed=seed)
        result = simulate(world, PIDB("K2"), duration=duration, tau_d=TAU, initial=first)
    return [(e["t"], e["detail"]["new_id"]) for e in result.events if e["kind"] == "lead_changed"]


def test_same_seed_same_lead_changes():
    a = lead_change_times(SEED)
    assert a, "seed 4 has lead changes in its first 20 s"
    assert lead_change_times(SEED) == a


def test_contract_reset_twice_close_twice_with():
    with HighwayWorld(OPTIONS, dt=0.01) as world:
        assert isinstance(world, World)
        a = world.reset(seed=3)
        for _ in range(25):
            world.apply(FollowerState(a.ego_x, a.ego_v, 0.0))
            world.step()
        b = world.reset(seed=3)
        assert a == b and a.lead is not None and a.D > 0
        assert type(a.t) is float and type(a.D) is float and type(a.lead.v) is float
        c = world.reset(seed=5)
        assert c != a
    world.close()
    world.close()
    with pytest.raises(WorldError, match=re.escape("call reset() first")):
        world.observe()


def test_initial_time_headway_moves_ego_back():
    with HighwayWorld({**OPTIONS, "initial_time_headway": 3.0}) as world:
        moved = 0
        for seed in range(3):
            s = world.reset(seed=seed)
            assert s.D >= 3.0 * s.ego_v - 1e-6
            moved += s.D == pytest.approx(3.0 * s.ego_v, abs=1e-6)
        assert moved >= 1  # highway-v0 places ego ~20 m behind the next car


@pytest.mark.parametrize(
    ("options", "message"),
    [
        ({"simulation_frequency": 15}, "simulation_frequency must divide the control rate 1/dt"),
        ({"lanes_count": 7}, "lanes_count must be an integer in [1, 6]"),
        ({"policy_frequency": 5}, "highway option 'policy_frequency' is not settable"),
        ({"vehicle_count": 5}, "unknown highway option 'vehicle_count' for highway-v0"),
        ({"env": "no-such-env-v0"}, "unknown highway env 'no-such-env-v0'"),
    ],
)
def test_bad_options_fail_before_any_simulation(options, message):
    with pytest.raises(ConfigError, match=re.escape(message)):
        HighwayWorld(options, dt=0.01)


def test_config_round_trip():
    cfg = HighwayConfig.from_mapping(OPTIONS)
    assert cfg.env_config["vehicles_count"] == 25
    assert HighwayWorld({}).settings.env_config["vehicles_count"] == 25  # the default
    assert HighwayConfig.from_mapping(cfg.to_dict()) == cfg
    assert math.isclose(1 / (cfg.simulation_frequency * 0.01), cfg.steps_per_highway_step(0.01))


def test_run_world_highway_writes_a_log_with_the_same_topics(tmp_path):
    from bas_acc.analysis.summary import summarize
    from bas_acc.cosim.run import resolve_run_config, run
    from bas_acc.log import read_log

    cfg = resolve_run_config(
        world="highway", duration=3.0, highway=OPTIONS, out=str(tmp_path / "h.mcap")
    )
    out = run(cfg)
    assert out.result.reason == "duration"
    summary = summarize(read_log(out.path))
    for topic in ("/ego/state", "/lead/state", "/acc/gap", "/acc/bas", "/acc/control"):
        assert summary["topics"][topic] == out.result.steps + 1
    assert summary["collisions"] == 0 and summary["min_h_m"] > 0


def test_files_are_the_shipped_network_of_the_lane_count():
    with HighwayWorld({**OPTIONS, "lanes_count": 3}) as world:
        world.reset(seed=1)
        assert world.lanes == 3 and world.sumo_lane in (0, 1, 2)
        assert all(f.is_file() for f in world.files)
        assert world.files[2].name == "lanes_3.net.xml"
        import libsumo

        hw_lane = world.env.unwrapped.controlled_vehicles[0].lane_index[2]
        assert libsumo.vehicle.getLaneIndex("ego") == 3 - 1 - hw_lane  # SUMO counts from the right
        lead = world.observe().lead
        assert lead is not None and libsumo.vehicle.getLaneIndex(lead.id) == 3 - 1 - hw_lane


def test_fast_neighbours_gives_highway_env_trajectories_bit_for_bit():
    import gymnasium as gym
    import numpy as np

    from bas_acc.cosim.highway import _use_fast_neighbours

    def trajectory(fast: bool) -> np.ndarray:
        conf = {"vehicles_count": 25, "simulation_frequency": 10, "policy_frequency": 10}
        env = gym.make("highway-v0", render_mode=None, config=conf)
        env.reset(seed=SEED)
        road = env.unwrapped.road
        if fast:
            assert _use_fast_neighbours(road)
        rows = []
        for _ in range(200):  # 20 s, with lane changes
            road.act()
            road.step(0.1)
            rows.append([[*v.position, v.speed, v.heading] for v in road.vehicles])
        env.close()
        return np.array(rows)

    a, b = trajectory(False), trajectory(True)
    assert np.array_equal(a, b)
    assert np.ptp(a[:, :, 1], axis=0).max() > 3.0  # some vehicle changed lanes (y moved > 3 m)
