"""bas_acc.log.live: `bas-acc run --live` watched by a real Foxglove WebSocket client.

Real `bas-acc run` processes serve foxglove-sdk's WebSocket server; the client
is the `websockets` package speaking the Foxglove WebSocket protocol
(serverInfo, advertise, subscribe; binary message data 0x01 and time 0x02).
What is judged: the channels advertised are the log's and only those (topics,
schema names, encodings, schemas), every
message received is the log's message at that log time byte for byte, `/acc/gap`
(decoded from the advertised protobuf schema) has t increasing, the server's time is a step's
time and increases, the log of a watched run is message by message that of an
unwatched one, Ctrl-C ends both, and bad options are one line before the run.
"""

from __future__ import annotations

import asyncio
import base64
import json
import os
import signal
import socket
import struct
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import orjson
import pytest
from google.protobuf import descriptor_pb2
from mcap.reader import make_reader
from mcap.records import Schema
from raw_mcap import decoder
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

import bas_acc
from bas_acc.log import read_log
from bas_acc.log.live import LiveView

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = Path(bas_acc.__file__).parent / "foxglove_layout.json"
SUBPROTOCOL = "foxglove.sdk.v1"  # foxglove-sdk 0.30 refuses the older foxglove.websocket.v1
RUN = ("run", "--world", "analytic", "--controller", "pidb", "--gains", "K2")


def _env() -> dict[str, str]:
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    return dict(os.environ, PYTHONPATH=path, PYTHONUNBUFFERED="1")


def _start(*args: str) -> tuple[subprocess.Popen, str]:
    """A `bas-acc run --live --port 0 ...` process and the address it printed."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "bas_acc.cli", *RUN, "--live", "--port", "0", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=_env(),
        cwd=ROOT,
    )
    lines = []
    for line in proc.stderr:  # the address comes before the run starts
        lines.append(line)
        if line.startswith("live: ws://"):
            return proc, line.split()[1]
    proc.wait()
    raise AssertionError(f"no address printed (exit {proc.returncode}): {''.join(lines)}")


@dataclass
class Watched:
    """What a client saw: server info, channels by id, messages per topic, server times."""

    info: dict
    channels: dict[int, dict] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    times: list[int] = field(default_factory=list)

    def topic(self, name: str) -> list[tuple[int, bytes]]:
        return self.messages.get(name, [])


async def _frames(ws, timeout: float):
    """The server's frames until it closes; still open after ``timeout`` [s]: TimeoutError."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while True:
        yield await asyncio.wait_for(ws.recv(), max(deadline - loop.time(), 0.0))


async def _watch(url: str, *, on_gap=None, timeout: float = 120.0) -> Watched:
    """Subscribe to every channel as it is advertised; read until the server closes.

    A server still open after ``timeout`` [s] fails the test with what was heard,
    instead of the test waiting as long as the run lasts.
    """
    async with connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        watched = Watched(info=json.loads(await ws.recv()))
        by_subscription: dict[int, str] = {}
        try:
            async for frame in _frames(ws, timeout):
                if isinstance(frame, str):
                    msg = json.loads(frame)
                    if msg["op"] != "advertise":
                        continue
                    subs = []
                    for ch in msg["channels"]:
                        watched.channels[ch["id"]] = ch
                        sub = len(by_subscription) + 1
                        by_subscription[sub] = ch["topic"]
                        subs.append({"id": sub, "channelId": ch["id"]})
                    await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif frame[0] == 0x01:  # message data: subscription u32, log time u64, payload
                    sub, log_time = struct.unpack_from("<IQ", frame, 1)
                    topic = by_subscription[sub]
                    watched.messages.setdefault(topic, []).append((log_time, bytes(frame[13:])))
                    if on_gap is not None and topic == "/acc/gap":
                        on_gap(len(watched.messages[topic]))
                elif frame[0] == 0x02:  # time: u64
                    watched.times.append(struct.unpack_from("<Q", frame, 1)[0])
        except ConnectionClosed:
            pass
        except TimeoutError:
            heard = {topic: len(m) for topic, m in sorted(watched.messages.items())}
            advertised = sorted(ch["topic"] for ch in watched.channels.values())
            raise AssertionError(
                f"the server was still open after {timeout:g} s: advertised {advertised}, "
                f"messages heard {heard}, {len(watched.times)} times"
            ) from None
    return watched


def _unheard(watched: Watched, messages: list[tuple[str, int, int, bytes]]) -> set[str]:
    """The log's topics with a message at every step the client heard /acc/gap at, never heard.

    Such a topic was written while the client listened, so it was never subscribed to
    (foxglove-sdk refuses a subscription that outruns its channel's advertisement).
    """
    steps = {ns for ns, _ in watched.topic("/acc/gap")}
    logged_at: dict[str, set[int]] = {}
    for topic, ns, _, _ in messages:
        logged_at.setdefault(topic, set()).add(ns)
    return {tp for tp, at in logged_at.items() if steps <= at} - set(watched.messages)


