"""A log of many vehicles judged: each vehicle's verdict, the string's gains.

A platoon run (``platoon = N``, or a SUMO list of egos) writes each follower's messages
under its own namespace (``/f1/ego/state``, ``/f1/acc/gap``, ``/f1/lead/state`` = its
predecessor, ...), the same messages a single-follower log has at the top level. Which
vehicles a log has is the one rule :func:`~bas_acc.analysis.vehicles.log_vehicles`;
:func:`check_platoon` judges each vehicle's part
(:func:`~bas_acc.analysis.vehicles.vehicle_log`) as a single-follower log and is
unjudged wherever the rule found the metadata, topics and events disagreeing.

The string (:mod:`bas_acc.analysis.string_stability`) runs lead → f1 → … → fN on the
logged speeds at the common step times: ``amplification_peak`` and ``amplification_l2``
of the last follower against the lead, and both gains for each neighbouring pair.
``stable`` is True when every pair's gains are at most ``1 + STRING_TOLERANCE``; it
is None (unjudged) when the lead's speed does not vary (nothing to amplify). An optional
``t_from`` [s] keeps the step times from then on, so that a start transient (followers
closing their gaps) does not count as the lead's disturbance passed on.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from bas_acc.analysis.judgeable import DEFAULT_TAU_D, run_tau, verdict_of
from bas_acc.analysis.string_stability import amplification_l2, amplification_peak
from bas_acc.analysis.vehicles import LogVehicles, log_vehicles, vehicle_log

__all__ = [
    "STRING_TOLERANCE",
    "PlatoonCheck",
    "check_platoon",
    "string_of",
    "string_summary",
    "string_unstable_reason",
]

#: A pair gain up to ``1 + STRING_TOLERANCE`` counts as not amplifying (float noise).
STRING_TOLERANCE = 1e-3
_STILL = 1e-9  # [m/s] a lead whose speed deviates less than this does not vary


def _fin(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _gains(v_in: np.ndarray, v_out: np.ndarray) -> dict[str, float | None]:
    return {
        "amplification_peak": _fin(amplification_peak(v_in, v_out)),
        "amplification_l2": _fin(amplification_l2(v_in, v_out)),
    }


def _speeds(
    log: Any, prefixes: list[str], t_from: float | None = None
) -> tuple[list[str], list[np.ndarray]] | str:
    """The lead's and each follower's speed at the common step times (≥ ``t_from``), or why not."""
    first = log.topics.get(f"{prefixes[0]}/lead/state") or {}
    egos = [log.topics.get(f"{p}/ego/state") or {} for p in prefixes]
    if not len(first.get("t", ())) or any(not len(e.get("t", ())) for e in egos):
        return "the log has no speeds of the lead and every follower"
    t = egos[0]["t"]
    common = np.intersect1d(first["t"], t)
    for e in egos[1:]:
        common = np.intersect1d(common, e["t"])
    if t_from is not None:
        common = common[common >= t_from]
    if common.size < 2:
        since = "" if t_from is None else f" from t = {t_from:g} s"
        return f"the lead and the followers share fewer than 2 step times{since}"

    def at(topic: dict[str, np.ndarray]) -> np.ndarray:
        return topic["v"][np.searchsorted(topic["t"], common)]

    speeds = [at(first), *(at(e) for e in egos)]
    if not all(np.isfinite(v).all() for v in speeds):
        return "a logged speed is not finite"
    names = ["lead", *(p.strip("/") or "ego" for p in prefixes)]
    return names, speeds


def string_summary(log: Any, t_from: float | None = None) -> dict[str, Any]:
    """The ``string`` key of a log's summary: lead → followers, gains and ``stable``.

    For a single-follower log the string is lead → ego. ``unjudged`` says why
    ``stable`` is None. ``t_from`` [s]: only the step times from then on (default: all);
    the result then carries ``t_from``.
    """
    if t_from is not None and not (isinstance(t_from, (int, float)) and math.isfinite(t_from)):
        raise ValueError(f"t_from must be a finite time in seconds or None, got {t_from!r}")
    found = log_vehicles(log)
    prefixes = [f"/{name}" for name in found.judged] or [""]
    got = _speeds(log, prefixes, t_from)
    out: dict[str, Any] = {"tolerance": STRING_TOLERANCE}
    if t_from is not None:
        out["t_from"] = float(t_from)
    if isinstance(got, str):
        return {
            **out, "amplification_peak": None, "amplification_l2": None, "pairs": [],
            "stable": None, "unjudged": got,
        }  # fmt: skip
    out.update(string_of(*got))
    return out


def string_of(names: list[str], speeds: list[np.ndarray]) -> dict[str, Any]:
    """The string ``names[0]`` (the lead) → … → ``names[-1]``: its gains and ``stable``.

    ``speeds`` [m/s] are the cars' speeds at common times, lead first (finite, ≥ 2
    each). The gains of the last car against the lead, both gains for each neighbouring
    pair (None where infinite), ``stable`` when every pair gain is at most
    ``1 + STRING_TOLERANCE``; None, with ``unjudged`` saying why, when the lead's speed
    does not vary.
    """
    pairs = [
        {"from": names[i], "to": names[i + 1], **_gains(speeds[i], speeds[i + 1])}
        for i in range(len(speeds) - 1)
    ]
    out: dict[str, Any] = _gains(speeds[0], speeds[-1])
    out.update(first=names[0], last=names[-1], samples=int(speeds[0].size), pairs=pairs)
    if np.ptp(speeds[0]) < _STILL:
        out["stable"] = None
        out["unjudged"] = "the lead's speed does not vary: no disturbance to amplify"
        return out
    limit = 1.0 + STRING_TOLERANCE
    out["stable"] = all(
        g is not None and g <= limit
        for p in pairs
        for g in (p["amplification_peak"], p["amplification_l2"])
    )
    out["unjudged"] = None
    return out


def string_unstable_reason(string: dict[str, Any]) -> str | None:
    """One phrase on the first amplifying pair of :func:`string_summary`, else None."""
    if string.get("stable") is not False:
        return None
    limit = 1.0 + STRING_TOLERANCE
    for p in string["pairs"]:
        for key in ("amplification_peak", "amplification_l2"):
            g = p[key]
            if g is None or g > limit:
                shown = "inf" if g is None else f"{g:.4g}"
                pair = f"{p['from']}->{p['to']}"
                return f"string unstable: {pair} {key}={shown} > 1+{STRING_TOLERANCE:g}"
    return None


@dataclasses.dataclass(frozen=True)
class PlatoonCheck:
    """The verdict on a log of many vehicles: each judged vehicle's :class:`HeadwayCheck`.

    It fails when any judged vehicle fails (or, with ``string_stable``, when the string
    amplifies), is unjudged when any is, when the log's vehicles disagree (``problems``,
    from :func:`~bas_acc.analysis.vehicles.log_vehicles`), when no vehicle could be
    judged, or when the string cannot be judged and was asked for. ``leaderless``
    vehicles (controlled, never a lead: no headway to keep) are named on its line, not
    judged, and neither pass nor fail it. Its lines name the vehicle.
    """

    name: str
    path: str
    tau_d: float
    min_gap: float | None
    grace_s: float
    checks: tuple[tuple[str, Any], ...]  # (vehicle, HeadwayCheck) in string order
    string: dict[str, Any] | None = None  # string_summary, when asked for
    string_required: bool = False
    leaderless: tuple[str, ...] = ()  # controlled vehicles that never had a lead
    problems: tuple[str, ...] = ()  # where the log's metadata, topics and events disagree

    @property
    def min_h_m(self) -> float | None:
        """The least h over the judged vehicles [m] (None: none has a gap sample)."""
        known = [c.min_h_m for _, c in self.checks if c.min_h_m is not None]
        return min(known) if known else None

    @property
    def violations(self) -> tuple[Any, ...]:
        """Every judged vehicle's violations, in string order."""
        return tuple(v for _, c in self.checks for v in c.violations)

    @property
    def counted(self) -> tuple[Any, ...]:
        """The violations that count (not excused by the grace rule)."""
        return tuple(v for _, c in self.checks for v in c.counted)

    @property
    def excused(self) -> tuple[Any, ...]:
        """The violations excused by the grace rule."""
        return tuple(v for _, c in self.checks for v in c.excused)

    @property
    def departures(self) -> tuple[Any, ...]:
        """Every judged vehicle's departures from the standards asked for."""
        return tuple(d for _, c in self.checks for d in c.departures)

    @property
    def string_failure(self) -> str | None:
        """Why the string fails ``--string-stable`` (None: it does not, or not asked)."""
        if not self.string_required or self.string is None:
            return None
        return string_unstable_reason(self.string)

    @property
    def unjudged(self) -> tuple[str, ...]:
        """Why the log cannot be certified: the vehicles' disagreements, then each vehicle's."""
        out = list(self.problems)
        if not self.checks:
            out.append("no vehicle with a lead to judge")
        out += [f"{n}: {r}" for n, c in self.checks for r in c.unjudged]
        if self.string_required and self.string is not None and self.string["stable"] is None:
            out.append(f"string: {self.string['unjudged']}")
        return tuple(out)

    @property
    def verdict(self) -> str:
        """``fail`` if a judged vehicle (or the string) fails, else ``unjudged``/``pass``."""
        failed = any(c.verdict == "fail" for _, c in self.checks) or self.string_failure
        return verdict_of(bool(failed), self.unjudged)

    @property
    def passed(self) -> bool:
        """Whether the log is certified."""
        return self.verdict == "pass"

    def _leaderless(self) -> str:
        return "".join(f"; {n}: no leader, not judged" for n in self.leaderless)

    def line(self) -> str:
        """``PASS path min_h=…m vehicles=N``; ``FAIL`` naming each failing vehicle; ``UNJUDGED``.

        ``vehicles`` counts the judged ones; each leaderless vehicle is named after it.
        """
        if self.verdict == "unjudged":
            return f"UNJUDGED {self.path}: " + "; ".join(self.unjudged) + self._leaderless()
        h = self.min_h_m
        words = [self.verdict.upper(), self.path, "min_h=" + ("-" if h is None else f"{h:.3f}m"),
                 f"vehicles={len(self.checks)}"]  # fmt: skip
        line = " ".join(words)
        for name, c in self.checks:
            if c.verdict == "fail":
                line += f"; {name}: " + c.line().split(" ", 2)[2]
        if self.string_failure:
            line += "; " + self.string_failure
        line += self._leaderless()
        if self.unjudged:
            line += "; also UNJUDGED: " + "; ".join(self.unjudged)
        return line

    def message(self) -> str:
        """A sentence on the first failing vehicle (or the string), or why it is unjudged."""
        for name, c in self.checks:
            if c.verdict == "fail":
                return f"vehicle {name}: {c.message()}"
        if self.string_failure:
            return f"{self.string_failure} in {self.name}"
        if self.unjudged:
            return f"cannot certify {self.name}: " + "; ".join(self.unjudged)
        return ""


