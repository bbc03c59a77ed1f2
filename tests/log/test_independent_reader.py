"""Logs written by bas_acc are valid MCAP for an independent implementation of the format.

The official TypeScript reader (@mcap/core, the one Foxglove uses; pinned in
``tests/log/mcap_ts/package.json``) reads each file twice, with
``McapIndexedReader`` (footer, summary CRC, chunk and message indexes) and with
``McapStreamReader`` (record by record), through ``tests/log/mcap_ts/count.mjs``.
Its per-topic message counts must equal ``read_log``'s and those of the ``mcap``
Python library's own reader. ``npm ci`` is run once per session if the pinned
packages are not installed yet.
"""

from __future__ import annotations

import fcntl
import json
import shutil
import subprocess
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from killed_writer import kill, start_child
from mcap.reader import make_reader

from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.log import SCENE_TOPIC, TOPICS, Recorder, read_log, repair_log

REPO = Path(__file__).resolve().parents[2]
MCAP_TS = Path(__file__).resolve().parent / "mcap_ts"
COUNT_MJS = MCAP_TS / "count.mjs"
NODE_TIMEOUT = 60  # [s] one count.mjs call takes well under a second
CONTRACT_TOPICS = {*TOPICS, SCENE_TOPIC}
UNDISTURBED = frozenset({"/disturbance"})  # what a run without disturbances leaves out
CODECS = {"zstd": "zstd", "lz4": "lz4", "none": ""}  # Recorder name -> MCAP chunk compression


def _installed(package_json: dict[str, Any]) -> bool:
    """True if node_modules holds exactly the versions package.json pins."""
    for name, version in package_json["dependencies"].items():
        manifest = MCAP_TS / "node_modules" / name / "package.json"
        if not manifest.is_file() or json.loads(manifest.read_text())["version"] != version:
            return False
    return True


@pytest.fixture(scope="session")
def ts_reader() -> Path:
    """count.mjs, with its pinned npm packages installed (``npm ci`` once if they are not)."""
    for tool in ("node", "npm"):
        assert shutil.which(tool), f"{tool} is not on PATH (every bas_acc machine has Node.js)"
    package_json = json.loads((MCAP_TS / "package.json").read_text())
    with (MCAP_TS / "package.json").open("rb") as lock:  # one installer at a time in this tree
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not _installed(package_json):
            done = subprocess.run(
                ["npm", "ci", "--no-audit", "--no-fund", "--ignore-scripts"],
                cwd=MCAP_TS,
                capture_output=True,
                text=True,
                timeout=600,
            )
            if done.returncode != 0 or not _installed(package_json):
                pytest.fail(
                    f"npm ci in {MCAP_TS} failed (exit {done.returncode}):\n"
                    f"{done.stdout[-2000:]}\n{done.stderr[-2000:]}"
                )
    return COUNT_MJS


def ts_run(script: Path, path: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        ["node", str(script), str(path)], capture_output=True, text=True, timeout=NODE_TIMEOUT
    )


def ts_read(script: Path, path: Path) -> dict[str, Any]:
    """What both TypeScript readers saw in ``path``; fails the test on any read error."""
    done = ts_run(script, path)
    assert done.returncode == 0, f"TypeScript MCAP reader refused {path.name}:\n{done.stderr}"
    assert done.stderr == "", done.stderr
    return json.loads(done.stdout)


