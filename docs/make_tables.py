"""Regenerate the docs' figures from real runs: `python docs/make_tables.py TABLE`.

TABLE is analytic, sumo, standards, platoon or openacc. Prints Markdown tables; every
number comes from a log read back with the reader (the SUMO ACC/CACC platoon rows: from
libsumo directly, see docs/sumo_platoon.py). ``--page PAGE.md`` writes the platoon or
openacc table into that page between its markers (``<!-- table:NAME -->`` …
``<!-- /table:NAME -->``) instead of printing it: the platoon table lives in
``docs/explanation/string-stability.md``, the openacc one in ``docs/how-to/replay.md``.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bas_acc.analysis import summarize
from bas_acc.analysis.platoon_log import STRING_TOLERANCE, string_of, string_summary
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.log import read_log

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
# the example plugin (examples/controller-plugin), loaded as module:Class without installing it
PLUGIN_SRC = ROOT / "examples" / "controller-plugin" / "src"
if str(DOCS) not in sys.path:
    sys.path.insert(0, str(DOCS))


def plugin_importable() -> None:
    """Put the example plugin's source on ``sys.path``, once a row runs it.

    Never at import: with the ``.egg-info`` a local install leaves there, every
    controller registry in the process would list ``linear-cth``.
    """
    if str(PLUGIN_SRC) not in sys.path:
        sys.path.insert(0, str(PLUGIN_SRC))


CONTROLLERS = [
    ("PIDB K1", dict(controller="pidb", gains="K1")),
    ("PIDB K2", dict(controller="pidb", gains="K2")),
    ("PID K2 (no barrier)", dict(controller="pid", gains="K2")),
    ("CBF-QP", dict(controller="cbf-qp")),
    ("IDM", dict(controller="idm")),
    ("pidb-iso", dict(controller="pidb-iso")),
]


def _fmt(x: float | None, nd: int = 3) -> str:
    return "—" if x is None else f"{x:.{nd}f}"


def analytic_table(folder: Path) -> str:
    """The paper scenario in the analytic world, one row per controller."""
    rows = [
        "| controller | min h [m] | min time headway [s] | max \\|a\\|/g | RMS jerk [m/s³] "
        "| violations | collisions |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, opts in CONTROLLERS:
        cfg = resolve_run_config(world="analytic", duration=100.0, **opts)
        out = run(cfg, out=folder / f"{label.split()[0]}-{opts.get('gains', '')}.mcap")
        s = summarize(read_log(out.path))
        rows.append(
            f"| {label} | {_fmt(s['min_h_m'])} | {_fmt(s['min_time_headway_s'])} "
            f"| {_fmt(s['max_abs_accel_g'])} | {_fmt(s['rms_jerk_mps3'], 2)} "
            f"| {s['violations']['count']} | {s['collisions']} |"
        )
    return "\n".join(rows)


def sumo_table(folder: Path) -> str:
    """Every bundled SUMO scenario, one row per controller."""
    from bas_acc.cosim.scenarios import list_scenarios

    rows = [
        "| scenario (τ) | controller | min h [m] | min time headway [s] | violations "
        "(of them cut-ins) | violation time [s] | collisions | end |",
        "|---|---|---|---|---|---|---|---|",
    ]
    ctrls = CONTROLLERS[:4] + [("sumo-acc (SUMO's ACC model)", dict(controller="sumo-acc"))]
    for sc in list_scenarios():
        for label, opts in ctrls:
            cfg = resolve_run_config(world="sumo", scenario=sc.name, **opts)
            out = run(cfg, out=folder / f"{sc.name}-{label.split()[0]}.mcap")
            log = read_log(out.path)
            s = summarize(log)
            v = s["violations"]
            cut_ins = sum(
                1
                for e in log.events
                if e["kind"] == "violation" and (e["detail"] or {}).get("cause") == "cut_in"
            )
            rows.append(
                f"| {sc.name} ({sc.tau_d:g} s) | {label} | {_fmt(s['min_h_m'])} "
                f"| {_fmt(s['min_time_headway_s'])} | {v['count']} ({cut_ins}) "
                f"| {_fmt(v['total_s'], 2)} | {s['collisions']} | {s['end_reason']} |"
            )
    return "\n".join(rows)


STANDARD_CONTROLLERS = [
    ("PIDB K1", dict(controller="pidb", gains="K1")),
    ("PIDB K2", dict(controller="pidb", gains="K2")),
    ("pidb-iso", dict(controller="pidb-iso")),
]
ENVELOPE_FIRST = ("pidb-iso, safety_first=false", dict(controller="pidb-iso", safety_first=False))


def _iso_cell(iso: dict) -> str:
    if iso["ok"]:
        return "inside"
    u = iso["unit"]
    return (
        f"left at {iso['t_s']:.2f} s: {iso['quantity'].replace('_', ' ')} {iso['value']:.2f} {u} "
        f"(limit {iso['limit']:.2f})"
    )


def standards_table(folder: Path) -> str:
    """Every bundled SUMO scenario: K1, K2 and pidb-iso, safety and comfort side by side.

    Where pidb-iso leaves the ISO 15622 envelope, the same run with the envelope held
    always (``safety_first=false``) follows, to show what the other choice costs.
    """
    from bas_acc.cosim.scenarios import list_scenarios

    rows = [
        "| scenario | controller | min h [m] | min TTC [s] | TET [s] | max decel, 2 s [m/s²] "
        "| max \\|jerk\\|, 1 s [m/s³] | ISO 15622 | violations | collisions |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for sc in list_scenarios():
        todo = list(STANDARD_CONTROLLERS)
        while todo:
            label, opts = todo.pop(0)
            cfg = resolve_run_config(world="sumo", scenario=sc.name, **opts)
            out = run(cfg, out=folder / f"{sc.name}-{label.split(',')[0].replace(' ', '-')}.mcap")
            s = summarize(read_log(out.path))
            iso = s["iso15622"]
            ttc = s["min_ttc_s"]
            rows.append(
                f"| {sc.name} | {label} | {_fmt(s['min_h_m'])} "
                f"| {'∞' if ttc is None else _fmt(ttc, 2)} | {_fmt(s['tet_s'], 2)} "
                f"| {_fmt(iso['max_decel_mps2'], 2)} | {_fmt(iso['max_jerk_mps3'], 2)} "
                f"| {_iso_cell(iso)} | {s['violations']['count']} | {s['collisions']} |"
            )
            if label == "pidb-iso" and not iso["ok"]:
                todo.append(ENVELOPE_FIRST)
    return "\n".join(rows)


# --- (a) the 8-car platoon -------------------------------------------------------------

PLATOON_SCENARIOS = ("platoon", "platoon_brake")
PLATOON_N = 8
LINEAR_CTH = "bas_acc_linear_cth:LinearCTH"  # examples/controller-plugin, from PLUGIN_SRC
PLATOON_CONTROLLERS = [
    ("PIDB K1", dict(controller="pidb", gains="K1")),
    ("PIDB K2", dict(controller="pidb", gains="K2")),
    ("PID K2 (no barrier)", dict(controller="pid", gains="K2")),
    ("CBF-QP", dict(controller="cbf-qp")),
    ("IDM", dict(controller="idm")),
    ("linear-cth (example plugin)", dict(controller=LINEAR_CTH)),
]
SUMO_MODELS = (("SUMO ACC", "ACC"), ("SUMO CACC", "CACC"))
# The sinusoidal lead (30 ± 2 m/s from t = 20 s, period 10 s) measures string stability
# only when every follower follows: a cruise speed v_d above the lead's maximum (32 m/s)
# keeps every follower gap-limited (our controllers' v_d, SUMO's models' maxSpeed; 35 is
# 3 m/s above it, below the road's 40 m/s, and 10.5 km at 35 m/s fit the 11-km road).
# The gains are taken from t_from on, after the followers have closed their starting gaps
# (the slowest, SUMO's CACC string, settles by t ≈ 140 s): the sine's start + 130 s
# (13 periods), leaving 15 periods (150–300 s) to measure.
SCENARIO_V_DESIRED = {"platoon": 35.0}  # [m/s]; the others keep the scenario's
STRING_T_FROM = {"platoon": 150.0}  # [s]; the others' gains are over the whole run
# with --world sumo, SUMO's models drive the followers through the SUMO world's controllers
SUMO_WORLD_MODELS = (
    ("SUMO ACC", dict(controller="sumo-acc")),
    ("SUMO CACC", dict(controller="sumo-cacc")),
)


@dataclass(frozen=True)
class PlatoonRow:
    """One platoon run as the tables show it: the string's gains, each follower's headway."""

    label: str
    source: str  # which world / how it was made
    string: dict[str, Any]  # as the `string` key of `inspect --json`
    vehicles: dict[str, dict[str, Any]]  # follower -> min_h_m, violations {count, first_t_s}
    end_reason: str
    end_detail: str = ""  # e.g. the collision: "f7 into f6 at 42.36 s"


def string_gains(
    names: list[str],
    speeds: list[np.ndarray],
    t: np.ndarray | None = None,
    t_from: float | None = None,
) -> dict[str, Any]:
    """The ``string`` summary of speeds sampled at common times (lead first), as a log's.

    :func:`bas_acc.analysis.platoon_log.string_of` on the speeds, as
    :func:`~bas_acc.analysis.platoon_log.string_summary` gives it for a log; with
    ``t_from`` only the samples at times ``t`` ≥ ``t_from``.
    """
    out: dict[str, Any] = {"tolerance": STRING_TOLERANCE}
    if t_from is not None:
        keep = np.asarray(t) >= t_from
        speeds = [np.asarray(v)[keep] for v in speeds]
        out["t_from"] = float(t_from)
    out.update(string_of(names, speeds))
    return out


def headway_of(t: np.ndarray, v: np.ndarray, D: np.ndarray, tau_d: float) -> dict[str, Any]:
    """One follower's ``min_h_m`` and its first violation (h = D − τ_d·v ≤ 0), from samples."""
    h = D - tau_d * v
    bad = np.flatnonzero(h <= 0)
    return {
        "min_h_m": float(h.min()),
        "violations": {
            "count": int(np.count_nonzero(np.diff((h <= 0).astype(int)) == 1) + (h[0] <= 0)),
            "first_t_s": float(t[bad[0]]) if bad.size else None,
        },
    }