def _mcap(path: Path) -> tuple[dict, list[tuple[str, int, int, bytes]], dict[str, str]]:
    """The log read by mcap's own reader: channels, messages, the ``run`` metadata."""
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {}
        for ch in summary.channels.values():
            schema = summary.schemas[ch.schema_id]
            channels[ch.topic] = (schema.name, ch.message_encoding, schema.encoding, schema.data)
        messages = [
            (ch.topic, m.log_time, m.publish_time, m.data)
            for _, ch, m in reader.iter_messages(log_time_order=False)
        ]
        (run_meta,) = [m.metadata for m in reader.iter_metadata() if m.name == "run"]
    return channels, messages, dict(run_meta)


def _advertised(watched: Watched) -> dict:
    out = {}
    for ch in watched.channels.values():
        data = ch["schema"].encode() if ch["schemaEncoding"] != "protobuf" else None
        if data is None:
            data = base64.b64decode(ch["schema"])
        out[ch["topic"]] = (ch["schemaName"], ch["encoding"], ch["schemaEncoding"], data)
    return out


def _decoded(watched: Watched, topic: str) -> list[tuple[int, dict]]:
    """``topic``'s messages received, decoded from the advertised schema (raw_mcap's official
    decoders: protobuf from the base64 ``FileDescriptorSet``, or JSON)."""
    (ch,) = [c for c in watched.channels.values() if c["topic"] == topic]
    name, encoding, schema_encoding, data = _advertised(watched)[topic]
    decode = decoder(encoding, Schema(id=ch["id"], name=name, encoding=schema_encoding, data=data))
    return [(ns, decode(payload)) for ns, payload in watched.topic(topic)]


def _layout_topics() -> set[str]:
    """The logged topics the shipped Foxglove layout reads (its script's output left out)."""
    layout = json.loads(LAYOUT.read_text())
    topics = set()
    for cfg in layout["configById"].values():
        topics.update(p["value"].rpartition(".")[0] for p in cfg.get("paths", ()))
        topics.update(cfg.get("topics", {}))
        if "topicPath" in cfg:
            topics.add(cfg["topicPath"])
    for node in layout["userNodes"].values():
        (inputs,) = [ln for ln in node["sourceCode"].splitlines() if "inputs =" in ln]
        topics.update(json.loads(inputs.split("=", 1)[1].strip().rstrip(";")))
    return {t for t in topics if not t.startswith("/foxglove_script/")}


def test_a_watched_run_streams_the_logs_channels_and_messages_and_leaves_the_log_unchanged(
    tmp_path,
):
    duration, speed = 4.0, 2.0
    watched_log, plain_log = tmp_path / "watched.mcap", tmp_path / "plain.mcap"
    proc, url = _start(
        "--duration", str(duration), "--speed", str(speed), "-o", str(watched_log), "--json"
    )
    try:
        watched = asyncio.run(_watch(url))
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert watched.info["op"] == "serverInfo" and "time" in watched.info["capabilities"]
    subprocess.run(
        [sys.executable, "-m", "bas_acc.cli", *RUN, "--duration", str(duration),
         "-o", str(plain_log)],
        check=True, env=_env(), cwd=ROOT, capture_output=True,
    )  # fmt: skip

    channels, messages, run_meta = _mcap(watched_log)
    # the channels advertised are the log's, and only those: topics, schema names,
    # encodings, schemas (this run has no disturbances: no /disturbance in either)
    advertised = _advertised(watched)
    assert "/disturbance" not in channels and "/disturbance" not in advertised
    assert advertised == channels
    assert len(watched.channels) == len(channels)  # each advertised once
    (file,) = descriptor_pb2.FileDescriptorSet.FromString(advertised["/acc/gap"][3]).file
    assert [f.name for f in file.message_type[0].field] == ["t", "D", "time_headway", "h"]
    assert {"/acc/gap", "/ego/state", "/scene", "/events"} <= set(channels)
    assert _layout_topics() <= set(channels)  # the shipped layout finds its topics live

    # /acc/gap arrives with t increasing, its log time the step's time
    gap = _decoded(watched, "/acc/gap")
    assert len(gap) >= 10
    ts = [message["t"] for _, message in gap]
    assert all(b > a for a, b in zip(ts, ts[1:], strict=False))
    assert [ns for ns, _ in gap] == [round(t * 1e9) for t in ts]
    assert _unheard(watched, messages) == set()  # every subscription was taken
    # every message received is the log's message at that log time, byte for byte
    logged: dict[tuple[str, int], bytes] = {(tp, ns): data for tp, ns, _, data in messages}
    for topic, received in watched.messages.items():
        for ns, payload in received:
            assert logged[(topic, ns)] == payload, (topic, ns)
    # the server's clock is the simulation's: each time sent is a step's, never going back
    steps = {ns for tp, ns, _, _ in messages if tp == "/ego/state"}
    assert len(watched.times) >= 10 and set(watched.times) <= steps
    assert watched.times == sorted(watched.times)

    # paced: a run of `duration` simulated seconds at `speed` takes at least duration/speed
    # of wall time (a lower bound: a slow machine cannot break it)
    assert json.loads(out)["wall_s"] >= duration / speed - 0.02

    # the watched log is, message by message, the log of the same run without --live
    plain_channels, plain_messages, plain_meta = _mcap(plain_log)
    assert plain_channels == channels
    assert plain_messages == messages
    config, plain_config = (
        orjson.loads(run_meta.pop("config")),
        orjson.loads(plain_meta.pop("config")),
    )
    assert config.pop("out") == str(watched_log) and plain_config.pop("out") == str(plain_log)
    assert config == plain_config and run_meta == plain_meta


