"""Reader benchmark: this tree's read_log against earlier ones and plain mcap, one run.

Writes the same ``--steps`` steps (six per-step messages plus ``/scene`` at 10 Hz)
twice: with this tree's Recorder (protobuf per-step topics) and with the Recorder
of ``--json-writer`` (default ``a48e961``, the last JSON one), then, interleaved and
repeated (the order rotates each round), reads them in a fresh process each time:

- ``read_log`` of this tree on its own (protobuf) log, and on the JSON log (how
  fast it still reads logs written before protobuf);
- ``read_log`` of each ``--against`` revision on the JSON log (its ``bas_acc``
  package exported with ``git archive``, the same venv). Defaults: ``a48e961``
  (main before protobuf) and ``9ad0963``, main when issue #15 was filed: the
  issue's "today's ``read_log``". That is the 3x baseline; what a user sees is a
  run's log read by that run's version, so the ratio is protobuf-here over
  JSON-there;
- the plain ``mcap`` library: one ``StreamReader`` pass with CRCs checked, each
  JSON message decoded with ``orjson`` (the JSON log), and the same pass over the
  protobuf log decoding nothing.

Each child times only its read (imports done before the clock starts); the best
CPU and wall time of each are printed with the ratio of this tree's CPU time on
its own log to theirs. Usage::

    python bench/read.py [--steps 100000] [--repeats 3] [--against REV ...]
"""

from __future__ import annotations

import argparse
import io
import pickle
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

from floor import DT, PREBUILT_STEPS, synthetic_steps, write_recorder  # bench/floor.py

__all__ = ["export_revision", "time_child", "main"]

REPO = Path(__file__).resolve().parents[1]
BASELINE = "9ad0963"  # main when issue #15 was filed
JSON_WRITER = "a48e961"  # main before the per-step topics became protobuf
DEFAULT_AGAINST = (JSON_WRITER, BASELINE)
_WRITE = """
import pickle, sys
sys.path.insert(0, sys.argv[1])
from bas_acc.log.recorder import Recorder
with open(sys.argv[2], "rb") as f:
    steps, dt, tau_d = pickle.load(f)
with Recorder(sys.argv[3], {"dt": dt, "tau_d": tau_d}) as rec:
    for s in steps:
        rec.record(s)
"""
_READ_LOG = """
import sys, time
sys.path.insert(0, sys.argv[1])
from bas_acc.log import read_log
cpu, wall = time.process_time(), time.perf_counter()
log = read_log(sys.argv[2])
cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
print(cpu, wall, sum(log.counts.values()))
"""
_MCAP = """
import sys, time
import orjson
from mcap.records import Channel, Message
from mcap.stream_reader import StreamReader
decode = sys.argv[1] == "decode"
cpu, wall = time.process_time(), time.perf_counter()
n, json_ids = 0, set()
with open(sys.argv[2], "rb") as f:
    for r in StreamReader(f, validate_crcs=True).records:
        kind = type(r)
        if kind is Message:
            n += 1
            if decode and r.channel_id in json_ids:
                orjson.loads(r.data)
        elif kind is Channel and r.message_encoding == "json" and decode:
            json_ids.add(r.id)
cpu, wall = time.process_time() - cpu, time.perf_counter() - wall
print(cpu, wall, n)
"""


def export_revision(rev: str, into: Path) -> Path:
    """The ``bas_acc`` package of git revision ``rev``, written under ``into``; its root."""
    archive = subprocess.run(
        ["git", "-C", str(REPO), "archive", "--format=tar", rev, "bas_acc"],
        capture_output=True,
        check=True,
    ).stdout
    root = into / rev.replace("^", "-parent").replace("/", "_")
    with tarfile.open(fileobj=io.BytesIO(archive)) as tar:
        tar.extractall(root, filter="data")
    return root


def time_child(script: str, arg: str, path: Path) -> tuple[float, float, int]:
    """CPU and wall time [s] of the read in a fresh process, and the messages it counted."""
    done = subprocess.run(
        [sys.executable, "-c", script, arg, str(path)],
        capture_output=True,
        text=True,
        check=True,
    )
    cpu, wall, n = done.stdout.split()
    return float(cpu), float(wall), int(n)


def _write_with(rev: str, n_steps: int, tmp: Path, path: Path) -> None:
    """Write the steps of :func:`write_recorder` with revision ``rev``'s Recorder."""
    rows = [tuple(s)[1:] for s in synthetic_steps(min(n_steps, PREBUILT_STEPS), DT)]
    steps = [(i * DT, *rows[i % len(rows)]) for i in range(n_steps)]  # as write_recorder
    data = tmp / "steps.pickle"
    data.write_bytes(pickle.dumps((steps, DT, 1.8)))
    root = export_revision(rev, tmp / "writer")
    subprocess.run([sys.executable, "-c", _WRITE, str(root), str(data), str(path)], check=True)


def main() -> None:
    """Print the best CPU and wall time of each reader and their ratios to this tree's."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--against", action="append", help="git revision (repeatable)")
    parser.add_argument("--json-writer", default=JSON_WRITER, help="revision writing the JSON log")
    args = parser.parse_args()
    against = args.against or list(DEFAULT_AGAINST)
    with tempfile.TemporaryDirectory() as tmp:
        ours, json_log = Path(tmp) / "protobuf.mcap", Path(tmp) / "json.mcap"
        write_recorder(ours, args.steps)
        _write_with(args.json_writer, args.steps, Path(tmp), json_log)
        sizes = {"protobuf": ours.stat().st_size, "json": json_log.stat().st_size}
        here = str(REPO)
        readers: dict[str, tuple[str, str, Path]] = {
            "read_log, this tree (protobuf log)": (_READ_LOG, here, ours),
            "read_log, this tree (JSON log)": (_READ_LOG, here, json_log),
        }
        for rev in against:
            label = f"read_log, {rev}" + (" (#15's baseline)" if rev == BASELINE else "")
            readers[label] = (_READ_LOG, str(export_revision(rev, Path(tmp))), json_log)
        readers["mcap StreamReader + orjson (JSON log)"] = (_MCAP, "decode", json_log)
        readers["mcap StreamReader, no decoding (protobuf)"] = (_MCAP, "count", ours)
        names = list(readers)
        cpu: dict[str, list[float]] = {name: [] for name in names}
        wall: dict[str, list[float]] = {name: [] for name in names}
        counts = set()
        for r in range(args.repeats):
            for name in names[r % len(names) :] + names[: r % len(names)]:
                c, w, n = time_child(*readers[name])
                counts.add(n)
                cpu[name].append(c)
                wall[name].append(w)
    if len(counts) != 1:
        raise SystemExit(f"the readers counted different numbers of messages: {sorted(counts)}")
    (n,) = counts
    print(
        f"{n} messages ({args.steps} steps; protobuf log {sizes['protobuf']} bytes, JSON log "
        f"{sizes['json']}), best of {args.repeats}, interleaved:"
    )
    ours = min(cpu[names[0]])
    for name in names:
        best = min(cpu[name])
        print(
            f"  {name:<34} CPU {best:6.2f} s  wall {min(wall[name]):6.2f} s  "
            f"{n / best:9.0f} msg/s  this tree {best / ours:5.2f}x faster"
        )


if __name__ == "__main__":
    main()
