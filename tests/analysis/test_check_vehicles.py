"""Every vehicle judged, by one rule: `check` of logs whose vehicles disagree.

The vehicles of a log are what its ``run`` metadata lists (``vehicles``, ``platoon``)
and what its topics show (``/<id>/ego/state``, ...); every disagreement is an UNJUDGED
reason. The logs are real runs (the analytic world, SUMO through libsumo) rewritten
with mcap's own reader and ``Writer`` (data-section CRC on, so the rewritten files are
as intact as the recorder's), and judged by ``bas-acc check`` (exit 0 pass, 1 fail,
2 unjudged).
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import raw_mcap
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer

from bas_acc.analysis import BadLog, check_file
from bas_acc.cosim.run import resolve_run_config, run

TAU = 1.8  # [s] every run here
SINE = "sinusoid(mean=15, amp=3, period=4)"
# f1 under plain PID accelerates toward v_d = 22 m/s into the lead: h < 0 from about 2.3 s;
# f2 and f3 (PIDB K2) keep h > 0 behind it
FAILING = {"controller": "pid,pidb,pidb", "duration": 3.0}

Topics = Callable[[str], list[str]]
Edit = Callable[[Any], Any]


def _analytic(path: Path, **options: Any) -> Path:
    given = {"lead": SINE, "initial": (15.0, 15.0, 30.0), "dt": 0.02, "duration": 2.0}
    run(resolve_run_config(world="analytic", **{**given, **options}), out=path)
    return path


def edit_log(
    source: Path,
    target: Path,
    *,
    topics: Topics = lambda t: [t],
    config: Edit | None = None,
    events: Edit | None = None,
    extra: Path | None = None,
    extra_topic: Callable[[str], str | None] = lambda t: None,
) -> Path:
    """Copy ``source`` to ``target`` with mcap's reader and ``Writer`` (data CRCs on).

    ``topics(name)`` gives the names each channel is written under ([]: left out, two:
    copied); ``config`` edits the ``run`` metadata's configuration (a dict), ``events``
    the list of ``/events`` messages (dicts); ``extra`` is a second log whose channels
    ``extra_topic`` renames into the copy (None: not copied).
    """
    sources = [(source, topics)] + ([(extra, lambda t: [n] if (n := extra_topic(t)) else [])]
                                    if extra is not None else [])  # fmt: skip
    read = []
    for path, rename in sources:
        with path.open("rb") as f:
            reader = make_reader(f)
            read.append((reader.get_summary(), list(reader.iter_metadata()),
                         list(reader.iter_messages()), rename))  # fmt: skip
    with target.open("wb") as out:
        writer = Writer(out, enable_data_crcs=True)
        writer.start(profile="", library="tests/analysis/test_check_vehicles.py")
        for m in read[0][1]:
            meta = dict(m.metadata)
            if m.name == "run" and config is not None:
                meta["config"] = json.dumps(config(json.loads(meta["config"])))
            writer.add_metadata(m.name, meta)
        for k, (summary, _, messages, rename) in enumerate(read):
            schema_ids = {sid: writer.register_schema(s.name, s.encoding, s.data)
                          for sid, s in summary.schemas.items()}  # fmt: skip
            channels: dict[int, list[int]] = {}
            for cid, ch in summary.channels.items():
                channels[cid] = [
                    writer.register_channel(name, ch.message_encoding,
                                            schema_ids.get(ch.schema_id, 0), dict(ch.metadata))
                    for name in rename(ch.topic)
                ]  # fmt: skip
            for _, ch, m in messages:
                if ch.topic == "/events" and k == 0 and events is not None:
                    continue
                for cid in channels[ch.id]:
                    writer.add_message(cid, m.log_time, m.data, m.publish_time, m.sequence)
            if k == 0 and events is not None:
                (cid,) = channels[next(c for c, ch in summary.channels.items()
                                       if ch.topic == "/events")]  # fmt: skip
                old = [json.loads(m.data) for _, ch, m in messages if ch.topic == "/events"]
                for e in events(old):
                    ns = round(e["t"] * 1e9)
                    writer.add_message(cid, ns, json.dumps(e).encode(), ns)
        writer.finish()
    return target


def prefixed(vehicle: str, new: str | None) -> Topics:
    """Topics: ``/{vehicle}/…`` renamed ``/{new}/…`` (None: left out), the others kept."""

    def rename(t: str) -> list[str]:
        if t.startswith(f"/{vehicle}/"):
            return [] if new is None else [f"/{new}" + t[len(vehicle) + 1 :]]
        return [t]

    return rename


def only_without(*names: str) -> Topics:
    return lambda t: [] if t in names else [t]


def check(path: Path) -> tuple[int, str]:
    """(exit code, the verdict line or the error) of ``check`` on ``path``, in this process."""
    result, _, code = check_file(path)
    return code, result.message if isinstance(result, BadLog) else result.line()


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A safe analytic platoon of 3 (2 s) and one that fails on f1 (3 s)."""
    folder = tmp_path_factory.mktemp("vehicles")
    return {
        "safe": _analytic(folder / "safe.mcap", platoon=3),
        "failing": _analytic(folder / "failing.mcap", platoon=3, **FAILING),
    }


