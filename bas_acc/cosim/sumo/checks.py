"""The pre-run checks of a SUMO configuration, and SUMO's messages read back.

Everything here runs before (or beside) the libsumo simulation and never imports libsumo:
the installed SUMO's executables (:func:`sumo_binary`), the one-off load of a config in a
``sumo`` subprocess (:func:`_precheck`: SUMO 1.28 segfaults on some bad inputs, which
in-process would kill the run and its log), a config's ``end`` (:func:`sumocfg_end`), its
input files and their XML (:func:`check_inputs`), the vehicles and vTypes of its routes
(:func:`_routes`), a controlled vehicle's depart against the run (:func:`check_depart`),
and SUMO's ``--error-log`` lines as events (:func:`parse_messages`).
"""

from __future__ import annotations

import functools
import math
import os
import re
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import NamedTuple

from bas_acc.cosim.scenarios import read_routes, sumocfg_begin, sumocfg_inputs
from bas_acc.cosim.world import WorldEvent
from bas_acc.errors import ConfigError
from bas_acc.interrupt import PENDING, Interrupted

__all__ = [
    "sumo_binary",
    "sumocfg_end",
    "check_inputs",
    "check_depart",
    "parse_messages",
]

_MSG_RE = re.compile(r"^(Warning|Error): (.*)$")
_TIME_RE = re.compile(r"time=(-?[0-9]+(?:\.[0-9]+)?)")


def sumo_binary(name: str = "sumo") -> Path:
    """Path of an executable (``sumo``, ``netconvert``, ``netgenerate``) of the installed SUMO."""
    import sumo

    return Path(sumo.SUMO_HOME) / "bin" / name


_PRECHECKED: set[tuple[str, tuple[float, ...]]] = set()
_PRECHECK_POLL_S = 0.05  # [s] how often the precheck looks for a signal
_PRECHECK_TIMEOUT_S = 120.0  # [s]


def _precheck(sumocfg: Path) -> None:
    """Load ``sumocfg`` in a ``sumo`` subprocess; :class:`ConfigError` if SUMO fails or crashes."""
    files = (sumocfg, *sumocfg_inputs(sumocfg))
    key = (str(sumocfg), tuple(f.stat().st_mtime for f in files))
    if key in _PRECHECKED:
        return
    binary = sumo_binary("sumo")
    env = {**os.environ, "SUMO_HOME": str(binary.parent.parent)}
    cmd = [str(binary), "-c", str(sumocfg), "--end", str(sumocfg_begin(sumocfg))]
    cmd += ["--no-step-log", "true", "--duration-log.disable", "true", "--no-warnings", "true"]
    try:
        proc = subprocess.Popen(
            cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
        )
    except OSError as exc:
        raise ConfigError(f"cannot check {sumocfg.name} with {binary}: {exc}") from None
    waited = 0.0
    try:
        while True:  # in steps, so that SIGINT/SIGTERM (signals_deferred) stop it at once
            try:
                stdout, stderr = proc.communicate(timeout=_PRECHECK_POLL_S)
                break
            except subprocess.TimeoutExpired:
                waited += _PRECHECK_POLL_S
                if PENDING:
                    why = f"while SUMO checked {sumocfg.name}"
                    raise Interrupted(PENDING[0], why) from None
                if waited >= _PRECHECK_TIMEOUT_S:
                    raise ConfigError(
                        f"cannot check {sumocfg.name} with {binary}: it took more than "
                        f"{_PRECHECK_TIMEOUT_S:.0f} s"
                    ) from None
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    if proc.returncode != 0:
        text = stderr + stdout
        why = ""
        if "Error: " in text:
            why = " ".join(text[text.find("Error: ") + 7 :].split())
        elif proc.returncode < 0:
            why = f"SUMO crashed (signal {-proc.returncode}) loading it"
        raise ConfigError(f"SUMO cannot load {sumocfg.name}: {why or proc.returncode}")
    _PRECHECKED.add(key)


def sumocfg_end(sumocfg: Path) -> float | None:
    """The ``end`` time [s] of a ``.sumocfg``, or None if it sets none (or a negative one)."""
    try:
        root = ET.parse(sumocfg).getroot()
    except (OSError, ET.ParseError):
        return None
    node = next(root.iter("end"), None)
    try:
        end = float(node.get("value", "-1")) if node is not None else -1.0
    except ValueError:
        return None
    return end if end >= 0 and math.isfinite(end) else None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


class _Routes(NamedTuple):
    """A config's vehicles in file order with their vType, and its vTypes."""

    vtype_of: dict[str, str]
    vtypes: frozenset[str]


@functools.lru_cache(maxsize=64)
def _routes(sumocfg: str) -> _Routes:
    """The vehicles (``vehicle``, ``trip``) of a ``.sumocfg``'s route files and their vTypes."""
    routes = read_routes(sumocfg_inputs(Path(sumocfg), kinds=("route-files", "additional-files")))
    return _Routes(routes.vtype_of, frozenset(routes.vtypes))


def check_inputs(sumocfg: Path) -> None:
    """Refuse a config naming a missing input file, or one whose XML does not parse."""
    for needed in sumocfg_inputs(sumocfg):
        if not needed.is_file():
            raise ConfigError(f"{sumocfg.name} names a missing file: {needed}")
        try:
            for _ in ET.iterparse(needed):
                pass
        except ET.ParseError as exc:
            raise ConfigError(f"malformed XML in {needed}: {exc}") from None


def check_depart(
    name: str,
    begin: float,
    end: float | None,
    ego: str,
    depart: float,
    max_depart_wait: float | None,
) -> None:
    """Refuse an ego that departs after the config's end, or later than the run allows.

    ``name`` is the config's file name, ``begin``/``end`` its times [s] (``end`` None: none).
    """
    if end is not None and end > begin and depart >= end:
        raise ConfigError(
            f"ego {ego!r} departs at t={depart:g} s, not before the end of {name} "
            f"(end={end:g} s): it would never drive; give it a depart in "
            f"[{begin:g}, {end:g}) s"
        )
    if max_depart_wait is not None and depart - begin > max_depart_wait:
        raise ConfigError(
            f"ego {ego!r} departs at t={depart:g} s, {depart - begin:g} s after the "
            f"begin of {name} (begin={begin:g} s): more than the {max_depart_wait:g} s "
            "allowed to step before it (the run's duration); give it an earlier depart "
            "or a later begin"
        )


def parse_messages(text: str, now: float) -> list[WorldEvent]:
    """SUMO's warnings and errors in ``text`` (its ``--error-log``), as one-line events.

    SUMO buffers its ``--error-log``; messages may arrive late, so each event carries the
    ``time=`` SUMO wrote into it when there is one, else ``now``. Collisions are left out:
    they are reported as ``collision`` events from ``simulation.getCollisions``.
    """
    out: list[WorldEvent] = []
    for line in text.splitlines():
        m = _MSG_RE.match(line.strip())
        if m is None:
            continue
        kind, msg = m.group(1).lower(), m.group(2)
        if "; collision with " in msg:
            continue  # reported as a collision event from simulation.getCollisions
        tm = _TIME_RE.search(msg)
        t = float(tm.group(1)) if tm else now
        out.append(WorldEvent(t, kind, {"message": msg, "source": "sumo"}))
    return out
