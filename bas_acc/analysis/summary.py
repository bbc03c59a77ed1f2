"""The summary of one log: headway, safety function, violations, comfort.

Everything is recomputed from the logged messages (h from D and v), never
read from a stored summary, so a log from another machine or a killed run is
judged the same way. Its ``verdict`` and ``unjudgeable_reasons`` are those of
:func:`bas_acc.analysis.headway.check_headway` on the same log, so the run's own
summary (from the columns it kept), ``inspect`` and ``check`` of its log judge by
one rule.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from bas_acc.analysis.headway import DEFAULT_TAU_D, check_headway, violation_runs
from bas_acc.analysis.judgeable import config_number, decimation_note, run_tau
from bas_acc.analysis.platoon_log import string_summary
from bas_acc.analysis.standards import DEFAULT_TTC_STAR, Iso15622Limits, standards_summary
from bas_acc.analysis.traffic import traffic_summary
from bas_acc.analysis.vehicles import log_vehicles, vehicle_log
from bas_acc.errors import BasAccError
from bas_acc.log.topics import TRAFFIC_TOPIC

__all__ = [
    "summarize",
    "inspect_log",
    "read_judged_log",
    "verdict",
    "violation_intervals",
    "traffic_of",
]

G = 9.81  # [m/s²]


def _fin(x: float | None) -> float | None:
    """A float, or ``None`` when not finite (strict JSON)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def violation_intervals(
    t: NDArray[np.float64], h: NDArray[np.float64]
) -> list[tuple[float, float]]:
    """Intervals ``(start, end)`` [s] of consecutive samples with ``h ≤ 0``.

    A sample with h ≤ 0 counts for its own sample period, so a single bad
    sample has a duration of one step; ``end`` is the time of the first safe
    sample after it, or the last bad sample plus one step at the end of the
    log or at a hole in the samples (no lead for a while). NaN is not a
    violation. :func:`bas_acc.analysis.headway.check_headway` uses the same rule.
    """
    bad = np.isfinite(h) & ~(h > 0)
    return [(float(t[first]), end) for first, _, end, _ in violation_runs(t, bad)]


def traffic_of(
    log: Any, *, t_from: float | None = None, t_to: float | None = None
) -> dict[str, Any] | None:
    """The ``traffic`` metrics of every vehicle from the log's ``/traffic`` (None without it).

    See :func:`bas_acc.analysis.traffic.traffic_summary`; ``t_from``, ``t_to`` [s] bound
    the samples (the ring's wave: 300-600 s).
    """
    topic = log.topics.get(TRAFFIC_TOPIC)
    if not topic or not len(topic.get("t", ())):
        return None
    return traffic_summary(topic["t"], topic["ids"], topic["v"], t_from=t_from, t_to=t_to)


def summarize(
    log: Any,
    tau_d: float | None = None,
    *,
    ttc_star: float = DEFAULT_TTC_STAR,
    iso15622: Iso15622Limits | None = None,
) -> dict[str, Any]:
    """The summary of ``log`` (a :class:`bas_acc.log.Log`) as a JSON-able dict.

    ``tau_d`` defaults to the run's configured time headway, else 1.8 s. The
    standards' measures (TTC, TET/TIT with ``ttc_star`` [s], DRAC, the ISO 15622
    envelope with ``iso15622``, default its commonly cited limits) come from
    :func:`bas_acc.analysis.standards.standards_summary`. ``verdict`` (``pass``,
    ``fail``, ``unjudged``) and ``unjudgeable_reasons`` are ``bas-acc check``'s
    (without its options) with the same τ_d.
    """
    if tau_d is None:
        tau_d = run_tau(log, DEFAULT_TAU_D)
    vehicles = list(log_vehicles(log).names)
    if vehicles:
        out = _summarize_platoon(log, vehicles, tau_d, ttc_star=ttc_star, iso15622=iso15622)
    else:
        out = _summarize_one(log, tau_d, ttc_star=ttc_star, iso15622=iso15622)
    out.update(verdict(log, tau_d))
    return out


