"""The writer floor of the benchmarks writes exactly the recorder's messages.

``bench/loop.py`` and ``bench/loop_writer.py`` judge the recorder against
``write_floor``: the comparison is only fair if both files hold the same
messages on the same channels at the same log times, byte for byte. Read back
with the ``mcap`` library, not our reader.
"""

from collections import defaultdict

from mcap.reader import make_reader

from bas_acc.log.floor import write_floor, write_recorder

STEPS = 2500  # more than the floor's 2000 pre-built steps: its cycling is covered too


def messages(path):
    out = defaultdict(list)
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            out[channel.topic].append((message.log_time, message.data))
    return out


def test_floor_and_recorder_write_the_same_messages(tmp_path):
    write_floor(tmp_path / "floor.mcap", STEPS)
    write_recorder(tmp_path / "recorder.mcap", STEPS)
    floor, recorder = messages(tmp_path / "floor.mcap"), messages(tmp_path / "recorder.mcap")
    recorder.pop("/events", None)  # the recorder's own end-of-file bookkeeping, if any
    assert set(floor) == set(recorder) == {
        "/ego/state", "/lead/state", "/acc/gap", "/acc/bas", "/acc/control", "/disturbance",
        "/scene",
    }  # fmt: skip
    for topic in floor:
        assert len(floor[topic]) == (STEPS if topic != "/scene" else STEPS // 10), topic
        # the floor cycles its 2000 pre-built steps: the first cycle byte for byte, then times
        exact = 2000 if topic != "/scene" else 200
        assert floor[topic][:exact] == recorder[topic][:exact], topic
        assert [t for t, _ in floor[topic]] == [t for t, _ in recorder[topic]], topic


def test_recorder_writes_each_message_as_orjson_encodes_it_alone(tmp_path):
    # odd lead ids, steps without a lead or a gap or a barrier state, disturbances, NaN
    # and inf: the recorder's shortcuts must give the bytes of each message encoded alone
    from bas_acc.log.floor import step_messages, synthetic_steps
    from bas_acc.log.recorder import Recorder

    ids = ["lead", "a},{b", 'q"uo}te', "ünï,code", "lead"]
    steps = list(synthetic_steps(60))
    for i, s in enumerate(steps):
        s["lead_id"] = ids[(i // 6) % len(ids)]
        if i % 17 == 5:  # no lead and no gap
            s.update(lead_id=None, lead_x=None, lead_v=None, lead_a=None, D=None,
                     time_headway=None, h=None)  # fmt: skip
        if i % 13 == 7:  # a gap without a lead id, and no barrier state
            s.update(lead_id=None, z=None, beta=None)
        if i % 11 == 3:  # a disturbance and NaN / inf values
            s.update(d_actuator=0.5, z=float("nan"), beta=float("inf"))
    path = tmp_path / "r.mcap"
    with Recorder(path, {"tau_d": 1.8}) as rec:
        for s in steps:
            rec.record_step(s["t"], **{k: v for k, v in s.items() if k != "t"})
    got = messages(path)
    expected = defaultdict(list)
    for s in steps:
        ns = round(s["t"] * 1e9)
        for topic, data in step_messages(s):
            if topic == "/lead/state" and s["lead_id"] is None:
                continue
            if topic == "/acc/gap" and s["D"] is None:
                continue
            expected[topic].append((ns, data))
    for topic, msgs in expected.items():
        assert got[topic] == msgs, topic