def _h(path: Path, vehicle: str) -> np.ndarray:
    """h = D − τ·v of a vehicle, from the raw messages (mcap's reader, protobuf's decoder)."""
    raw = raw_mcap.by_topic(path, [f"/{vehicle}/acc/gap", f"/{vehicle}/ego/state"])
    gap = dict(raw[f"/{vehicle}/acc/gap"])
    ego = dict(raw[f"/{vehicle}/ego/state"])
    return np.array([gap[ns]["D"] - TAU * ego[ns]["v"] for ns in sorted(gap)])


def test_the_base_logs_pass_and_fail_on_f1_as_their_messages_say(base):
    for name in ("f1", "f2", "f3"):
        assert (_h(base["safe"], name) > 0).all()
    assert (_h(base["failing"], "f1") < -1.0).any()  # deep, not a rounding matter
    assert all((_h(base["failing"], n) > 0).all() for n in ("f2", "f3"))
    assert check(base["safe"]) == (0, f"PASS {base['safe']} min_h=3.000m vehicles=3")
    code, line = check(base["failing"])
    assert code == 1 and line.startswith(f"FAIL {base['failing']} min_h=-")
    assert "; f1: min_h=" in line and "; f2:" not in line and "; f3:" not in line


def _drop_vehicle(config: dict[str, Any], name: str) -> dict[str, Any]:
    return {**config, "vehicles": [v for v in config["vehicles"] if v != name]}


# (id, edit of the safe platoon log, a reason the verdict must give)
MISMATCHES: list[tuple[str, dict[str, Any], str]] = [
    ("f1 removed", {"topics": prefixed("f1", None)},
     "the run metadata lists vehicle 'f1', the log has no /f1/… messages"),
    ("f1 renamed g1", {"topics": prefixed("f1", "g1")},
     "the log has /g1/… messages, but 'g1' is not a vehicle the run metadata lists "
     "(f1, f2, f3)"),
    ("f1 renamed f01", {"topics": prefixed("f1", "f01")},
     "the run metadata lists vehicle 'f1', the log has no /f1/… messages"),
    ("f1 listed twice", {"config": lambda c: {**c, "vehicles": ["f1", "f1", "f2", "f3"]}},
     "the run metadata lists vehicle 'f1' twice"),
    ("f1 left out of vehicles", {"config": lambda c: _drop_vehicle(c, "f1")},
     "the run metadata has platoon 3 (vehicles f1 … f3) but lists vehicles f2, f3"),
    ("f1 left out of vehicles and platoon 2",
     {"config": lambda c: {**_drop_vehicle(c, "f1"), "platoon": 2}},
     "'f1' is not a vehicle the run metadata lists (f2, f3)"),
    ("no vehicles in the metadata",
     {"config": lambda c: {k: v for k, v in c.items() if k not in ("vehicles", "platoon")}},
     "the log has vehicle namespaces (f1, f2, f3) but its run metadata lists no vehicles"),
    ("platoon 4", {"config": lambda c: {**c, "platoon": 4}},
     "the run metadata has platoon 4 (vehicles f1 … f4) but lists vehicles f1, f2, f3"),
    ("f2 nested under f1", {"topics": prefixed("f2", "f1/f2")},
     "/f1/f2/acc/bas is nested under vehicle 'f1''s namespace"),
    ("no /f1/acc/gap", {"topics": only_without("/f1/acc/gap")},
     "vehicle 'f1' has /f1/lead/state but no /f1/acc/gap messages"),
    ("no /f1/acc/gap nor /f1/lead/state",
     {"topics": only_without("/f1/acc/gap", "/f1/lead/state")},
     "vehicle 'f1' has no /f1/acc/gap messages, yet every follower in the analytic world "
     "has a lead"),
    ("no /f1/acc/control", {"topics": only_without("/f1/acc/control")},
     "vehicle 'f1' has no /f1/acc/control messages (others do)"),
    ("a top-level /ego/state", {"topics": lambda t: [t, "/ego/state"] if t == "/f1/ego/state"
                                else [t]},
     "a top-level /ego/state stream beside the vehicles' namespaces (f1, f2, f3)"),
    ("/events copied under /f1/", {"topics": lambda t: [t, "/f1/events"] if t == "/events"
                                    else [t]},
     "a /f1/events topic under vehicle 'f1''s namespace, not one of its per-step topics"),
    ("an empty namespace", {"topics": lambda t: [t, "//ego/state"] if t == "/f1/ego/state"
                            else [t]},
     "a //ego/state topic of no vehicle, not one of its per-step topics"),
    ("an event names g1", {"events": lambda ev: ev[:-1] + [
        {"t": 1.0, "kind": "violation", "detail": {"vehicle": "g1", "state": "start"}},
        ev[-1]]},
     "a violation event at t=1.000 s names vehicle 'g1', which the log does not have "
     "(its vehicles: f1, f2, f3)"),
    ("an error names g1", {"events": lambda ev: ev[:-1] + [
        {"t": 1.0, "kind": "error", "detail": {"vehicle": "g1", "message": "x"}}, ev[-1]]},
     "an error event at t=1.000 s names vehicle 'g1'"),
    ("the end counts 4 vehicles", {"events": lambda ev: ev[:-1] + [
        {**ev[-1], "detail": {**ev[-1]["detail"], "vehicles": 4}}]},
     "the end event counts 4 controlled vehicles, the log has 3 (f1, f2, f3)"),
]  # fmt: skip


