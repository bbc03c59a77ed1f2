"""Real logs from real runs, and a raw MCAP reader for independent numbers.

``cli``, the CLI runner, is tests/conftest.py's, shared by every directory.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest
import raw_mcap

from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.log import Recorder

TAU = 1.8  # [s] the paper's time headway, the default of every run here


@pytest.fixture(scope="session")
def logs_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("logs")


@pytest.fixture(scope="session")
def pid_log(logs_dir: Path) -> Path:
    """The paper scenario under plain PID (no barrier): it violates the headway."""
    path = logs_dir / "pid.mcap"
    run(resolve_run_config(controller="pid", duration=60.0), out=path)
    return path


@pytest.fixture(scope="session")
def pidb_log(logs_dir: Path) -> Path:
    """The paper scenario under PIDB with the paper's gains K2: safe throughout."""
    path = logs_dir / "pidb-k2.mcap"
    run(resolve_run_config(controller="pidb", gains="K2", duration=60.0), out=path)
    return path


def raw_messages(path: Path, topic: str) -> list[tuple[int, dict[str, Any]]]:
    """``(log_time_ns, message)`` of ``topic``, read with mcap's reader and the official
    decoders (``tests/raw_mcap.py``)."""
    return [(ns, m) for _, ns, m in raw_mcap.raw_messages(path, [topic])]


@pytest.fixture(scope="session")
def raw() -> Callable[[Path, str], list[tuple[int, dict[str, Any]]]]:
    return raw_messages


def write_steps(
    path: Path,
    steps: Sequence[dict[str, float | None]],
    events: Sequence[tuple[float, str, dict[str, Any]]] = (),
    dt: float = 0.1,
    *,
    end: dict[str, Any] | None = None,
    config: dict[str, Any] | None = None,
) -> Path:
    """A log written with the Recorder from ``steps`` (``t``, ``D``, ``v``; ``D=None``: no lead).

    Like a run, it ends with an ``end`` event at the last step, ``{"reason": "duration"}``
    unless ``end`` says otherwise (``{}``: no end event), and its configuration has
    ``tau_d``, ``dt`` and ``duration`` (the last step's t), updated from ``config``.
    """
    last = float(steps[-1]["t"])  # type: ignore[arg-type]
    run_config = {"tau_d": TAU, "dt": dt, "duration": last, **(config or {})}
    rec = Recorder(path, run_config).start()
    end = {"reason": "duration"} if end is None else end
    events = [*events, (last, "end", end)] if end else list(events)
    pending = sorted(events, key=lambda e: e[0])
    for s in steps:
        t, D, v = float(s["t"]), s["D"], float(s["v"])  # type: ignore[arg-type]
        while pending and pending[0][0] <= t + 1e-9:
            rec.event(*pending.pop(0))
        rec.record_step(
            t,
            ego_x=v * t,
            ego_v=v,
            ego_a=0.0,
            ego_F=0.0,
            lead_id="lead" if D is not None else None,
            lead_x=v * t + D if D is not None else None,
            lead_v=v if D is not None else None,
            lead_a=0.0 if D is not None else None,
            D=D,
            time_headway=D / v if D is not None else None,
            h=D - TAU * v if D is not None else None,
            z=None,
            beta=None,
            u=0.0,
            F_cmd=0.0,
            a_cmd=0.0,
            saturated=False,
            d_actuator=0.0,
            d_sensor_D=0.0,
            d_sensor_v=0.0,
        )
    for e in pending:
        rec.event(*e)
    rec.finish()
    return path


@pytest.fixture(scope="session")
def steps_log() -> Callable[..., Path]:
    return write_steps


def _analytic(path: Path, **options: Any) -> Path:
    run(resolve_run_config(world="analytic", **options), out=path)
    return path


@pytest.fixture(scope="session")
def pid20(logs_dir: Path) -> Path:
    """The paper's plant under plain PID for 20 s: h <= 0 from 10.74 s, hits the lead at 14.05 s."""
    return _analytic(logs_dir / "pid20.mcap", controller="pid", duration=20.0)


# closing in at 20 m/s from D = 60 m (h = 6 m), 20 steps a second: small, fast logs
SHORT = {"initial": (10.0, 30.0, 60.0), "dt": 0.05}


@pytest.fixture(scope="session")
def pid_short(logs_dir: Path) -> Path:
    """Plain PID from the short start: h <= 0 within half a second, a collision at 3.35 s."""
    return _analytic(logs_dir / "pid-short.mcap", controller="pid", duration=5.0, **SHORT)


@pytest.fixture(scope="session")
def pidb_short(logs_dir: Path) -> Path:
    """PIDB from the short start: safe for its whole 3 s."""
    return _analytic(logs_dir / "pidb-short.mcap", controller="pidb", duration=3.0, **SHORT)