def test_ctrl_c_stops_the_run_and_the_server_and_closes_the_log(tmp_path):
    log = tmp_path / "live.mcap"
    proc, url = _start("--duration", "600", "--speed", "1", "-o", str(log))
    sent = []

    def interrupt_after_some(n: int) -> None:
        if n >= 20 and not sent:
            proc.send_signal(signal.SIGINT)
            sent.append(time.monotonic())

    try:
        # ends: server closed; 60 s bounds the 600-s run if the signal never goes
        watched = asyncio.run(_watch(url, on_gap=interrupt_after_some, timeout=60.0))
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert sent, "the client saw fewer than 20 /acc/gap messages"
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("error: interrupted by SIGINT at t=")
    result = read_log(log)
    assert not result.truncated, result.warnings
    (end,) = [e for e in result.events if e["kind"] == "end"]
    assert end["detail"]["reason"] == "interrupted" and end["detail"]["signal"] == "SIGINT"
    assert end["t"] < 600
    # what the client got is in the log, which goes on to the step the signal ended
    gap_t = [message["t"] for _, message in _decoded(watched, "/acc/gap")]
    assert gap_t and gap_t[-1] <= float(result.topic("/acc/gap")["t"][-1])
    assert _unheard(watched, _mcap(log)[1]) == set()  # every subscription was taken


def test_pacing_waits_for_each_steps_wall_time():
    view = LiveView(port=0, speed=50.0)
    view.start()
    try:
        t_wall0 = time.perf_counter()
        for k in range(11):
            view.at(k * 0.1)  # 0.1 s simulated: 2 ms of wall time at 50x
            assert time.perf_counter() - t_wall0 >= k * 0.1 / 50.0 - 1e-9
    finally:
        view.stop()
    assert view.app_url() is None  # stopped


def test_a_live_view_needs_the_log():
    from bas_acc.cosim.run import resolve_run_config, run
    from bas_acc.errors import ConfigError

    cfg = resolve_run_config(world="analytic", duration=1.0, record=False)
    with LiveView(port=0) as view, pytest.raises(ConfigError, match="needs record=true"):
        run(cfg, live=view)


def _cli_run(cli, *args):
    res = cli(*RUN, "--duration", "1", *args)
    return res.exit_code, res.stdout, res.stderr


@pytest.fixture
def busy_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        yield s.getsockname()[1]


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (("--live", "--port", "70000"), "port must be an integer in 0..65535 (0: any free port), got port=70000"),  # noqa: E501
        (("--live", "--port", "-1"), "port must be an integer in 0..65535"),
        (("--live", "--speed", "nan"), "speed must be a finite number >= 0 (times real time, 0: as fast as it goes), got speed=nan"),  # noqa: E501
        (("--live", "--speed", "inf"), "got speed=inf"),
        (("--live", "--speed", "-1"), "got speed=-1.0"),
        (("--live", "--no-record"), "--live streams the log as it is written: it cannot go with --no-record"),  # noqa: E501
        (("--speed", "2"), "--speed applies only with --live"),
        (("--port", "9000", "--speed", "2"), "--port and --speed apply only with --live"),
        (("--live", "--port", "BUSY"), "cannot be used for --live (Failed to bind port: Address already in use"),  # noqa: E501
    ],
)  # fmt: skip
def test_bad_live_options_are_one_line_exit_2_before_the_run(tmp_path, cli, busy_port, args, words):
    out_path = tmp_path / "x.mcap"
    args = tuple(str(busy_port) if a == "BUSY" else a for a in args)
    code, out, err = _cli_run(cli, *args, "-o", out_path)
    assert code == 2
    assert err.count("\n") == 1 and err.startswith("error: ") and words in err, err
    assert out == "" and not out_path.exists()  # refused before the run


def test_speed_zero_runs_as_fast_as_it_goes(tmp_path):
    # ten minutes of simulated time at dt = 0.05 s: paced at 1x it would outlast the timeout
    proc, _url = _start("--duration", "600", "--dt", "0.05", "--speed", "0",
                        "-o", str(tmp_path / "fast.mcap"))  # fmt: skip
    try:
        _, err = proc.communicate(timeout=300)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, err
    assert read_log(tmp_path / "fast.mcap").duration_s == pytest.approx(600.0)
