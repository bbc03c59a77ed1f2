"""One verdict over all of a log's evidence: its events, its data, its configuration.

Real runs (the analytic world, and SUMO through libsumo with a route file where a
human-driven car rear-ends the ego), and copies of real logs rewritten record by record
with mcap's own reader and ``Writer`` (data-section CRC on, so every copy is intact):
a collision or violation event added, the end reason changed, the gap and lead removed,
the speed negated, positions moved, the configured ``dt`` changed. None of them passes;
the expected numbers come from the raw messages (``tests/raw_mcap.py``), not from
bas_acc's reader.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import raw_mcap
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mcap.reader import make_reader
from mcap.writer import Writer
from mcap_protobuf.decoder import DecoderFactory
from typer.testing import CliRunner

from bas_acc.analysis import check_file, summarize, write_junit
from bas_acc.cli import app
from bas_acc.cosim.scenarios import scenario_dir
from bas_acc.log import read_log
from bas_acc.log.topics import EVENT_KINDS, JUDGEABLE_END_REASONS, UNJUDGEABLE_END_REASONS

TAU = 1.8  # [s] every run here
NET = scenario_dir("paper") / "paper.net.xml"

# The paper's road, a lead at 10 m/s, the ego behind it, and a human-driven car that
# cannot brake (decel and emergencyDecel 0.5 m/s²) inserted behind the ego at 35 m/s
# without SUMO's insertion checks: it rear-ends the ego, which kept its own headway.
REAR_END_ROUTES = """<?xml version="1.0" encoding="UTF-8"?>
<routes>
    <vType id="lead_const" length="5.0" minGap="2.5" maxSpeed="10.0" accel="2.6" decel="4.5"
           sigma="0.0"/>
    <vType id="ego_external" length="5.0" minGap="2.5" maxSpeed="60.0" accel="5.0" decel="9.0"
           emergencyDecel="20.0" sigma="0.0"/>
    <vType id="reckless" length="5.0" minGap="2.5" maxSpeed="35.0" accel="3.0" decel="0.5"
           emergencyDecel="0.5" sigma="0.0"/>
    <route id="r_road" edges="road"/>
    <vehicle id="lead" type="lead_const" route="r_road" depart="0.00" departPos="165.0"
             departSpeed="10.0"/>
    <vehicle id="ego" type="ego_external" route="r_road" depart="0.00" departPos="10.0"
             departSpeed="18.0"/>
    <vehicle id="human" type="reckless" route="r_road" depart="5.00" departPos="0"
             departSpeed="35.0" insertionChecks="none"/>