def read_judged_log(path: Any) -> Any:
    """:func:`bas_acc.log.read_log`, a decimated log's note among its warnings.

    What is computed from a decimated log (``--log-rate``) is at its rate, so every
    command that reads one for a summary, a verdict or a picture says so.
    """
    from bas_acc.log import read_log

    log = read_log(path)
    note = decimation_note(log)
    if note is not None:
        log.warnings.append(note)
    return log


def inspect_log(
    path: Any,
    *,
    tau_d: float | None = None,
    ttc_star: float = DEFAULT_TTC_STAR,
    iso15622: Iso15622Limits | None = None,
) -> tuple[dict[str, Any], Any]:
    """The object ``bas-acc inspect --json`` prints for the log at ``path``, and the log.

    :func:`summarize` of it (with the verdict of ``check``), its ``path`` and
    ``warnings``. The service's ``/runs/ID/summary`` is the same object.
    """
    log = read_judged_log(path)
    summary = summarize(log, tau_d=tau_d, ttc_star=ttc_star, iso15622=iso15622)
    summary["path"] = str(path)
    summary["warnings"] = list(log.warnings)
    return summary, log


def verdict(log: Any, tau_d: float | None = None) -> dict[str, Any]:
    """``verdict`` and ``unjudgeable_reasons`` of ``check`` (a log it cannot judge: unjudged)."""
    try:
        result = check_headway(log, tau_d)
    except BasAccError as exc:  # nothing to judge (no gap messages, ...): the one line
        return {"verdict": "unjudged", "unjudgeable_reasons": [str(exc).splitlines()[0]]}
    return {"verdict": result.verdict, "unjudgeable_reasons": list(result.unjudged)}


def _summarize_one(
    log: Any, tau_d: float, *, ttc_star: float, iso15622: Iso15622Limits | None
) -> dict[str, Any]:
    """:func:`summarize` of a single-follower log (or one follower's part of a platoon)."""
    config = log.run_config if isinstance(log.run_config, dict) else {}
    topics = log.topics
    gap = topics.get("/acc/gap", {})
    ego = topics.get("/ego/state", {})
    bas = topics.get("/acc/bas", {})
    out: dict[str, Any] = {
        "duration_s": _fin(log.duration_s),
        "topics": dict(log.counts),
        "tau_d_s": tau_d,
    }
    min_h = min_th = None
    violations: dict[str, Any] = {"count": 0, "first_t_s": None, "total_s": 0.0}
    if gap and len(gap.get("t", ())):
        tg = gap["t"]
        D = gap["D"]
        # h recomputed from the gap and the follower speed at the same time
        v_at = np.interp(tg, ego["t"], ego["v"]) if ego else np.full_like(D, np.nan)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            h = D - tau_d * v_at
            th = np.where(v_at > 1e-9, D / v_at, np.inf)
        if np.isfinite(h).any():
            min_h = _fin(np.min(h[np.isfinite(h)]))
        if np.isfinite(th).any():
            min_th = _fin(np.nanmin(th[np.isfinite(th)]))
        iv = violation_intervals(tg, h)
        violations = {
            "count": len(iv),
            "first_t_s": iv[0][0] if iv else None,
            "total_s": round(sum(e - s for s, e in iv), 9),
        }
    out["min_h_m"] = min_h
    out["min_time_headway_s"] = min_th
    out["violations"] = violations
    out["collisions"] = sum(1 for e in log.events if e.get("kind") == "collision")
    z = bas.get("z") if bas else None
    out["max_abs_z"] = (
        _fin(np.nanmax(np.abs(z))) if z is not None and np.isfinite(z).any() else None
    )
    if ego and len(ego.get("t", ())):
        t, v, a = ego["t"], ego["v"], ego["a"]
        out["max_abs_accel_g"] = _fin(np.nanmax(np.abs(a)) / G) if np.isfinite(a).any() else None
        out["final_speed_mps"] = _fin(v[-1])
        v_d = config_number(config, "v_desired")
        reach = None
        if v_d is not None:
            idx = np.flatnonzero(np.abs(v - v_d) <= 0.1)
            reach = float(t[idx[0]]) if idx.size else None
        out["time_to_v_desired_s"] = reach
        if t.size > 2:
            with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
                jerk = np.diff(a) / np.diff(t)
                rms = np.sqrt(np.nanmean(jerk**2)) if np.isfinite(jerk).any() else None
            out["rms_jerk_mps3"] = _fin(rms)
        else:
            out["rms_jerk_mps3"] = None
    else:
        out.update(
            max_abs_accel_g=None, final_speed_mps=None, time_to_v_desired_s=None, rms_jerk_mps3=None
        )
    out.update(standards_summary(log, ttc_star=ttc_star, limits=iso15622))
    traffic = traffic_of(log)
    if traffic is not None:  # every vehicle of the network (worlds that report it)
        out["traffic"] = traffic
    ends = [e for e in log.events if e.get("kind") == "end"]
    reason = ends[-1]["detail"].get("reason") if ends else None
    out["end_reason"] = None if reason is None else str(reason)
    out["truncated"] = bool(log.truncated)
    out["config"] = config
    return out


