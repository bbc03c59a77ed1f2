"""Regenerate the README's figures from real runs: `python docs/make_tables.py [analytic|sumo]`.

Prints Markdown tables; every number comes from a log read back with the reader.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from bas_acc.analysis import summarize
from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.log import read_log

CONTROLLERS = [
    ("PIDB K1", dict(controller="pidb", gains="K1")),
    ("PIDB K2", dict(controller="pidb", gains="K2")),
    ("PID K2 (no barrier)", dict(controller="pid", gains="K2")),
    ("CBF-QP", dict(controller="cbf-qp")),
    ("IDM", dict(controller="idm")),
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


if __name__ == "__main__":
    which = sys.argv[1] if len(sys.argv) > 1 else "analytic"
    with tempfile.TemporaryDirectory() as d:
        print(analytic_table(Path(d)) if which == "analytic" else sumo_table(Path(d)))