</routes>
"""

# plain PID (speed only) behind a lead that drops to 14 m/s for a second, then speeds away:
# h <= 0 from t = 2.05 s for 1.45 s, then safe again; at 0.25 Hz no logged step sees it
BRIEF = ["--world", "analytic", "--controller", "pid", "--lead",
         "steps(t=1;2, v=20;14;30, accel=8)", "--initial", "20,20,40", "--v-desired", "20",
         "--duration", "10", "--dt", "0.05"]  # fmt: skip


def run_json(*args: Any) -> dict[str, Any]:
    """``bas-acc run ... --json``: the run's own summary."""
    res = CliRunner().invoke(app, ["run", *map(str, args), "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def raw_h(path: Path) -> list[tuple[float, float]]:
    """(t, D − τ·v) at every gap message, from the raw messages."""
    topics = raw_mcap.by_topic(path, ["/acc/gap", "/ego/state"])
    v = {ns: m["v"] for ns, m in topics["/ego/state"]}
    return [(ns / 1e9, m["D"] - TAU * v[ns]) for ns, m in topics["/acc/gap"]]


def raw_events(path: Path) -> list[dict[str, Any]]:
    return [m for _, m in raw_mcap.by_topic(path, ["/events"]).get("/events", [])]


Edit = Callable[[str, int, Any], Any]


def rewrite(
    source: Path,
    target: Path,
    *,
    message: Edit | None = None,
    events: Callable[[list[dict[str, Any]]], list[dict[str, Any]]] | None = None,
    config: Callable[[dict[str, Any]], dict[str, Any] | None] | None = None,
) -> Path:
    """Copy ``source`` with mcap's reader and ``Writer`` (data CRCs on), in log-time order.

    ``message(topic, log_time_ns, proto)`` edits a per-step message in place (its
    protobuf object, from the schema in the file) or returns None to leave it out;
    ``events(list)`` gives the ``/events`` messages to write (each at its ``t``);
    ``config(dict)`` the ``run`` metadata's configuration (None: no ``run`` record).
    """
    with source.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        metadata = list(reader.iter_metadata())
        records = list(reader.iter_messages(log_time_order=False))
    decode = DecoderFactory()
    decoders: dict[int, Any] = {}
    with target.open("wb") as out:
        w = Writer(out, enable_data_crcs=True)
        w.start(profile="", library="tests/analysis/test_check_evidence.py")
        for m in metadata:
            data = dict(m.metadata)
            if m.name == "run" and config is not None:
                changed = config(json.loads(data["config"]))
                if changed is None:
                    continue
                data["config"] = json.dumps(changed)
            w.add_metadata(m.name, data)
        schemas = {
            sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()
        }
        channels = {
            cid: w.register_channel(c.topic, c.message_encoding, schemas.get(c.schema_id, 0))
            for cid, c in summary.channels.items()
        }
        events_channel = next(c for cid, c in channels.items()
                              if summary.channels[cid].topic == "/events")  # fmt: skip
        queue: list[tuple[int, int, int, bytes]] = []
        logged = []
        for schema, channel, m in records:
            if channel.topic == "/events":
                logged.append(json.loads(m.data))
                continue
            data = m.data
            if message is not None and channel.message_encoding == "protobuf":
                if channel.id not in decoders:
                    decoders[channel.id] = decode.decoder_for("protobuf", schema)
                proto = decoders[channel.id](data)
                if message(channel.topic, m.log_time, proto) is None:
                    continue
                data = proto.SerializeToString()
            queue.append((m.log_time, 0, channels[channel.id], data))
        for e in events(logged) if events is not None else logged:
            queue.append((round(e["t"] * 1e9), 1, events_channel, json.dumps(e).encode()))
        for ns, _, cid, data in sorted(queue, key=lambda q: (q[0], q[1])):
            w.add_message(cid, ns, data, ns)
        w.finish()
    return target


# -- 1. an unforged run: a human-driven car rear-ends the ego --------------------------------


@pytest.fixture(scope="module")
def rear_end(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    folder = tmp_path_factory.mktemp("rear_end")
    (folder / "rear.rou.xml").write_text(REAR_END_ROUTES)
    (folder / "rear.sumocfg").write_text(
        '<?xml version="1.0" encoding="UTF-8"?>\n<configuration>\n<input>'
        f'<net-file value="{NET}"/><route-files value="rear.rou.xml"/></input>\n'
        '<time><begin value="0"/><end value="600"/></time>\n</configuration>\n'
    )
    log = folder / "rear.mcap"
    ran = run_json("--sumo-config", folder / "rear.sumocfg", "--gains", "K1",
                   "--duration", "30", "-o", log)  # fmt: skip
    return log, ran


@pytest.fixture(scope="module")
def rear_end_1hz(rear_end) -> tuple[Path, dict[str, Any]]:
    """The same run logged at 1 Hz (``--log-rate 1``): only its events show the collision."""
    folder = rear_end[0].parent
    log = folder / "rear-1hz.mcap"
    ran = run_json("--sumo-config", folder / "rear.sumocfg", "--gains", "K1",
                   "--duration", "30", "--log-rate", "1", "-o", log)  # fmt: skip
    return log, ran


def test_a_car_rear_ending_the_ego_fails_it_though_its_headway_held(cli, rear_end) -> None:
    log, ran = rear_end
    (hit,) = [e for e in raw_events(log) if e["kind"] == "collision"]
    assert (hit["detail"]["collider"], hit["detail"]["victim"]) == ("human", "ego")
    end = [e for e in raw_events(log) if e["kind"] == "end"][-1]
    assert end["detail"]["reason"] == "collision" and end["t"] == hit["t"]
    h = raw_h(log)
    assert min(x for _, x in h) > 0  # the ego kept its own headway throughout
    res = cli("check", log)
    assert res.exit_code == 1, res.output
    line = res.stdout.strip()
    assert line.startswith(f"FAIL {log} min_h=")
    assert f"; collision at t={hit['t']:.3f} s (human hit ego)" in line
    assert "UNJUDGED" not in line  # the evidence agrees: the victim is the ego
    assert ran["verdict"] == "fail" and ran["unjudgeable_reasons"] == []
    inspected = json.loads(cli("inspect", log, "--json").stdout)
    assert inspected["verdict"] == "fail" and inspected["collisions"] == 1


def test_junit_reports_the_collision_as_a_failure(rear_end, tmp_path) -> None:
    log, _ = rear_end
    result, _, _ = check_file(log)
    out = write_junit([(result, 0.1)], tmp_path / "report.xml")
    text = out.read_text()
    hit = next(e for e in raw_events(log) if e["kind"] == "collision")
    assert re.search(r'<failure [^>]*type="collision"', text), text
    assert f"collision at t={hit['t']:.3f} s (human hit ego)" in text


# -- 3. a decimated log: judged with its full-rate events, and says it is decimated ----------


@pytest.fixture(scope="module")
def brief(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, Any]]:
    log = tmp_path_factory.mktemp("brief") / "brief.mcap"
    return log, run_json(*BRIEF, "--log-rate", "0.25", "-o", log)


def test_a_decimated_log_fails_by_its_full_rate_violation_events(cli, brief) -> None:
    log, ran = brief
    starts = [e for e in raw_events(log) if e["kind"] == "violation"
              and e["detail"]["state"] == "start"]  # fmt: skip
    assert len(starts) == 1
    assert all(x > 0 for _, x in raw_h(log))  # no logged step shows it
    assert ran["violations"]["count"] == 1 and ran["verdict"] == "fail"  # the run saw it
    res = cli("check", log)
    assert res.exit_code == 1, res.output
    t0 = starts[0]["t"]
    assert f"first={t0:.2f}s" in res.stdout
    assert f"violation event at t={t0:.3f} s (h={starts[0]['detail']['h']:.3f} m," in res.stdout
    assert "decimated log: per-step topics every 80th step (0.25 Hz)" in res.stderr


def test_a_decimated_log_with_another_tau(cli, brief) -> None:
    """A stricter τ still counts the run's violation events; a looser one cannot judge them."""
    log, _ = brief
    t0 = next(e["t"] for e in raw_events(log) if e["kind"] == "violation")
    assert cli("check", log, "--tau", "2.5").exit_code == 1
    res = cli("check", log, "--tau", "1")
    assert res.exit_code == 2, res.output
    assert (f"UNJUDGED {log}: violation event at t={t0:.3f} s (tau=1.8 s) between the logged "
            "steps of a decimated log: cannot judge it with tau=1 s") in res.stdout  # fmt: skip


def test_grace_excuses_a_violation_only_its_events_show(cli, brief, tmp_path) -> None:
    """As in the steps: one that starts at a lead change and clears within the grace time."""
    log, _ = brief
    start = next(e for e in raw_events(log) if e["kind"] == "violation")
    end = next(e for e in raw_events(log) if e["detail"].get("state") == "end")
    took = end["t"] - start["t"]  # 1.45 s
    cut_in = _event_at(start["t"], "lead_changed", {"old_id": "lead", "new_id": "lead"})
    copy = rewrite(log, tmp_path / "cut-in.mcap", events=cut_in)
    assert cli("check", copy, "--grace", f"{took + 0.1:.2f}").exit_code == 0
    res = cli("check", copy, "--grace", f"{took - 0.1:.2f}")
    assert res.exit_code == 1 and f"violation event at t={start['t']:.3f} s" in res.stdout


@pytest.mark.parametrize("rate", [None, "0.25", "1"])
def test_the_run_summary_and_check_agree(cli, tmp_path, rear_end, rear_end_1hz, rate) -> None:
    """The verdict of a run's own summary is check's, for analytic and SUMO runs."""
    rates = [] if rate is None else ["--log-rate", rate]
    runs = {
        "brief": [*BRIEF, *rates],
        "pidb": ["--world", "analytic", "--duration", "5", *rates],
        "sumo-paper": ["--world", "sumo", "--scenario", "paper", "--duration", "5", *rates],
    }
    logs = [(name, tmp_path / f"{name}.mcap", args) for name, args in runs.items()]
    seen = {}
    for name, log, args in logs:
        seen[name] = run_json(*args, "-o", log)
    if rate != "0.25":  # the rear-end run (SUMO), at full rate and at 1 Hz
        log, ran = rear_end if rate is None else rear_end_1hz
        logs.append(("rear-end", log, []))
        seen["rear-end"] = ran
    for name, log, _ in logs:
        code = cli("check", log).exit_code
        assert {0: "pass", 1: "fail", 2: "unjudged"}[code] == seen[name]["verdict"], name
        assert summarize(read_log(log))["verdict"] == seen[name]["verdict"], name
    verdicts = {name: s["verdict"] for name, s in seen.items()}
    assert verdicts.pop("pidb") == verdicts.pop("sumo-paper") == "pass"
    assert set(verdicts.values()) == {"fail"}


# -- 5. logs rewritten with the official writer that must not pass --------------------------


def _event_at(t: float, kind: str, detail: dict[str, Any]) -> Callable[[list[Any]], list[Any]]:
    def add(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return [*events, {"t": t, "kind": kind, "detail": detail}]

    return add


def test_the_rewriting_itself_keeps_a_safe_log_passing(cli, pidb_short, tmp_path) -> None:
    copy = rewrite(pidb_short, tmp_path / "copy.mcap", message=lambda *_: True)
    assert cli("check", copy).exit_code == 0
    assert raw_mcap.by_topic(copy) == raw_mcap.by_topic(pidb_short)


def test_a_collision_event_added_fails(cli, pidb_short, tmp_path) -> None:
    detail = {"collider": "ego", "victim": "lead"}
    copy = rewrite(pidb_short, tmp_path / "c.mcap", events=_event_at(1.5, "collision",
                                                                       detail))  # fmt: skip
    D = {round(ns / 1e9, 9): m["D"] for ns, m in raw_mcap.by_topic(copy)["/acc/gap"]}
    res = cli("check", copy)
    assert res.exit_code == 1, res.output
    assert "; collision at t=1.500 s (ego hit lead)" in res.stdout
    large = f"collision at t=1.500 s (ego hit lead), but the gap is D={D[1.5]:.3f} m"
    assert f"also UNJUDGED: {large}" in res.stdout
    assert D[1.5] > 10  # a gap that stays large


def test_a_violation_event_added_fails(cli, pidb_short, tmp_path) -> None:
    h = dict(raw_h(pidb_short))
    add = _event_at(1.0, "violation", {"state": "start", "h": -1.0})
    copy = rewrite(pidb_short, tmp_path / "v.mcap", events=add)
    res = cli("check", copy)
    assert res.exit_code == 1, res.output
    assert "violation event at t=1.000 s (h=-1.000 m, open; not in the logged steps)" in res.stdout
    assert f"also UNJUDGED: violation event at t=1.000 s, but h={h[1.0]:.3f} m > 0 at t=1.000 s" \
        in res.stdout  # fmt: skip


def test_the_end_reason_changed_to_collision_fails(cli, pidb_short, tmp_path) -> None:
    def to_collision(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return [{**e, "detail": {**e["detail"], "reason": "collision"}} if e["kind"] == "end"
                else e for e in events]  # fmt: skip

    copy = rewrite(pidb_short, tmp_path / "e.mcap", events=to_collision)
    (end,) = [e for e in raw_events(copy) if e["kind"] == "end"]
    res = cli("check", copy)
    assert res.exit_code == 1, res.output
    assert f"; end event at t={end['t']:.3f} s (reason collision)" in res.stdout


def test_the_gap_and_lead_removed_while_the_collision_stays(cli, pid20, tmp_path) -> None:
    def before_10s(topic: str, ns: int, proto: Any) -> Any:
        return None if topic in ("/acc/gap", "/lead/state") and ns > 10_000_000_000 else proto

    copy = rewrite(pid20, tmp_path / "g.mcap", message=before_10s)
    hit = next(e for e in raw_events(copy) if e["kind"] == "collision")
    assert max(t for t, _ in raw_h(copy)) <= 10.0
    assert all(x > 0 for _, x in raw_h(copy))  # what is left of the gap is safe
    res = cli("check", copy)
    assert res.exit_code == 1, res.output
    line = res.stdout
    assert f"; collision at t={hit['t']:.3f} s (ego hit lead)" in line
    assert (f"collision at t={hit['t']:.3f} s (ego hit lead), but no /acc/gap message within "
            "0.01 s before it") in line  # fmt: skip


def test_the_follower_speed_negated(cli, pid_short, pidb_short, tmp_path) -> None:
    def negate(topic: str, ns: int, proto: Any) -> Any:
        if topic == "/ego/state":
            proto.v = -proto.v
        return proto

    steps = len(raw_h(pidb_short))
    safe = rewrite(pidb_short, tmp_path / "n.mcap", message=negate)
    res = cli("check", safe)
    assert res.exit_code == 2, res.output
    assert f"UNJUDGED {safe}: negative follower speed at {steps} steps with a gap message" \
        in res.stdout  # fmt: skip
    hit = rewrite(pid_short, tmp_path / "nc.mcap", message=negate)  # D < 0 at its collision
    assert min(m["D"] for _, m in raw_mcap.by_topic(hit)["/acc/gap"]) < 0
    res = cli("check", hit)
    assert res.exit_code == 1 and "negative follower speed" in res.stdout, res.output


def test_a_configured_dt_of_10_s_over_a_10_s_hole(cli, tmp_path) -> None:
    log = tmp_path / "safe.mcap"
    run_json("--world", "analytic", "--duration", "20", "--dt", "0.1", "-o", log)
    assert cli("check", log).exit_code == 0

    def hole(topic: str, ns: int, proto: Any) -> Any:
        return None if 5_000_000_000 < ns < 15_000_000_000 else proto

    holed = rewrite(log, tmp_path / "hole.mcap", message=hole)
    res = cli("check", holed)
    assert res.exit_code == 2 and "/ego/state skips from t=5.000 s to t=15.000 s" in res.stdout
    forged = rewrite(log, tmp_path / "dt10.mcap", message=hole,
                     config=lambda c: {**c, "dt": 10.0})  # fmt: skip
    res = cli("check", forged)
    assert res.exit_code == 2, res.output
    assert ("/ego/state steps are 0.1 s apart at t=0.000 s (median 0.1 s), closer than the "
            "configured dt=10 s") in res.stdout  # fmt: skip
    assert "skips from" not in res.stdout  # the hole looks like one step of 10 s
    # a dt of 0.08 s under steps 0.1 s apart: no step closer than dt, none a hole of 1.5 dt
    res = cli("check", rewrite(log, tmp_path / "dt008.mcap", config=lambda c: {**c, "dt": 0.08}))
    assert res.exit_code == 2, res.output
    assert "/ego/state steps are 0.1 s apart (median), not the configured dt=0.08 s" in res.stdout
    # nor does a log_decimation that claims every 200th step hide it: its median step is dt
    claimed = rewrite(log, tmp_path / "dec.mcap", message=hole, config=lambda c: {
        **c, "log_decimation": {"rate_hz": 0.05, "every_steps": 200}})  # fmt: skip
    res = cli("check", claimed)
    assert res.exit_code == 2, res.output
    assert "/ego/state skips from t=5.000 s to t=15.000 s (1 holes, logged every 0.1 s)" \
        in res.stdout  # fmt: skip


# -- 2. other disagreements: positions against gaps, events after the last step -------------


def test_positions_that_disagree_with_the_gap(cli, pidb_short, tmp_path) -> None:
    def moved(topic: str, ns: int, proto: Any) -> Any:
        if topic == "/lead/state" and ns == 1_000_000_000:
            proto.x += 5.0
        return proto

    copy = rewrite(pidb_short, tmp_path / "x.mcap", message=moved)
    raw = raw_mcap.by_topic(copy)
    at = {topic: next(m for ns, m in raw[topic] if ns == 1_000_000_000)
          for topic in ("/lead/state", "/ego/state", "/acc/gap")}  # fmt: skip
    diff = at["/lead/state"]["x"] - at["/ego/state"]["x"]
    assert diff - at["/acc/gap"]["D"] == pytest.approx(5.0)
    res = cli("check", copy)
    assert res.exit_code == 2, res.output
    assert (f"lead x - ego x is not the gap D at 1 step (first at t=1.000 s: x_lead - x_ego = "
            f"{diff:.3f} m, D = {at['/acc/gap']['D']:.3f} m)") in res.stdout  # fmt: skip


def test_an_event_after_the_last_step(cli, pidb_short, tmp_path) -> None:
    last = max(t for t, _ in raw_h(pidb_short))
    add = _event_at(last + 1.0, "lead_changed", {"old_id": "lead", "new_id": None})
    res = cli("check", rewrite(pidb_short, tmp_path / "late.mcap", events=add))
    assert res.exit_code == 2, res.output
    assert (f"1 event after the last step at t={last:.3f} s (first: lead_changed at "
            f"t={last + 1:.3f} s)") in res.stdout  # fmt: skip


# -- 4. random edits of a failing log's events and metadata never pass ----------------------

_DETAIL = st.dictionaries(
    st.sampled_from(
        ["state", "reason", "h", "D", "v", "duration", "collider", "victim", "vehicle", "cause"]
    ),
    st.one_of(
        st.none(),
        st.booleans(),
        st.floats(allow_nan=False, allow_infinity=False),
        st.sampled_from(
            [
                "start",
                "end",
                "open",
                "ego",
                "lead",
                "cut_in",
                *JUDGEABLE_END_REASONS,
                *UNJUDGEABLE_END_REASONS,
            ]
        ),
    ),
    max_size=4,
)
_CONFIG = st.dictionaries(
    st.sampled_from(["tau_d", "dt", "duration", "log_decimation", "ego", "vehicles"]),
    st.one_of(
        st.none(),
        st.floats(min_value=-1, max_value=200, allow_nan=False),
        st.integers(-2, 1000),
        st.just({"every_steps": 1}),
        st.just({"every_steps": 7}),
        st.just(["f1"]),
        st.text(max_size=3),
    ),
    max_size=3,
)


@st.composite
def edits(draw: st.DrawFn, events: list[dict[str, Any]], last: float) -> dict[str, Any]:
    """Edits that keep the failing events' kind: anything else about the events may change."""
    out = []
    for e in events:
        failing = e["kind"] in ("violation", "collision")
        if not failing and draw(st.booleans()):
            continue  # left out
        kind = e["kind"] if failing else draw(st.sampled_from(sorted(EVENT_KINDS)))
        t = e["t"] if draw(st.booleans()) else draw(st.floats(0.0, last + 5.0))
        detail = e["detail"] if draw(st.booleans()) else draw(_DETAIL)
        out.append({"t": round(t, 3), "kind": kind, "detail": detail})
    for _ in range(draw(st.integers(0, 2))):
        out.append(
            {
                "t": round(draw(st.floats(0.0, last + 5.0)), 3),
                "kind": draw(st.sampled_from(sorted(EVENT_KINDS))),
                "detail": draw(_DETAIL),
            }
        )
    config = draw(st.one_of(st.just("keep"), st.just(None), _CONFIG))
    return {"events": out, "config": config}


@pytest.mark.parametrize("base", ["brief", "rear_end_1hz"])
def test_random_edits_of_a_failing_log_never_pass(request, tmp_path_factory, base) -> None:
    log = request.getfixturevalue(base)
    log = log[0] if isinstance(log, tuple) else log
    events = raw_events(log)
    last = max(t for t, _ in raw_h(log))
    folder = tmp_path_factory.mktemp("edits")

    @settings(max_examples=25, deadline=None, derandomize=True,
              suppress_health_check=[HealthCheck.function_scoped_fixture])  # fmt: skip
    @given(edit=edits(events, last))
    def never_passes(edit: dict[str, Any]) -> None:
        config = edit["config"]

        def new_config(c: dict[str, Any]) -> dict[str, Any] | None:
            if config == "keep":
                return c
            return None if config is None else {**c, **config}

        copy = rewrite(log, folder / "edit.mcap", events=lambda _: edit["events"],
                       config=new_config)  # fmt: skip
        result, _, code = check_file(copy)
        assert code != 0, result.line()

    never_passes()


def test_an_error_event_leaves_a_safe_log_unjudged(cli, pidb_short, tmp_path) -> None:
    """A plugin's failure recorded in the log is evidence, whatever the end event says."""
    said = "controller 'x:Y' step raised RuntimeError: boom at t=1.000 s"
    copy = rewrite(pidb_short, tmp_path / "e.mcap",
                   events=_event_at(1.0, "error", {"message": said}))  # fmt: skip
    res = cli("check", copy)
    assert res.exit_code == 2, res.output
    assert f"an error event at t=1.000 s: {said}" in res.stdout


@pytest.mark.parametrize("kind", ["VIOLATION", "violation ", "note"])
def test_an_event_of_a_kind_bas_acc_never_writes_is_unjudged(cli, pidb_short, tmp_path, kind):
    """A relabelled violation must not vanish from the evidence (a decimated log has only it)."""
    copy = rewrite(pidb_short, tmp_path / "k.mcap",
                   events=_event_at(1.0, kind, {"state": "start", "h": -0.04}))  # fmt: skip
    res = cli("check", copy)
    assert res.exit_code == 2, res.output
    assert f"of a kind bas_acc does not write (first: {kind!r} at t=1.000 s)" in res.stdout


@pytest.mark.parametrize("reason", ["ego_arrived", "lead_arrived", "stop_trigger"])
def test_an_end_the_analytic_world_cannot_write_is_unjudged(cli, pidb_short, tmp_path, reason):
    def end_by(events: list[dict[str, Any]]) -> list[dict[str, Any]]:
        return [e if e["kind"] != "end" else {**e, "detail": {**e["detail"], "reason": reason}}
                for e in events]  # fmt: skip

    copy = rewrite(pidb_short, tmp_path / "a.mcap", events=end_by)
    res = cli("check", copy)
    assert res.exit_code == 2, res.output
    assert f"end reason {reason!r} is not one the analytic world writes" in res.stdout