def check_platoon(log: Any, vehicles: LogVehicles, check_one: Any, *, tau_d: float | None,
                  min_gap: float | None, grace: float, string_stable: bool,
                  **standards: Any) -> PlatoonCheck:  # fmt: skip
    """Judge each vehicle of ``log`` that ``vehicles`` can judge with ``check_one``.

    ``check_one`` is ``check_headway``; a top-level stream (a single-follower log whose
    metadata or events disagree, or one beside namespaces) is judged too, as ``ego``.
    """

    def judge(name: str | None) -> Any:
        view = vehicle_log(log, name, own_end=True)
        return check_one(view, tau_d, min_gap=min_gap, grace=grace, **standards)

    top = vehicles.top_level and (
        not vehicles.names or all(log.counts.get(t) for t in ("/ego/state", "/acc/gap"))
    )
    names = ((None,) if top else ()) + vehicles.judged
    checks = tuple((n or "ego", judge(n)) for n in names)
    path = str(log.path)
    tau = checks[0][1].tau_d if checks else (tau_d or run_tau(log, DEFAULT_TAU_D))
    return PlatoonCheck(
        name=path.replace("\\", "/").rsplit("/", 1)[-1], path=path, tau_d=tau,
        min_gap=min_gap, grace_s=grace, checks=checks,
        string=string_summary(log) if string_stable else None, string_required=string_stable,
        leaderless=vehicles.leaderless, problems=vehicles.unjudged,
    )  # fmt: skip