@pytest.mark.parametrize(
    ("edit", "reason"), [m[1:] for m in MISMATCHES], ids=[m[0] for m in MISMATCHES]
)
def test_a_log_whose_vehicles_disagree_is_unjudged_with_the_reason(base, tmp_path, edit, reason):
    path = edit_log(base["safe"], tmp_path / "edited.mcap", **edit)
    code, line = check(path)
    assert code == 2, line
    assert re.search(re.escape(reason), line), line
    assert line.startswith(f"UNJUDGED {path}: "), line


def test_the_cli_prints_the_reason_and_still_fails_a_vehicle_seen_failing(cli, base, tmp_path):
    """A mismatch never hides a vehicle whose own messages fail: FAIL, also UNJUDGED."""
    renamed = edit_log(base["failing"], tmp_path / "g1.mcap", topics=prefixed("f1", "g1"))
    res = cli("check", renamed)
    assert res.exit_code == 1, res.output
    line = res.stdout.strip()
    assert re.match(re.escape(f"FAIL {renamed} min_h=-") + r"\d+\.\d{3}m vehicles=3; g1: ", line)
    assert "also UNJUDGED: the run metadata lists vehicle 'f1', the log has no /f1/…" in line
    safe = edit_log(base["safe"], tmp_path / "g1-safe.mcap", topics=prefixed("f1", "g1"))
    res = cli("check", safe)
    assert res.exit_code == 2
    assert res.stdout.startswith(f"UNJUDGED {safe}: the run metadata lists vehicle 'f1'")


def test_a_single_follower_collision_log_with_a_safe_f1_copy_does_not_pass(
    cli, pid_short, pidb_short, tmp_path
):
    per_step = ("/ego/state", "/lead/state", "/acc/gap", "/acc/bas", "/acc/control")
    path = edit_log(pid_short, tmp_path / "copy.mcap", extra=pidb_short,
                    extra_topic=lambda t: f"/f1{t}" if t in per_step else None)  # fmt: skip
    assert check(pidb_short)[0] == 0 and check(pid_short)[0] == 1
    res = cli("check", path)
    assert res.exit_code == 1, res.output  # the top-level stream, judged as ego, collided
    line = res.stdout.strip()
    assert line.startswith(f"FAIL {path} min_h=-") and "; ego: " in line
    assert "the log has vehicle namespaces (f1) but its run metadata lists no vehicles" in line
    assert "a top-level /acc/bas stream beside the vehicles' namespaces (f1)" in line