def mcap_py_read(path: Path) -> tuple[dict[str, int], dict[str, str], list[str], list[str]]:
    """Per-topic counts, schema names, metadata and attachment names by the mcap library."""
    with path.open("rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert summary is not None, f"{path.name} has no summary section"
        counts = Counter({c.topic: 0 for c in summary.channels.values()})
        counts.update(channel.topic for _, channel, _ in reader.iter_messages())
        schemas = {
            c.topic: summary.schemas[c.schema_id].name if c.schema_id else c.message_encoding
            for c in summary.channels.values()
        }
        metadata = [m.name for m in reader.iter_metadata()]
        attachments = [a.name for a in reader.iter_attachments()]
    return dict(counts), schemas, metadata, attachments


def same_counts(ts: dict[str, int], ours: dict[str, int]) -> None:
    """``read_log`` also lists contract topics without a channel (count 0): compare on the union."""
    assert set(ts) <= set(ours), sorted(set(ts) - set(ours))
    assert {t: ts.get(t, 0) for t in ours} == ours


def check_agree(
    script: Path, path: Path, compression: str, omitted: frozenset[str] = frozenset()
) -> dict[str, Any]:
    """Both TS readers, the mcap library and read_log agree on everything they each report.

    ``omitted``: contract topics the run leaves out (``/disturbance`` of a run without
    disturbances): no channel, and a count of 0 in ``read_log``."""
    seen = ts_read(script, path)
    log = read_log(path)
    assert not log.truncated and log.warnings == []
    py_counts, py_schemas, py_metadata, py_attachments = mcap_py_read(path)

    assert seen["indexed"] == seen["stream"] == seen["statistics"] == py_counts
    assert seen["total_messages"] == sum(py_counts.values())
    same_counts(seen["indexed"], log.counts)
    # every channel, empty ones included
    assert set(seen["indexed"]) == CONTRACT_TOPICS - omitted
    assert all(log.counts[t] == 0 for t in omitted)
    assert seen["indexed"]["/ego/state"] > 0 and seen["indexed"]["/scene"] > 0

    assert seen["metadata"] == seen["stream_records"]["metadata"] == py_metadata == ["run"]
    assert list(log.metadata) == ["run"]
    assert seen["attachments"] == seen["stream_records"]["attachments"] == py_attachments
    assert seen["attachments"] == list(log.attachments)

    assert seen["schemas"] == seen["stream_records"]["schemas"] == py_schemas
    assert seen["schemas"] == {
        **{name: topic.schema_name for name, topic in TOPICS.items() if name not in omitted},
        SCENE_TOPIC: "foxglove.SceneUpdate",
    }
    assert seen["compression"] == [CODECS[compression]]
    assert seen["chunks"] > 1
    return seen


# -- logs built by the real pipeline ---------------------------------------------------------


@pytest.fixture(scope="module")
def analytic_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("analytic") / "a.mcap"
    run(resolve_run_config(world="analytic", duration=20.0), out=path)
    return path


@pytest.fixture(scope="module")
def sumo_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sumo") / "highway_merge.mcap"
    run(resolve_run_config(world="sumo", scenario="highway_merge", duration=30.0), out=path)
    return path


def recorder_log(path: Path, compression: str) -> Path:
    """3 s of steps with a lead gap, a barrier on odd steps, NaN, events and an attachment."""
    attachment = path.with_name("scenario.rou.xml")
    attachment.write_text("<routes/>")
    with Recorder(path, {"tau_d": 1.8}, [attachment], compression=compression) as rec:
        for i in range(301):
            t = i * 0.01
            lead = None if 100 <= i < 180 else ("a" if i < 100 else "b")
            rec.record_step(
                t,
                ego_x=18.0 * t, ego_v=18.0, ego_a=0.0, ego_F=200.0,
                lead_id=lead, lead_x=60.0 + 10 * t, lead_v=10.0, lead_a=0.0,
                D=None if lead is None else 60.0 - 8 * t,
                time_headway=1.5, h=10.0, z=0.1 if i % 2 else None, beta=0.2,
                u=0.0, F_cmd=200.0, a_cmd=0.0, saturated=bool(i % 3),
                d_actuator=0.0, d_sensor_D=float("nan") if i % 7 == 0 else 0.0, d_sensor_v=0.0,
            )  # fmt: skip
            if i in (100, 180):
                rec.event(t, "lead_changed", {"to": lead})
            if i % 10 == 0:
                rec.traffic(t, ["ego", lead][: 1 + bool(lead)], [18.0, 10.0][: 1 + bool(lead)])
        rec.event(3.0, "end")
    return path


def test_analytic_run(ts_reader, analytic_log):
    seen = check_agree(ts_reader, analytic_log, "zstd", UNDISTURBED)
    assert seen["indexed"]["/ego/state"] == 2001  # 20 s at dt = 0.01, both ends
    assert seen["attachments"] == []


def test_sumo_run_with_lead_changes_and_gaps(ts_reader, sumo_log):
    seen = check_agree(ts_reader, sumo_log, "zstd", UNDISTURBED)
    counts = seen["indexed"]
    assert counts["/ego/state"] == 3001
    assert 0 < counts["/lead/state"] < counts["/ego/state"]  # steps without a lead
    lead_ids = read_log(sumo_log).topic("/lead/state")["id"]
    assert len(np.unique(lead_ids)) > 1  # the lead changed
    assert "highway_merge.sumocfg" in seen["attachments"]


@pytest.mark.parametrize("compression", sorted(CODECS))
def test_recorder_compressions(ts_reader, tmp_path, compression):
    path = recorder_log(tmp_path / f"{compression}.mcap", compression)
    seen = check_agree(ts_reader, path, compression)
    assert seen["indexed"]["/ego/state"] == 301
    assert seen["indexed"]["/lead/state"] == seen["indexed"]["/acc/gap"] == 301 - 80
    assert seen["indexed"]["/events"] == 3
    assert seen["attachments"] == ["scenario.rou.xml"]


# -- killed writers: no summary until repair_log -------------------------------------------------


def check_repair(script: Path, broken: Path) -> None:
    """The TS indexed reader refuses ``broken``; its repair reads back as read_log read it."""
    refused = ts_run(script, broken)
    assert refused.returncode != 0 and refused.stdout == ""
    assert "McapIndexedReader" in refused.stderr, refused.stderr
    killed = read_log(broken)
    assert killed.truncated and killed.counts["/ego/state"] > 0

    fixed = repair_log(broken, broken.with_name("repaired.mcap"))
    seen = ts_read(script, fixed)
    assert seen["indexed"] == seen["stream"] == seen["statistics"]
    same_counts(seen["indexed"], killed.counts)
    assert seen["metadata"] == ["run"]
    assert seen["attachments"] == list(killed.attachments)
    py_counts, _, _, _ = mcap_py_read(fixed)
    assert py_counts == seen["indexed"]
    assert read_log(fixed).counts == killed.counts


def test_truncated_copy_is_refused_then_repaired(ts_reader, sumo_log, tmp_path):
    with sumo_log.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    middle = chunks[len(chunks) // 2]
    cut = middle.chunk_start_offset + middle.chunk_length // 2  # inside a chunk, mid data section
    broken = tmp_path / "cut.mcap"
    broken.write_bytes(sumo_log.read_bytes()[:cut])
    check_repair(ts_reader, broken)
    assert read_log(broken).counts["/ego/state"] < 3001


def test_sigkilled_writer_is_refused_then_repaired(ts_reader, tmp_path):
    proc, broken = start_child(tmp_path, pause_at=337)  # t = 3.37 s: the chunk from 3 s is open
    try:
        assert proc.stdout.readline() == "3.37\n"
    finally:
        kill(proc)
    check_repair(ts_reader, broken)
    assert read_log(broken).counts["/ego/state"] == 301  # up to the chunk closed at t = 3 s