def row_from_log(label: str, source: str, log: Any, t_from: float | None = None) -> PlatoonRow:
    """A platoon log's row: its summary's `string` and per-vehicle headway, how it ended.

    With ``t_from`` the string's gains are over the step times from then on.
    """
    s = summarize(log)
    string = s["string"] if t_from is None else string_summary(log, t_from=t_from)
    vehicles = {
        n: {"min_h_m": v["min_h_m"], "violations": v["violations"]}
        for n, v in s["vehicles"].items()
    }
    detail = ""
    for e in log.events:
        if e["kind"] == "collision":
            d = e.get("detail") or {}
            who = d.get("vehicle") or d.get("collider", "?")
            detail = f"{who} into {d.get('victim', '?')} at {e['t']:.2f} s"
            break
        if e["kind"] == "end" and s["end_reason"] not in ("duration", None):
            detail = f"at {e['t']:.2f} s"
    return PlatoonRow(label, source, string, vehicles, s["end_reason"], detail)


def platoon_options(world: str, n: int) -> dict[str, Any]:
    """How a world is asked for ``n`` controlled followers behind the scenario's lead."""
    if world == "analytic":
        return {"platoon": n}
    return {"ego": ",".join(f"f{i}" for i in range(1, n + 1))}  # the SUMO world (sumo-multi)