# ---------------------------------------------------------------- item: arrivals


def _arriving_routes(tmp_path: Path, arrival: float) -> Path:
    from bas_acc.cosim.scenarios import SCENARIO_ROOT

    folder = tmp_path / "platoon_brake"
    shutil.copytree(SCENARIO_ROOT / "platoon_brake", folder)
    routes = folder / "platoon_brake.rou.xml"
    routes.write_text(routes.read_text().replace(
        'id="f1" type="follower_acc"', f'id="f1" type="follower_acc" arrivalPos="{arrival}"'
    ))  # fmt: skip
    return folder / "platoon_brake.sumocfg"


@pytest.fixture(scope="module")
def arrived(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """SUMO, platoon_brake with f1 leaving at x = 600 m (about 4.5 s in), f1 and f2 for 8 s."""
    tmp = tmp_path_factory.mktemp("arrive")
    out = run(resolve_run_config(world="sumo", sumo_config=str(_arriving_routes(tmp, 600.0)),
                                 ego="f1,f2", duration=8.0), out=tmp / "arrive.mcap")  # fmt: skip
    assert out.result.reason == "duration"
    return out.path


def test_a_vehicle_that_arrives_is_judged_over_its_own_stream(cli, arrived):
    raw = raw_mcap.by_topic(arrived, ["/f1/ego/state", "/f2/ego/state", "/events"])
    f1_last = raw["/f1/ego/state"][-1][0] / 1e9
    (gone,) = [e for _, e in raw["/events"] if e["kind"] == "warning" and "vehicle" in e["detail"]]
    assert gone["detail"] == {**gone["detail"], "vehicle": "f1", "reason": "ego_arrived"}
    assert 3.0 < f1_last < 6.0 and gone["t"] == pytest.approx(f1_last + 0.01, abs=1e-9)
    assert raw["/f2/ego/state"][-1][0] == 8_000_000_000  # f2 drove to the end
    assert (_h(arrived, "f1") > 0).all() and (_h(arrived, "f2") > 0).all()
    res = cli("check", arrived)
    assert res.exit_code == 0, res.output
    summary = json.loads(cli("inspect", "--json", arrived).stdout)
    assert summary["verdict"] == "pass" and summary["end_reason"] == "duration"  # the run's
    assert re.fullmatch(re.escape(f"PASS {arrived} min_h=") + r"\d+\.\d{3}m vehicles=2",
                        res.stdout.strip())  # fmt: skip


def test_the_views_of_an_arrived_vehicle_keep_the_events_as_logged(cli, arrived, tmp_path):
    """Only the judging ends f1 at its arrival: ``export --vehicle f1`` writes the run's end."""
    import csv

    res = cli("export", arrived, "--vehicle", "f1", "-o", tmp_path / "f1.csv")
    assert res.exit_code == 0, res.output
    with (tmp_path / "f1.events.csv").open() as f:
        rows = [(r["kind"], json.loads(r["detail"])) for r in csv.DictReader(f)]
    assert [k for k, _ in rows] == ["warning", "end"]
    assert rows[1][1] == {"reason": "duration", "steps": 800, "vehicles": 2}


def test_a_vehicle_that_left_otherwise_stays_unjudged(arrived, tmp_path):
    """The same log with f1's arrival turned into ``ego_left`` (removed, teleported)."""

    def left(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return [{**e, "detail": {**e["detail"], "reason": "ego_left"}}
                if e["kind"] == "warning" and e["detail"].get("vehicle") == "f1" else e
                for e in events]  # fmt: skip

    path = edit_log(arrived, tmp_path / "left.mcap", events=left)
    code, line = check(path)
    assert code == 2
    assert re.search(r"f1: the end event is at t=8\.000 s, the steps end at t=\d\.\d{3} s", line)
    assert "f2:" not in line


def test_an_arrival_its_stream_contradicts_is_unjudged(base, tmp_path):
    """f3 'arrives' at 1 s in its events while its steps run on to 2 s."""
    arrival = {
        "t": 1.0,
        "kind": "warning",
        "detail": {"vehicle": "f3", "reason": "ego_arrived", "message": "f3 left"},
    }
    path = edit_log(base["safe"], tmp_path / "arrive.mcap",
                    events=lambda ev: ev[:-1] + [arrival, ev[-1]])  # fmt: skip
    code, line = check(path)
    assert code == 2
    assert "f3: the end event is at t=1.000 s, the steps end at t=2.000 s" in line
    assert "f1:" not in line and "f2:" not in line  # the others end with the run


# ------------------------------------------------------- item: a car with no leader


@pytest.fixture(scope="module")
def front_car(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """SUMO, ``--ego all`` on platoon_brake's network without its scenario: the front car too.

    Without the scenario file nothing marks ``lead`` as the scripted lead, so ``all`` is
    f1 … f8 and ``lead``, which drives at the front with no leader (3 s).
    """
    tmp = tmp_path_factory.mktemp("front")
    folder = tmp / "pb"
    from bas_acc.cosim.scenarios import SCENARIO_ROOT

    shutil.copytree(SCENARIO_ROOT / "platoon_brake", folder)
    (folder / "scenario.toml").unlink()
    cfg = resolve_run_config(world="sumo", sumo_config=str(folder / "platoon_brake.sumocfg"),
                             ego="all", duration=3.0)  # fmt: skip
    return run(cfg, out=tmp / "all.mcap").path


def test_a_controlled_car_without_a_leader_is_reported_and_the_others_judged(cli, front_car):
    with front_car.open("rb") as f:
        reader = make_reader(f)
        config = json.loads({m.name: m.metadata for m in reader.iter_metadata()}["run"]["config"])
        topics = {ch.topic for ch in reader.get_summary().channels.values()}
    assert config["vehicles"][-1] == "lead" and len(config["vehicles"]) == 9
    assert "/lead/ego/state" in topics and "/lead/acc/gap" not in topics
    assert "/lead/lead/state" not in topics
    assert all((_h(front_car, f"f{i}") > 0).all() for i in range(1, 9))
    res = cli("check", front_car)
    assert res.exit_code == 0, res.output
    line = res.stdout.strip()
    assert re.fullmatch(
        re.escape(f"PASS {front_car} min_h=") + r"\d+\.\d{3}m vehicles=8; "
        + re.escape("lead: no leader, not judged"), line
    ), line  # fmt: skip
    res = cli("inspect", "--json", front_car)
    summary = json.loads(res.stdout)
    assert summary["verdict"] == "pass" and list(summary["vehicles"])[-1] == "lead"
    assert summary["vehicles"]["lead"]["min_h_m"] is None
    assert summary["without_leader"] == ["lead"]


def test_a_collision_of_a_car_without_a_leader_or_no_car_with_one_is_unjudged(front_car, tmp_path):
    crash = {"t": 1.0, "kind": "collision", "detail": {"vehicle": "lead", "collider": "lead"}}
    path = edit_log(front_car, tmp_path / "crash.mcap",
                    events=lambda ev: ev[:-1] + [crash, ev[-1]])  # fmt: skip
    code, line = check(path)
    assert code != 0
    reason = "a collision event at t=1.000 s names vehicle 'lead', which had no leader"
    assert reason + ": its headway cannot be judged" in line

    def no_leads(t: str) -> list[str]:
        return [] if t.endswith(("/acc/gap", "/lead/state")) else [t]

    path = edit_log(front_car, tmp_path / "none.mcap", topics=no_leads)
    code, line = check(path)
    assert code == 2 and "no vehicle with a lead to judge" in line


# ---------------------------------------------------------------- property test

_VEHICLES = ("f1", "f2", "f3")
_NEW = st.sampled_from(["g1", "f01", "f4", "f1 ", "F1", "lead"])
_TOPIC = st.sampled_from(["/ego/state", "/lead/state", "/acc/gap", "/acc/bas", "/acc/control"])


def _topic_edit(kind: str, a: str, b: str, topic: str) -> Topics:
    def rename(t: str) -> list[str]:
        mine = t.startswith(f"/{a}/")
        rest = t[len(a) + 1 :] if mine else ""
        if kind == "drop" and mine:
            return []
        if kind == "rename" and mine:
            return [f"/{b}{rest}"]
        if kind == "copy" and mine:
            return [t, f"/{b}{rest}"]
        if kind == "nest" and mine:
            return [f"/{b}/{a}{rest}"]
        if kind == "drop_topic" and t == f"/{a}{topic}":
            return []
        if kind == "top_level" and t == f"/{a}{topic}":
            return [t, topic]
        return [t]

    return rename


_TOPIC_EDITS = st.builds(
    lambda kind, a, b, other, topic: ("topics", _topic_edit(
        kind, a, other if kind == "nest" else b, topic)),
    st.sampled_from(["drop", "rename", "copy", "nest", "drop_topic", "top_level"]),
    st.sampled_from(_VEHICLES), _NEW, st.sampled_from(_VEHICLES), _TOPIC,
)  # fmt: skip


def _config_edit(kind: str, a: str, b: str, n: int) -> Edit:
    def edit(c: dict[str, Any]) -> dict[str, Any]:
        vehicles = list(c.get("vehicles") or [])
        if kind == "drop_key":
            return {k: v for k, v in c.items() if k != "vehicles"}
        if kind == "drop_platoon":
            return {k: v for k, v in c.items() if k != "platoon"}
        if kind == "platoon":
            return {**c, "platoon": n}
        if kind == "drop":
            return {**c, "vehicles": [v for v in vehicles if v != a]}
        if kind == "twice":
            return {**c, "vehicles": vehicles + [a]}
        return {**c, "vehicles": [b if v == a else v for v in vehicles]}  # rename

    return edit


_CONFIG_EDITS = st.builds(
    lambda kind, a, b, n: ("config", _config_edit(kind, a, b, n)),
    st.sampled_from(["drop_key", "drop_platoon", "platoon", "drop", "twice", "rename"]),
    st.sampled_from(_VEHICLES), _NEW, st.integers(0, 5),
)  # fmt: skip


def _event_edit(kind: str, who: str, k: int, t: float) -> Edit:
    def edit(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
        events = [dict(e) for e in events]
        if kind == "remove" and events:
            del events[k % len(events)]
            return events
        if kind == "rename":
            for e in events:
                if isinstance(e.get("detail"), dict) and "vehicle" in e["detail"]:
                    e["detail"] = {**e["detail"], "vehicle": who}
            return events
        added = {
            "violation": {"vehicle": who, "state": "start", "h": -1.0},
            "collision": {"vehicle": who, "collider": who},
            "warning": {"vehicle": who, "reason": "ego_arrived", "message": "left"},
            "end": {"reason": "duration", "steps": 100},
        }[kind]
        events.append({"t": t, "kind": kind, "detail": added})
        return sorted(events, key=lambda e: e["t"])

    return edit


_EVENT_EDITS = st.builds(
    lambda kind, who, k, t: ("events", _event_edit(kind, who, k, t)),
    st.sampled_from(["remove", "rename", "violation", "collision", "warning", "end"]),
    st.sampled_from([*_VEHICLES, "g1", "f01"]), st.integers(0, 20),
    st.sampled_from([0.0, 0.5, 1.5, 2.98, 3.0]),
)  # fmt: skip


def _compose(edits: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, fn in edits:
        if key in out:
            first, second = out[key], fn
            if key == "topics":
                out[key] = lambda t, f=first, g=second: [y for x in f(t) for y in g(x)]
            else:
                out[key] = lambda x, f=first, g=second: g(f(x))
        else:
            out[key] = fn
    return out


@settings(max_examples=30, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
@given(st.lists(st.one_of(_TOPIC_EDITS, _CONFIG_EDITS, _EVENT_EDITS), min_size=1, max_size=3))
def test_no_edit_of_a_failing_platoon_log_passes(base, tmp_path, edits):
    path = edit_log(base["failing"], tmp_path / "edited.mcap", **_compose(edits))
    code, line = check(path)
    assert code != 0, line


def test_a_sumo_log_names_its_vehicles_four_times_and_all_must_agree(front_car, tmp_path):
    """f8 dropped from the topics and from ``vehicles``: ``ego``, ``vehicle_controllers``,
    ``vehicle_vtypes`` and the end's count still name or count it."""
    path = edit_log(front_car, tmp_path / "no-f8.mcap", topics=prefixed("f8", None),
                    config=lambda c: _drop_vehicle(c, "f8"))  # fmt: skip
    code, line = check(path)
    assert code == 2
    rest = "f1, f2, f3, f4, f5, f6, f7, lead"
    for key in ("ego", "vehicle_controllers", "vehicle_vtypes"):
        assert f"the run metadata's {key} (f1, f2, f3, f4, f5, f6, f7, f8, lead) and its " \
               f"vehicles ({rest}) disagree" in line  # fmt: skip
    assert f"the end event counts 9 controlled vehicles, the log has 8 ({rest})" in line
