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