def run_platoon(
    folder: Path,
    world: str,
    scenario: str,
    label: str,
    opts: dict[str, Any],
    duration: float | None = None,
) -> PlatoonRow:
    """One of our controllers on every follower of ``scenario`` in ``world``."""
    extra = {} if duration is None else {"duration": duration}
    if opts.get("controller") == LINEAR_CTH:
        plugin_importable()
    if scenario in SCENARIO_V_DESIRED:
        extra["v_desired"] = SCENARIO_V_DESIRED[scenario]
    cfg = resolve_run_config(
        world=world, scenario=scenario, **platoon_options(world, PLATOON_N), **opts, **extra
    )
    name = f"{scenario}-{label.replace(' ', '-')}.mcap"
    out = run(cfg, out=folder / name)
    how = (
        f"analytic world, `--platoon {PLATOON_N}`"
        if world == "analytic"
        else f"{world} world, `--ego f1,…,f{PLATOON_N}`"
    )
    if "v_desired" in extra:
        how += f", `--v-desired {extra['v_desired']:g}`"
    return row_from_log(label, how, read_log(out.path), STRING_T_FROM.get(scenario))


def sumo_model_row(
    scenario: str, label: str, model: str, duration: float | None = None
) -> PlatoonRow:
    """SUMO's own ACC/CACC on every follower, driven by docs/sumo_platoon.py through libsumo."""
    from sumo_platoon import run_sumo_platoon

    r = run_sumo_platoon(
        scenario, model, duration=duration, v_desired=SCENARIO_V_DESIRED.get(scenario)
    )
    return row_from_sumo(label, r, STRING_T_FROM.get(scenario))


