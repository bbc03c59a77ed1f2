"""Headway checks on a log: where ``h = D − τ·v_f ≤ 0``, for how long, how deep.

The check is recomputed from the logged gap ``D`` (``/acc/gap``) and follower
speed ``v`` (``/ego/state``) with the τ it is asked about, never read from the
logged ``h``, so a log can be judged against a stricter headway than it was
run with. A violation is a run of consecutive control steps with ``h ≤ 0``
(optionally also ``D < min_gap``); it ends at the first safe step, at a hole in
the gap messages (no lead), or at the end of the log (then it is *open*).

The log's own events are evidence too, whatever the per-step values say: a
``collision`` event, an ``end`` event whose reason is ``collision``, and every
``violation`` event (written by the run at every step, with its τ_d, so also in a
decimated log) fail it. A violation event that no violation found in the data
covers is counted on its own (``evidence="event"``), unless the log is judged
with a looser τ than the run's (then its data judge it, and a decimated log,
whose data cannot, is unjudged).

The verdict is ``fail`` for any counted violation, failing event or departure,
even in a partial log; else ``unjudged`` when the log cannot be judged or its
evidence disagrees (:func:`bas_acc.analysis.judgeable.unjudgeable_reasons` and
:func:`~bas_acc.analysis.judgeable.evidence_reasons`); else ``pass``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bas_acc.analysis.judgeable import (
    DEFAULT_TAU_D,
    EXIT_CODES,
    VERDICTS,
    check_tau,
    config_number,
    decimation_note,
    evidence_reasons,
    logged_every,
    logged_period,
    logged_violations,
    run_tau,
    unjudgeable_reasons,
    verdict_of,
)
from bas_acc.analysis.platoon_log import PlatoonCheck, check_platoon, string_summary
from bas_acc.analysis.standards import Departure, Iso15622Limits, judge_standards
from bas_acc.analysis.vehicles import log_vehicles
from bas_acc.errors import BasAccError, ConfigError

__all__ = [
    "DEFAULT_TAU_D",
    "VERDICTS",
    "verdict_of",
    "EXIT_CODES",
    "BadLog",
    "verdict_object",
    "check_file",
    "check_options",
    "Violation",
    "EventFailure",
    "HeadwayCheck",
    "check_headway",
    "failing_events",
    "violation_runs",
    "sample_period",
]

_EPS = 1e-6  # [s] tolerance when comparing event and sample times


@dataclass(frozen=True)
class Violation:
    """One violation: when it starts and ends [s], its depth and whether it is excused."""

    start_s: float
    end_s: float
    min_h_m: float  # deepest h in the interval [m]
    t_min_s: float  # time of the deepest h [s]
    D_m: float  # gap at the deepest h [m]
    v_mps: float  # follower speed at the deepest h [m/s]
    open: bool = False  # still violated when the log (or the lead) ends
    cause: str = "headway"  # "headway", "min_gap" or "headway+min_gap"
    excused: bool = False  # started at a lead change and ended within the grace time
    evidence: str = "data"  # "data": found in the logged steps; "event": only in its events

    @property
    def duration_s(self) -> float:
        """``end_s − start_s`` [s]."""
        return self.end_s - self.start_s

    def as_dict(self) -> dict[str, Any]:
        """A JSON-able dict of every field plus ``duration_s``."""
        return {
            "start_s": self.start_s,
            "end_s": self.end_s,
            "duration_s": round(self.duration_s, 9),
            "min_h_m": _fin(self.min_h_m),
            "t_min_s": self.t_min_s,
            "D_m": _fin(self.D_m),
            "v_mps": _fin(self.v_mps),
            "open": self.open,
            "cause": self.cause,
            "excused": self.excused,
            "evidence": self.evidence,
        }

    def event_text(self) -> str:
        """``violation event at t=… s (h=… m, … s)`` of a violation only its events show."""
        h = "" if math.isnan(self.min_h_m) else f"h={self.min_h_m:.3f} m, "
        span = "open" if self.open else f"{self.duration_s:.2f} s"
        return f"violation event at t={self.start_s:.3f} s ({h}{span}; not in the logged steps)"


@dataclass(frozen=True)
class EventFailure:
    """An event that fails a log by itself: a ``collision``, or an ``end`` by collision."""

    kind: str  # "collision" or "end"
    t_s: float
    detail: str = ""  # who hit whom, as the event says

    def text(self) -> str:
        """``collision at t=… s (human hit ego)`` or ``end event at t=… s (reason collision)``."""
        what = "collision" if self.kind == "collision" else "end event"
        return f"{what} at t={self.t_s:.3f} s" + (f" ({self.detail})" if self.detail else "")

    def as_dict(self) -> dict[str, Any]:
        """A JSON-able dict of the event."""
        return {"kind": self.kind, "t_s": self.t_s, "detail": self.detail}


@dataclass(frozen=True)
class HeadwayCheck:
    """The verdict on one log: every violation found, which of them count, the failing events."""

    name: str  # file name of the log
    path: str
    tau_d: float  # [s] the τ the log was judged with
    min_gap: float | None  # [m]
    grace_s: float  # [s]
    min_h_m: float | None  # smallest finite h over the log [m] (None: no gap sample)
    violations: tuple[Violation, ...] = field(default_factory=tuple)
    unjudged: tuple[str, ...] = ()  # why the log cannot be certified (empty: it can)
    # where the log left the standards asked for (check --iso15622, --min-ttc), first first
    departures: tuple[Departure, ...] = ()
    events: tuple[EventFailure, ...] = ()  # the collision events (and end) that fail it

    @property
    def counted(self) -> tuple[Violation, ...]:
        """The violations that are not excused by the grace rule."""
        return tuple(v for v in self.violations if not v.excused)

    @property
    def excused(self) -> tuple[Violation, ...]:
        """The violations excused by the grace rule."""
        return tuple(v for v in self.violations if v.excused)

    @property
    def verdict(self) -> str:
        """``fail`` with a counted violation, failing event or departure, else unjudged/pass."""
        return verdict_of(bool(self.counted or self.departures or self.events), self.unjudged)

    @property
    def passed(self) -> bool:
        """Whether the log is certified: judgeable, and no counted violation."""
        return self.verdict == "pass"

    def line(self) -> str:
        """One line: ``PASS path min_h=…m``, ``FAIL path min_h=…m first=…s …`` or ``UNJUDGED …``.

        ``UNJUDGED path: reason; reason`` names why the log cannot be certified; a
        ``FAIL`` line names each failing event (``; collision at t=… s (human hit ego)``,
        ``; violation event at t=… s (…)`` for one the logged steps do not show), and
        one of a log that is also unjudgeable ends with ``; also UNJUDGED: …``.
        """
        if self.verdict == "unjudged":
            return f"UNJUDGED {self.path}: " + "; ".join(self.unjudged)
        words = ["PASS" if self.passed else "FAIL", self.path, f"min_h={_num(self.min_h_m)}m"]
        counted = self.counted
        if counted:
            first = counted[0]
            words += [f"first={first.start_s:.2f}s", f"duration={first.duration_s:.2f}s"]
            if len(counted) > 1:
                total = sum(v.duration_s for v in counted)
                words += [f"violations={len(counted)}", f"total={total:.2f}s"]
        if self.excused:
            words.append(f"excused={len(self.excused)}")
        line = " ".join(words)
        for text in self._evidence():
            line += "; " + text
        for d in self.departures:
            line += "; " + d.text()
        if self.unjudged:
            line += "; also UNJUDGED: " + "; ".join(self.unjudged)
        return line

    def _evidence(self) -> list[str]:
        """The failing events, and the counted violations only events show, in time order."""
        found = [(e.t_s, e.text()) for e in self.events]
        found += [(v.start_s, v.event_text()) for v in self.counted if v.evidence == "event"]
        return [text for _, text in sorted(found)]

    def message(self) -> str:
        """A sentence on the first counted violation, or on why the log cannot be certified.

        Empty when the log passes.
        """
        counted = self.counted
        if not counted and self.events:
            text = "; ".join(e.text() for e in self.events) + f" in {self.name}"
            for d in self.departures:
                text += "; " + d.text()
            if self.unjudged:
                text += "; also unjudged: " + "; ".join(self.unjudged)
            return text
        if not counted and self.departures:
            text = "; ".join(d.text() for d in self.departures) + f" in {self.name}"
            if self.unjudged:
                text += "; also unjudged: " + "; ".join(self.unjudged)
            return text
        if not counted:
            if self.unjudged:
                return f"cannot certify {self.name}: " + "; ".join(self.unjudged)
            return ""
        v = counted[0]
        what = "headway violated" if "headway" in v.cause else f"gap below {self.min_gap:g} m"
        span = f"for {v.duration_s:.2f} s" + (" (still violated at the end)" if v.open else "")
        if v.evidence == "event":
            text = f"headway violated: {v.event_text()} in {self.name}"
        else:
            text = (
                f"{what} at t={v.start_s:.2f} s {span}, min h={v.min_h_m:.2f} m "
                f"(D={v.D_m:.2f} m, v={v.v_mps:.2f} m/s at t={v.t_min_s:.2f} s, "
                f"tau={self.tau_d:g} s) in {self.name}"
            )
        if len(counted) > 1:
            total = sum(x.duration_s for x in counted)
            text += f"; {len(counted)} violations, {total:.2f} s in all"
        for e in self.events:
            text += "; " + e.text()
        for d in self.departures:
            text += "; " + d.text()
        if self.unjudged:
            text += "; also unjudged: " + "; ".join(self.unjudged)
        return text

    def as_dict(self) -> dict[str, Any]:
        """A JSON-able dict of the verdict."""
        return {
            "path": self.path,
            "verdict": self.verdict,
            "passed": self.passed,
            "unjudgeable_reasons": list(self.unjudged),
            "tau_d_s": self.tau_d,
            "min_gap_m": self.min_gap,
            "grace_s": self.grace_s,
            "min_h_m": self.min_h_m,
            "violations": [v.as_dict() for v in self.violations],
            "departures": [d.as_dict() for d in self.departures],
            "events": [e.as_dict() for e in self.events],
        }


def _fin(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _num(x: float | None) -> str:
    if x is None:
        return "nan"
    return f"{x:.3f}" if abs(x) < 1e9 else f"{x:.6g}"


def sample_period(t: NDArray[np.float64]) -> float:
    """The control period [s] of a time axis: the median step (0 for fewer than 2 samples)."""
    return float(np.median(np.diff(t))) if t.size > 1 else 0.0


def violation_runs(
    t: NDArray[np.float64], bad: NDArray[np.bool_], step: float | None = None
) -> list[tuple[int, int, float, bool]]:
    """Runs of consecutive bad samples as ``(first, last, end_s, open)``.

    A run also ends at a hole in the time axis (a step more than 1.5 periods,
    e.g. no lead for a while); ``end_s`` is the time of the first safe sample,
    or the last bad sample plus one period at a hole or at the end of the log
    (then ``open`` is true at the end of the log).
    """
    if t.size == 0 or not bad.any():
        return []
    step = sample_period(t) if step is None else step
    idx = np.flatnonzero(bad)
    # split where consecutive bad indices are not adjacent or the time jumps
    jumps = (np.diff(idx) != 1) | (np.diff(t[idx]) > 1.5 * step + _EPS)
    starts = np.concatenate(([0], np.flatnonzero(jumps) + 1))
    ends = np.concatenate((np.flatnonzero(jumps), [idx.size - 1]))
    out = []
    for s, e in zip(starts, ends, strict=True):
        first, last = int(idx[s]), int(idx[e])
        nxt = last + 1
        if nxt < t.size and t[nxt] - t[last] <= 1.5 * step + _EPS:
            out.append((first, last, float(t[nxt]), False))
        else:
            out.append((first, last, float(t[last]) + step, nxt >= t.size))
    return out


def check_options(
    tau: float | None = None, min_gap: float | None = None, grace: float = 0.0
) -> None:
    """Raise :class:`ConfigError` unless τ, the minimum gap and the grace time are sensible.

    ``tau`` [s] must be finite, > 0 and at most :data:`~bas_acc.analysis.judgeable.TAU_MAX`
    (a larger one makes τ·v overflow long before it means anything); ``min_gap`` [m]
    and ``grace`` [s] finite and >= 0.
    """
    if tau is not None:
        check_tau(tau)
    for name, value in (("min_gap", min_gap), ("grace", grace)):
        if value is None:
            continue
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if not (ok and math.isfinite(value) and value >= 0):
            unit = "m" if name == "min_gap" else "s"
            raise ConfigError(f"{name} must be finite and >= 0 {unit}, got {name}={value!r}")


def check_headway(
    log: Any,
    tau_d: float | None = None,
    *,
    min_gap: float | None = None,
    grace: float = 0.0,
    iso15622: Iso15622Limits | None = None,
    min_ttc: float | None = None,
    string_stable: bool = False,
    run_events: list[dict[str, Any]] | None = None,
) -> HeadwayCheck:
    """Judge ``log`` (a :class:`bas_acc.log.Log`): every step with ``h ≤ 0`` is a violation.

    So is every ``violation`` event the steps do not show, and a ``collision`` event
    (or an ``end`` by collision) fails it whatever the steps say (module docstring).

    ``tau_d`` [s] defaults to the run's configured τ_d, else 1.8 s. With
    ``min_gap`` [m] a gap ``D < min_gap`` is a violation too. ``grace`` [s]
    excuses a violation that starts at a ``lead_changed`` event (or within
    one step after it) and ends within ``grace`` seconds: a cut-in into the
    unsafe set that the controller did not cause. An open violation (still
    violated when the log ends) is never excused. The result's ``unjudged``
    lists why the log cannot be certified (see :mod:`bas_acc.analysis.judgeable`).
    With ``iso15622`` (the envelope's limits) or ``min_ttc`` [s] the log must also
    stay inside the ISO 15622 envelope or keep TTC ≥ ``min_ttc``
    (:func:`bas_acc.analysis.standards.judge_standards`); a departure fails it.
    With ``string_stable`` a string that amplifies the lead's speed disturbance fails
    it too (:mod:`bas_acc.analysis.platoon_log`; a single follower is a string of one).
    A platoon log (``/f1/...``) is judged follower by follower: a
    :class:`~bas_acc.analysis.platoon_log.PlatoonCheck`; each follower's part is
    given ``run_events``, the whole run's events (another vehicle's collision
    explains the run's end by collision, which then fails that vehicle, not this one).
    Raises :class:`ConfigError` for bad options and :class:`bas_acc.errors.LogError`
    when the log has no ``/acc/gap`` or no ``/ego/state`` messages or a bad τ_d.
    """
    check_options(tau_d, min_gap, grace)
    vehicles = log_vehicles(log)
    if vehicles.many:  # every vehicle judged by the one rule, the verdict names the vehicle
        return check_platoon(
            log, vehicles, check_headway, tau_d=tau_d, min_gap=min_gap, grace=grace,
            string_stable=string_stable, iso15622=iso15622, min_ttc=min_ttc,
            run_events=log.events,
        )  # type: ignore[return-value]  # fmt: skip
    if string_stable:
        return _with_string(check_headway(log, tau_d, min_gap=min_gap, grace=grace,
                                          iso15622=iso15622, min_ttc=min_ttc,
                                          run_events=run_events), log)  # fmt: skip
    if tau_d is None:
        tau_d = tau_run = run_tau(log, DEFAULT_TAU_D)
    else:
        tau_d = float(tau_d)
        try:  # the τ the run wrote its violation events with
            tau_run = run_tau(log, DEFAULT_TAU_D)
        except BasAccError:  # a bad one in the log: --tau stands for it
            tau_run = tau_d
    config = log.run_config if isinstance(log.run_config, dict) else {}
    gap = log.topic("/acc/gap")
    ego = log.topic("/ego/state")
    t = np.asarray(gap["t"], dtype=float)
    D = np.asarray(gap["D"], dtype=float)
    ego_t = np.asarray(ego["t"], dtype=float)
    v, measured = _at(t, ego_t, np.asarray(ego["v"], dtype=float))
    with np.errstate(over="ignore", invalid="ignore"):
        h = D - tau_d * v
        h_run = h if tau_run == tau_d else D - tau_run * v
    finite = np.isfinite(h)
    bad_h = finite & (h <= 0.0)
    bad_d = np.isfinite(D) & (D < min_gap) if min_gap is not None else np.zeros_like(bad_h)
    dt = config_number(config, "dt")
    every = logged_every(config)
    step = logged_period(dt, every, ego_t) if dt is not None and dt > 0 else sample_period(t)
    changes = np.array(
        [float(e["t"]) for e in log.events if e.get("kind") == "lead_changed"], dtype=float
    )

    def at_change(start_s: float) -> bool:
        return bool(
            changes.size
            and np.any((changes - _EPS <= start_s) & (start_s <= changes + step + _EPS))
        )

    found = []
    for first, last, end_s, is_open in violation_runs(t, bad_h | bad_d, step):
        sl = slice(first, last + 1)
        seg = np.where(np.isfinite(h[sl]), h[sl], np.inf)
        k = first + int(np.argmin(seg))
        start_s = float(t[first])
        cause = "+".join(
            name for name, mask in (("headway", bad_h), ("min_gap", bad_d)) if mask[sl].any()
        )
        excused = at_change(start_s) and not is_open and end_s - start_s <= grace + _EPS
        found.append(
            Violation(
                start_s=start_s,
                end_s=end_s,
                min_h_m=float(h[k]),
                t_min_s=float(t[k]),
                D_m=float(D[k]),
                v_mps=float(v[k]),
                open=is_open,
                cause=cause,
                excused=excused,
            )
        )
    logged = logged_violations(log.events, float(ego_t[-1]))
    unjudged = unjudgeable_reasons(log, t, D, v, h, measured)
    unjudged += evidence_reasons(log, t, D, v, measured, h_run, tau_run, logged)
    seen = list(found)
    for lv in logged:
        if any(lv.start_s <= x.end_s + _EPS and x.start_s <= lv.end_s + _EPS for x in seen):
            continue  # the data show it (at this τ or a stricter one)
        if tau_d < tau_run:  # a looser τ: the data judge it, where they can
            if step > (dt or 0.0) + _EPS:  # decimated
                unjudged.append(
                    f"violation event at t={lv.start_s:.3f} s (tau={tau_run:g} s) between the "
                    f"logged steps of a decimated log: cannot judge it with tau={tau_d:g} s"
                )
            continue
        with np.errstate(over="ignore", invalid="ignore"):
            both = lv.D_m is not None and lv.v_mps is not None
            h_event = lv.D_m - tau_d * lv.v_mps if both else lv.h_m  # type: ignore[operator]
        end_s = lv.end_s if lv.open or lv.end_s > lv.start_s else lv.start_s + step
        short = not lv.open and end_s - lv.start_s <= grace + _EPS
        found.append(
            Violation(
                start_s=lv.start_s,
                end_s=end_s,
                min_h_m=math.nan if h_event is None else float(h_event),
                t_min_s=lv.start_s,
                D_m=math.nan if lv.D_m is None else lv.D_m,
                v_mps=math.nan if lv.v_mps is None else lv.v_mps,
                open=lv.open,
                excused=short and at_change(lv.start_s),
                evidence="event",
            )
        )
    found.sort(key=lambda x: x.start_s)
    departures: tuple[Departure, ...] = ()
    standards_unjudged: list[str] = []
    if iso15622 is not None or min_ttc is not None:
        found_s, standards_unjudged = judge_standards(log, iso15622=iso15622, min_ttc=min_ttc)
        departures = tuple(found_s)
    lows = [x.min_h_m for x in found if x.evidence == "event" and math.isfinite(x.min_h_m)]
    if finite.any():
        lows.append(float(np.min(h[finite])))
    path = str(log.path)
    return HeadwayCheck(
        name=_name(path),
        path=path,
        tau_d=float(tau_d),
        min_gap=min_gap,
        grace_s=float(grace),
        min_h_m=min(lows) if lows else None,
        violations=tuple(found),
        unjudged=tuple(unjudged + standards_unjudged),
        departures=departures,
        events=failing_events(log.events, run_events),
    )


def failing_events(
    events: list[dict[str, Any]], run_events: list[dict[str, Any]] | None = None
) -> tuple[EventFailure, ...]:
    """The events that fail a log by themselves: collisions, and an end by collision.

    Each ``collision`` event, and an ``end`` by collision without a collision event at
    its time in ``events`` or ``run_events``.
    """
    out = []
    hits = [float(e["t"]) for e in [*events, *(run_events or ())] if e.get("kind") == "collision"]
    for e in events:
        detail = e.get("detail") if isinstance(e.get("detail"), dict) else {}
        t = float(e["t"])
        if e.get("kind") == "collision":
            who = (detail.get("collider"), detail.get("victim"))
            text = f"{who[0]} hit {who[1]}" if all(isinstance(w, str) for w in who) else ""
            out.append(EventFailure("collision", t, text))
        elif e.get("kind") == "end" and detail.get("reason") == "collision":
            if not any(abs(t - x) <= _EPS for x in hits):
                out.append(EventFailure("end", t, "reason collision"))
    return tuple(sorted(out, key=lambda e: e.t_s))


@dataclass(frozen=True)
class BadLog:
    """A log that could not be read or judged: its path and the one-line reason."""

    path: str
    message: str


def verdict_object(result: Any) -> dict[str, Any]:
    """One log's verdict as plain data, as ``bas-acc check --json`` prints it.

    ``path``, ``verdict`` (pass, fail or unjudged), its ``exit_code``, the
    ``unjudgeable_reasons``, the smallest h ``min_h_m`` and the verdict ``line``; a
    log that cannot be read or judged (a :class:`BadLog`) is unjudged with its reason.
    The service's ``/runs/ID/check`` answers the same object.
    """
    if isinstance(result, BadLog):
        return {"path": result.path, "verdict": "unjudged", "exit_code": EXIT_CODES["unjudged"],
                "unjudgeable_reasons": [result.message], "min_h_m": None,
                "line": f"UNJUDGED {result.path}: {result.message}"}  # fmt: skip
    return {
        "path": result.path,
        "verdict": result.verdict,
        "exit_code": EXIT_CODES[result.verdict],
        "unjudgeable_reasons": list(result.unjudged),
        "min_h_m": result.min_h_m,
        "line": result.line(),
    }


def _with_string(check: HeadwayCheck, log: Any) -> Any:
    """A single-follower check with the string lead → ego judged too (``string_stable``)."""
    return PlatoonCheck(
        name=check.name, path=check.path, tau_d=check.tau_d, min_gap=check.min_gap,
        grace_s=check.grace_s, checks=(("ego", check),), string=string_summary(log),
        string_required=True,
    )  # fmt: skip


def check_file(
    path: str | os.PathLike[str],
    tau_d: float | None = None,
    *,
    min_gap: float | None = None,
    grace: float = 0.0,
    iso15622: Iso15622Limits | None = None,
    min_ttc: float | None = None,
    string_stable: bool = False,
) -> tuple[HeadwayCheck | BadLog, Any, int]:
    """Read and judge one log file as ``bas-acc check`` does.

    Returns the verdict (a :class:`BadLog` for a file that cannot be read or has
    nothing to judge: missing, not MCAP, corrupt, foreign, no gap messages), the
    :class:`bas_acc.log.Log` (None if unread) and the exit code: 0 certified, 1 a
    counted violation, a failing event or a departure from ``iso15622``/``min_ttc``
    (see :func:`check_headway`), 2 otherwise. A decimated log gets
    :func:`~bas_acc.analysis.judgeable.decimation_note` among its warnings. Never
    raises for a bad file; the options must have passed :func:`check_options`.
    """
    from bas_acc.log import read_log

    log = None
    try:
        log = read_log(path)
        note = decimation_note(log)
        if note is not None:  # said on check's warning line, as by every log command
            log.warnings.append(note)
        result = check_headway(
            log,
            tau_d,
            min_gap=min_gap,
            grace=grace,
            iso15622=iso15622,
            min_ttc=min_ttc,
            string_stable=string_stable,
        )
    except Exception as exc:  # noqa: BLE001 - a log is untrusted input
        text = str(exc).splitlines()[0] if str(exc) else ""
        if not isinstance(exc, BasAccError):  # a bug of ours, not the file's: say so
            text = f"{path}: unexpected {type(exc).__name__} ({text}); please report it"
        elif not text:
            text = type(exc).__name__
        if log is not None and log.truncated:
            text += " (the log is truncated)"
        return BadLog(str(path), text), log, 2
    return result, log, EXIT_CODES[result.verdict]


def _at(
    t: NDArray[np.float64], t_src: NDArray[np.float64], x: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """``x`` at the times ``t`` (exact where the times match, else interpolated); where exact."""
    if t_src.size == 0:
        return np.full_like(t, np.nan), np.zeros(t.shape, dtype=bool)
    ns, ns_src = _ns(t), _ns(t_src)
    i = np.clip(np.searchsorted(ns_src, ns), 0, ns_src.size - 1)
    exact = ns_src[i] == ns
    out = np.interp(t, t_src, x)
    out[exact] = x[i[exact]]
    return out, exact


def _ns(t: NDArray[np.float64]) -> NDArray[np.int64]:
    """Times [s] as integer nanoseconds (the reader checked they are log times)."""
    return np.rint(t * 1e9).astype(np.int64)


def _name(path: str) -> str:
    return path.replace("\\", "/").rsplit("/", 1)[-1]