_PER_RUN = ("duration_s", "topics", "tau_d_s", "end_reason", "truncated", "config")


def _summarize_platoon(
    log: Any,
    vehicles: list[str],
    tau_d: float,
    *,
    ttc_star: float,
    iso15622: Iso15622Limits | None,
) -> dict[str, Any]:
    """A platoon log: each follower's summary under ``vehicles``, the ``string``, the worst.

    The run's worst values are at the top level (least ``min_h_m`` and time headway,
    violations summed, the largest ``max_abs_z`` and acceleration), with the vehicle
    they belong to (``min_h_m_vehicle``, ...).
    """
    per = {}
    for name in vehicles:
        one = _summarize_one(vehicle_log(log, name), tau_d, ttc_star=ttc_star, iso15622=iso15622)
        per[name] = {k: v for k, v in one.items() if k not in _PER_RUN}
    first = _summarize_one(vehicle_log(log, vehicles[0]), tau_d, ttc_star=ttc_star,
                           iso15622=iso15622)  # fmt: skip
    out: dict[str, Any] = {k: first[k] for k in ("duration_s", "tau_d_s")}
    out["topics"] = dict(log.counts)
    out["platoon"] = len(vehicles)

    def worst(key: str, pick: Any) -> tuple[float | None, str | None]:
        known = [(s[key], n) for n, s in per.items() if s.get(key) is not None]
        return pick(known) if known else (None, None)

    for key, pick in (("min_h_m", min), ("min_time_headway_s", min),
                      ("max_abs_z", max), ("max_abs_accel_g", max)):  # fmt: skip
        out[key], out[f"{key}_vehicle"] = worst(key, pick)
    firsts = [s["violations"]["first_t_s"] for s in per.values()
              if s["violations"]["first_t_s"] is not None]  # fmt: skip
    out["violations"] = {
        "count": sum(s["violations"]["count"] for s in per.values()),
        "first_t_s": min(firsts) if firsts else None,
        "total_s": round(sum(s["violations"]["total_s"] for s in per.values()), 9),
        "vehicles": [n for n, s in per.items() if s["violations"]["count"]],
    }
    out["collisions"] = sum(1 for e in log.events if e.get("kind") == "collision")
    out["vehicles"] = per
    out["string"] = string_summary(log)
    traffic = traffic_of(log)
    if traffic is not None:
        out["traffic"] = traffic
    out.update({k: first[k] for k in ("end_reason", "truncated", "config")})
    out["without_leader"] = list(log_vehicles(log).leaderless)  # reported, not judged
    return out