def row_from_sumo(label: str, r: Any, t_from: float | None = None) -> PlatoonRow:
    """A :class:`sumo_platoon.SumoPlatoon`'s row: the string's gains, each follower's headway."""
    import libsumo

    string = string_gains(list(r.names), list(r.speeds), r.t, t_from)
    vehicles = {
        n: headway_of(r.t, v, D, r.tau_d)
        for n, v, D in zip(r.names[1:], r.speeds[1:], r.gaps, strict=True)
    }
    detail = ""
    if r.collisions:
        t, a, b = r.collisions[0]
        detail = f"{a} into {b} at {t:.2f} s"
    version = libsumo.getVersion()[1].split()[-1]
    source = f'SUMO {version}, libsumo, `carFollowModel="{r.model}"` (docs/sumo_platoon.py)'
    if r.v_desired is not None:
        source += f', `maxSpeed="{r.v_desired:g}"`'
    return PlatoonRow(label, source, string, vehicles, r.end_reason, detail)


def _stable_cell(string: dict[str, Any]) -> str:
    """``yes``; ``no`` with the first pair whose gain is above 1 + tolerance; or why unjudged."""
    if string.get("stable") is None:
        return f"unjudged: {string.get('unjudged')}"
    if string["stable"]:
        return "yes"
    limit = 1.0 + STRING_TOLERANCE
    for p in string["pairs"]:
        for key, short in (("amplification_peak", "peak"), ("amplification_l2", "L2")):
            g = p[key]
            if g is None:  # the upstream car's speed did not vary at all (float-exactly)
                return f"no ({p['from']} → {p['to']}: {p['from']}'s speed constant)"
            if g > limit:
                return f"no ({p['from']} → {p['to']} {short} {g:.3f})"
    return "no"


def _window(string: dict[str, Any]) -> str:
    """Which samples the gains are over: ``t ≥ 100 s`` or ``whole run``."""
    t_from = string.get("t_from")
    return "whole run" if t_from is None else f"t ≥ {t_from:g} s"


def _h(h: float | None) -> str:
    """The headway h [m] to 2 decimals; a small nonzero one to 1 digit, so its sign shows."""
    if h is None:
        return "—"
    return f"{h:.0e}" if 0 < abs(h) < 0.005 else f"{h:.2f}"


def _names_span(names: list[str]) -> str:
    return (
        names[0]
        if len(names) == 1
        else f"{names[0]}–{names[-1]}"
        if len(names) == len(range(int(names[0][1:]), int(names[-1][1:]) + 1))
        else ", ".join(names)
    )


def headway_cell(row: PlatoonRow) -> str:
    """``all N`` when h > 0 for every follower throughout, else who failed, when, how it ended."""
    bad = [n for n, v in row.vehicles.items() if v["min_h_m"] is None or v["min_h_m"] <= 0]
    ended = "" if row.end_reason == "duration" else f"; run ended: {row.end_reason}"
    ended += f" ({row.end_detail})" if ended and row.end_detail else ""
    if not bad:
        return f"all {len(row.vehicles)}" + ended
    firsts = [
        (v["violations"]["first_t_s"], n)
        for n, v in row.vehicles.items()
        if n in bad and v["violations"]["first_t_s"] is not None
    ]
    first = f", first {min(firsts)[1]} at {min(firsts)[0]:.2f} s" if firsts else ""
    worst = min(bad, key=lambda n: row.vehicles[n]["min_h_m"])
    deepest = _h(row.vehicles[worst]["min_h_m"])
    return f"h ≤ 0 for {_names_span(bad)}{first}, deepest {worst} {deepest} m{ended}"


def platoon_rows(
    folder: Path,
    world: str = "analytic",
    scenarios=PLATOON_SCENARIOS,
    controllers=PLATOON_CONTROLLERS,
    models=SUMO_MODELS,
    duration: float | None = None,
) -> list[tuple[str, PlatoonRow]]:
    """Every (scenario, row) of table (a): our controllers in ``world``, SUMO's models.

    SUMO's models run through docs/sumo_platoon.py, or with ``world="sumo"`` through the
    SUMO world (its ``sumo-acc`` and ``sumo-cacc`` controllers on every follower).
    """
    rows = []
    for sc in scenarios:
        for label, opts in controllers:
            rows.append((sc, run_platoon(folder, world, sc, label, opts, duration)))
        if world == "sumo":
            for label, opts in SUMO_WORLD_MODELS:
                rows.append((sc, run_platoon(folder, world, sc, label, opts, duration)))
            continue
        for label, model in models:
            rows.append((sc, sumo_model_row(sc, label, model, duration)))
    return rows


def platoon_markdown(rows: list[tuple[str, PlatoonRow]]) -> str:
    """Table (a) as Markdown."""
    out = [
        f"| scenario | controller | made by | gains over | amplification peak "
        f"| amplification L2 | string stable (first pair > 1) | min h [m] (vehicle) "
        f"| min h f1 … f{PLATOON_N} [m] | h > 0 for every vehicle? |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for sc, r in rows:
        mins = {n: v["min_h_m"] for n, v in r.vehicles.items()}
        worst = min(mins, key=lambda n: mins[n])
        out.append(
            f"| {sc} | {r.label} | {r.source} | {_window(r.string)} "
            f"| {_fmt(r.string['amplification_peak'])} "
            f"| {_fmt(r.string['amplification_l2'])} | {_stable_cell(r.string)} "
            f"| {_h(mins[worst])} ({worst}) | {' / '.join(_h(m) for m in mins.values())} "
            f"| {headway_cell(r)} |"
        )
    return "\n".join(out)


def platoon_table(folder: Path, world: str = "analytic", duration: float | None = None) -> str:
    """Table (a): the 8-car platoon behind the sinusoidal and the braking lead."""
    return platoon_markdown(platoon_rows(folder, world, duration=duration))


# --- (c) an OpenACC-format replay ------------------------------------------------------

OPENACC_CONTROLLERS = PLATOON_CONTROLLERS
# (label, made by, the `bas-acc openacc` summary, our run's headway row or None: recorded)
OpenACCRow = tuple[str, str, dict[str, Any], PlatoonRow | None]
OPENACC_N = 5  # our followers behind the recorded lead (car 1)
OPENACC_H0 = 6.0  # [m] the followers start at h = 6 m, as in the platoon scenarios
OPENACC_V_D = 30.0  # [m/s] cruise setting (raised to 2 m/s above the lead's top speed)


def nearest(times: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The index of the sample in ``times`` (sorted) nearest to each of ``t``."""
    k = np.clip(np.searchsorted(times, t), 1, times.size - 1)
    return np.where(np.abs(times[k - 1] - t) <= np.abs(times[k] - t), k - 1, k)


def sampled(log: Any, t: np.ndarray) -> tuple[np.ndarray, list[np.ndarray], list[np.ndarray]]:
    """A platoon log's lead and follower speeds and gaps at its steps nearest to ``t`` [s].

    Only the times the run reached (a run that ended early is cut there). An OpenACC
    file's times, shifted from epoch seconds, miss the 10-Hz grid by up to ~1e-7 s.
    """
    from bas_acc.analysis.vehicles import log_vehicles

    names = log_vehicles(log).names
    lead = log.topics[f"/{names[0]}/lead/state"]
    t = t[t <= lead["t"][-1] + 1e-6]
    speeds = [lead["v"][nearest(lead["t"], t)]]
    gaps = []
    for n in names:
        ego, gap = log.topics[f"/{n}/ego/state"], log.topics[f"/{n}/acc/gap"]
        speeds.append(ego["v"][nearest(ego["t"], t)])
        gaps.append(gap["D"][nearest(gap["t"], t)])
    return t, speeds, gaps


def openacc_rows(
    folder: Path,
    path: Path,
    world: str = "analytic",
    controllers=OPENACC_CONTROLLERS,
    duration: float | None = None,
) -> list[OpenACCRow]:
    """(label, made by, `bas-acc openacc` summary, headway row) for the file and our platoons."""
    from bas_acc.analysis.platoon import summarize_openacc, summarize_platoon
    from bas_acc.datasets import read_openacc

    data = read_openacc(path)
    if duration is None:
        recorded = summarize_openacc(data)
    else:  # the recorded platoon over the same first seconds as our runs
        keep = data.t <= duration + 1e-9
        recorded = summarize_platoon(
            data.t[keep],
            [v[keep] for v in data.speeds],
            [s[keep] for s in data.spacings],
            data.vehicle_order,
        )
    rows: list[OpenACCRow] = [
        (f"recorded followers ({data.n_vehicles - 1})", "the file", recorded, None)
    ]
    lead = data.speed(1)
    v0 = float(lead[np.isfinite(lead)][0])
    tau = 1.8
    v_d = max(OPENACC_V_D, math.ceil(np.nanmax(lead)) + 2.0)
    extra = {} if duration is None else {"duration": duration}
    for label, opts in controllers:
        if opts.get("controller") == LINEAR_CTH:
            plugin_importable()
        cfg = resolve_run_config(
            world=world,
            lead=f"openacc(path={path}, vehicle=1)",
            v_desired=v_d,
            tau_d=tau,
            initial=(v0, v0, tau * v0 + OPENACC_H0),
            **platoon_options(world, OPENACC_N),
            **opts,
            **extra,
        )
        out = run(cfg, out=folder / f"openacc-{label.split()[0]}-{opts.get('gains', '')}.mcap")
        log = read_log(out.path)
        t, speeds, gaps = sampled(log, data.t[data.t <= cfg.duration + 1e-9])
        names = ("lead", *(f"f{i}" for i in range(1, len(gaps) + 1)))
        summary = summarize_platoon(t, speeds, gaps, names)
        how = f"{world} world, `--platoon {OPENACC_N}`, v_d = {v_d:g} m/s"
        rows.append((label, how, summary, row_from_log(label, how, log)))
    return rows


def openacc_markdown(rows: list[OpenACCRow]) -> str:
    """Table (c) as Markdown: one row per platoon, per follower values front to back."""
    out = [
        "| platoon | made by | amplification 1 → last, peak | L2 | std v per follower [m/s] "
        "| min spacing [m] | min time gap [s] | max decel [m/s²] "
        "| h > 0 (τ = 1.8 s) for every vehicle? |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for label, how, s, row in rows:
        safe = "— (recorded)" if row is None else headway_cell(row)

        def col(key: str, nd: int, f: list = s["followers"]) -> str:
            return " / ".join(_fmt(x[key], nd) for x in f)

        out.append(
            f"| {label} | {how} | {_fmt(s['string']['amplification_peak'])} "
            f"| {_fmt(s['string']['amplification_l2'])} | {col('speed_std_mps', 2)} "
            f"| {col('min_spacing_m', 1)} | {col('min_time_gap_s', 2)} "
            f"| {col('max_decel_mps2', 2)} | {safe} |"
        )
    return "\n".join(out)


def openacc_table(
    folder: Path, world: str = "analytic", file: Path | None = None, duration: float | None = None
) -> str:
    """Table (c): our 5-follower platoons behind an OpenACC file's lead, and its recorded ones."""
    if file is None:
        from openacc_synthetic import write_openacc

        file = write_openacc(folder / "synthetic-openacc.csv")
    return openacc_markdown(openacc_rows(folder, Path(file), world, duration=duration))


# --- the command line ------------------------------------------------------------------

TABLES = {
    "analytic": analytic_table,
    "sumo": sumo_table,
    "standards": standards_table,
    "platoon": platoon_table,
    "openacc": openacc_table,
}
PAGE_BLOCKS = ("platoon", "openacc")


def replace_block(text: str, name: str, table: str) -> str:
    """``text`` with the block between ``<!-- table:NAME -->`` and ``<!-- /table:NAME -->`` new."""
    begin, end = f"<!-- table:{name} -->", f"<!-- /table:{name} -->"
    if text.count(begin) != 1 or text.count(end) != 1 or text.index(begin) > text.index(end):
        raise ValueError(f"the page must hold {begin} … {end} once, in that order")
    head, rest = text.split(begin)
    return head + begin + "\n" + table + "\n" + end + rest.split(end, 1)[1]


def main(argv: list[str] | None = None) -> int:
    """``make_tables.py TABLE [--world W] [--file F.csv] [--duration S] [--page P]``."""
    p = argparse.ArgumentParser(prog="make_tables.py", description=__doc__.split("\n")[0])
    p.add_argument("table", nargs="?", default="analytic", choices=list(TABLES))
    p.add_argument("--world", default="analytic", help="platoon/openacc: the world of our runs")
    p.add_argument("--file", type=Path, help="openacc: a JRC OpenACC CSV (default: synthetic)")
    p.add_argument("--duration", type=float, help="platoon/openacc: shorter runs [s]")
    p.add_argument("--page", type=Path, help="write the table into this page's block")
    a = p.parse_args(argv)
    if a.duration is not None and not (math.isfinite(a.duration) and a.duration > 0):
        p.exit(2, f"error: --duration must be a finite number of seconds > 0, got {a.duration}\n")
    if a.file is not None and not a.file.is_file():
        p.exit(2, f"error: --file must be an OpenACC CSV file, got {a.file} (no such file)\n")
    if a.page is not None and (a.table not in PAGE_BLOCKS or not a.page.is_file()):
        p.exit(
            2,
            f"error: --page takes an existing page and a table of "
            f"{', '.join(PAGE_BLOCKS)}, got {a.page} for {a.table}\n",
        )
    from bas_acc.cosim.world import WORLDS

    if a.world not in WORLDS.names():
        p.exit(2, f"error: --world must be one of {', '.join(WORLDS.names())}, got {a.world!r}\n")
    kwargs: dict[str, Any] = {}
    if a.table in PAGE_BLOCKS:
        kwargs = {"world": a.world, "duration": a.duration}
        if a.table == "openacc":
            kwargs["file"] = a.file
    from bas_acc.errors import BasAccError

    with tempfile.TemporaryDirectory() as d:
        try:
            table = TABLES[a.table](Path(d), **kwargs)
        except BasAccError as e:
            p.exit(2, f"error: {e}\n")
    if a.page is None:
        print(table)
    else:
        a.page.write_text(replace_block(a.page.read_text(), a.table, table))
    return 0


if __name__ == "__main__":
    sys.exit(main())
