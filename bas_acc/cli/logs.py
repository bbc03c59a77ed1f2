"""The log commands of ``bas-acc``: inspect, check, plot, export, layout.

Plain functions with typer annotations, registered on the app in
:mod:`bas_acc.cli` (``app.command("inspect")(inspect_cmd)``). Like every
command, bad input prints one line on stderr and exits 2; ``check`` exits 0
only for logs it can certify, 1 when a log violates the headway, 2 when a log
cannot be read or judged. A log is untrusted input: an unexpected exception
while reading or judging one is also one line and exit 2, never a traceback.
Heavy imports happen inside the commands.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any

import typer

from bas_acc.cli.common import one_line_errors, print_json, untrusted

__all__ = ["inspect_cmd", "check_cmd", "plot_cmd", "export_cmd", "layout_cmd", "LOG_COMMANDS"]


def _warn(log: Any) -> None:
    for w in log.warnings:
        typer.echo(f"warning: {w}", err=True)


def _read(path: Path) -> Any:
    from bas_acc.analysis.summary import read_judged_log

    log = read_judged_log(path)
    _warn(log)
    return log


def _standards_table(summary: dict[str, Any]) -> Any:
    """The rich table of TTC, TET/TIT, DRAC and the ISO 15622 envelope of ``inspect``."""
    from rich.table import Table

    def fmt(x: Any, unit: str, nd: int = 3) -> str:
        return "—" if x is None else f"{x:.{nd}f} {unit}"

    iso = summary["iso15622"]
    if iso["ok"]:
        verdict = "inside"
    else:
        verdict = (
            f"left at t={iso['t_s']:.2f} s: {iso['quantity']} {iso['value']:.3g} {iso['unit']} "
            f"(limit {iso['limit']:.3g}, by {iso['by']:.3g})"
        )
    star = summary["ttc_star_s"]
    ttc = summary["min_ttc_s"]
    table = Table(title="standards", show_header=False)
    table.add_column("metric")
    table.add_column("value", justify="right")
    for key, value in (
        ("min TTC", "∞ (never closing in)" if ttc is None else fmt(ttc, "s", 2)),
        (f"TET (TTC* = {star:g} s)", fmt(summary["tet_s"], "s", 2)),
        (f"TIT (TTC* = {star:g} s)", fmt(summary["tit_s2"], "s²", 2)),
        ("max DRAC", fmt(summary["max_drac_mps2"], "m/s²", 2)),
        ("ISO 15622", verdict),
        ("max deceleration (2 s mean)", fmt(iso["max_decel_mps2"], "m/s²", 2)),
        ("max acceleration", fmt(iso["max_accel_mps2"], "m/s²", 2)),
        ("max |jerk| (1 s mean)", fmt(iso["max_jerk_mps3"], "m/s³", 2)),
        ("min time gap", fmt(iso["min_time_gap_s"], "s", 2)),
    ):
        table.add_row(key, value)
    return table


@one_line_errors
@untrusted
def inspect_cmd(
    path: Annotated[Path, typer.Argument(help="an MCAP log", show_default=False)],
    tau: Annotated[
        float | None, typer.Option(help="judge with this time headway τ [s] (default: the run's)")
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
    ttc_star: Annotated[
        float, typer.Option(help="TTC* [s] of TET and TIT (Minderhoud & Bovy 2001)")
    ] = 3.0,
    iso_limit: Annotated[
        list[str] | None,
        typer.Option(help="change an ISO 15622 limit, NAME=VALUE (repeatable; see README)"),
    ] = None,
) -> None:
    """Summarize one log: headway, violations, collisions, TTC, ISO 15622, configuration."""
    from bas_acc.analysis.headway import check_options
    from bas_acc.analysis.standards import check_ttc_star, parse_iso_limits
    from bas_acc.analysis.summary import inspect_log

    check_options(tau)
    check_ttc_star(ttc_star)
    limits = parse_iso_limits(iso_limit)
    summary, log = inspect_log(path, tau_d=tau, ttc_star=ttc_star, iso15622=limits)
    _warn(log)
    if as_json:
        print_json(summary)
        return
    from rich.console import Console
    from rich.table import Table

    from bas_acc.cli.tables import summary_table

    summary_table(summary, f"{path.name} (τ = {summary['tau_d_s']:g} s)")
    console = Console()
    if "platoon" in summary:
        for table in _platoon_tables(summary):
            console.print(table)
    else:
        console.print(_standards_table(summary))
    verdict = Table(title="check", show_header=False)
    verdict.add_column("key")
    verdict.add_column("value")
    verdict.add_row("verdict", summary["verdict"].upper())
    for reason in summary["unjudgeable_reasons"]:
        verdict.add_row("unjudgeable", reason)
    console.print(verdict)
    topics = Table(title="topics", show_header=True)
    topics.add_column("topic")
    topics.add_column("messages", justify="right")
    for name, count in sorted(summary["topics"].items()):
        topics.add_row(name, str(count))
    console.print(topics)
    config = summary.get("config") or {}
    if config:
        table = Table(title="configuration", show_header=False)
        table.add_column("key")
        table.add_column("value")
        for key, value in config.items():
            text = value if isinstance(value, str) else json.dumps(value, default=str)
            table.add_row(str(key), text)
        console.print(table)
    else:
        console.print("configuration: — (the log has no run metadata)")


def _platoon_tables(summary: dict[str, Any]) -> list[Any]:
    """A platoon log's per-vehicle table and its string table (``inspect``)."""
    from rich.table import Table

    def fmt(x: Any, nd: int = 3) -> str:
        return "—" if x is None else (f"{x:.{nd}f}" if isinstance(x, float) else str(x))

    per = Table(title="vehicles")
    for col in ("vehicle", "min h [m]", "min time headway [s]", "violations", "max |z|",
                "max |a|/g", "min TTC [s]", "final speed [m/s]"):  # fmt: skip
        per.add_column(col, justify="left" if col == "vehicle" else "right")
    for name, s in summary["vehicles"].items():
        per.add_row(name, fmt(s["min_h_m"]), fmt(s["min_time_headway_s"]),
                    str(s["violations"]["count"]), fmt(s["max_abs_z"], 4),
                    fmt(s["max_abs_accel_g"]), fmt(s.get("min_ttc_s")),
                    fmt(s["final_speed_mps"], 2))  # fmt: skip
    string = summary["string"]
    stable = string["stable"]
    title = "string (stable: " + ("—" if stable is None else ("yes" if stable else "NO")) + ")"
    st = Table(title=title)
    for col in ("from", "to", "amplification_peak", "amplification_l2"):
        st.add_column(col, justify="right")
    first, last = string.get("first", "lead"), str(string.get("last", "—"))
    st.add_row(first, last, fmt(string["amplification_peak"], 4),
               fmt(string["amplification_l2"], 4))  # fmt: skip
    for p in string["pairs"]:
        st.add_row(p["from"], p["to"], fmt(p["amplification_peak"], 4),
                   fmt(p["amplification_l2"], 4))  # fmt: skip
    if string.get("unjudged"):
        st.caption = f"not judged: {string['unjudged']}"
    else:
        st.caption = f"stable: every pair gain <= 1 + {string['tolerance']:g}"
    return [per, st]


@one_line_errors
def check_cmd(
    paths: Annotated[list[Path], typer.Argument(help="MCAP logs", show_default=False)],
    tau: Annotated[
        float | None, typer.Option(help="time headway τ [s] (default: each run's own)")
    ] = None,
    min_gap: Annotated[
        float | None, typer.Option(help="also count a gap D < MIN_GAP [m] as a violation")
    ] = None,
    grace: Annotated[
        float,
        typer.Option(help="ignore a violation starting at a lead change and shorter than S [s]"),
    ] = 0.0,
    junit: Annotated[
        Path | None, typer.Option(help="write a JUnit XML report, one testcase per log")
    ] = None,
    iso15622: Annotated[
        bool, typer.Option("--iso15622", help="also fail a run that leaves the ISO 15622 envelope")
    ] = False,
    min_ttc: Annotated[
        float | None, typer.Option(help="also fail a run whose time to collision drops below S [s]")
    ] = None,
    iso_limit: Annotated[
        list[str] | None,
        typer.Option(help="change an ISO 15622 limit, NAME=VALUE (repeatable; implies --iso15622)"),
    ] = None,
    string_stable: Annotated[
        bool,
        typer.Option(
            "--string-stable", help="also fail a run whose string amplifies the lead's disturbance"
        ),
    ] = False,
    as_json: Annotated[
        bool, typer.Option("--json", help="print one JSON object: each log's verdict and reasons")
    ] = False,
) -> None:
    """Check logs for headway violations: exit 0 all certified, 1 a violation, 2 bad or unjudged."""
    from bas_acc.analysis import write_junit
    from bas_acc.analysis.headway import EXIT_CODES, check_options, verdict_object
    from bas_acc.analysis.standards import check_min_ttc, parse_iso_limits
    from bas_acc.outputs import output_file

    check_options(tau, min_gap, grace)
    if min_ttc is not None:
        check_min_ttc(min_ttc)
    limits = parse_iso_limits(iso_limit) if (iso15622 or iso_limit) else None
    standards = {"iso15622": limits, "min_ttc": min_ttc, "string_stable": string_stable}
    if junit is not None:
        output_file(junit, "junit", inputs=paths)
    results: list[tuple[Any, float]] = []
    code = 0
    for path in paths:
        t0 = time.perf_counter()
        result, log_code = _check_one(path, tau, min_gap, grace, quiet=as_json, **standards)
        code = max(code, log_code)
        results.append((result, time.perf_counter() - t0))
    if junit is not None:
        write_junit(results, junit)
    if as_json:
        verdict = {v: k for k, v in EXIT_CODES.items()}[code]
        logs = [verdict_object(result) for result, _ in results]
        print_json({"verdict": verdict, "exit_code": code, "logs": logs})
    raise typer.Exit(code)


def _check_one(
    path: Path,
    tau: float | None,
    min_gap: float | None,
    grace: float,
    *,
    quiet: bool = False,
    **standards: Any,
) -> tuple[Any, int]:
    """Judge one log (:func:`bas_acc.analysis.check_file`) and print what it found.

    The reader's warnings go to stderr, then the verdict line to stdout (``PASS``,
    ``FAIL``, ``UNJUDGED``; none with ``quiet``, ``--json`` prints them all at the end);
    a log that cannot be read or judged is one ``error: …`` line on stderr.
    """
    from bas_acc.analysis import BadLog, check_file

    result, log, code = check_file(path, tau, min_gap=min_gap, grace=grace, **standards)
    if isinstance(result, BadLog):
        typer.echo(f"error: {result.message}", err=True)
    else:
        _warn(log)
        if not quiet:
            typer.echo(result.line())
    return result, code


_VEHICLE_HELP = "one vehicle of a platoon log (f3, or its SUMO id), the single-follower way"


@one_line_errors
@untrusted
def plot_cmd(
    paths: Annotated[list[Path], typer.Argument(help="MCAP logs, overlaid", show_default=False)],
    out: Annotated[Path, typer.Option("-o", "--out", help="picture (.png, .pdf, .svg)")],
    tau: Annotated[
        float | None, typer.Option(help="time headway τ [s] (default: each run's own)")
    ] = None,
    vehicle: Annotated[str | None, typer.Option(help=_VEHICLE_HELP)] = None,
) -> None:
    """Plot speeds, gap, h and z, and acceleration of runs; a platoon's speed along the string."""
    from bas_acc.analysis import plot_logs
    from bas_acc.analysis.headway import check_options
    from bas_acc.analysis.plot import check_plot_path

    check_options(tau)
    _check_vehicle(vehicle)
    check_plot_path(out, paths)
    logs = [_read(path) for path in paths]
    plot_logs(logs, out, tau_d=tau, vehicle=vehicle)
    typer.echo(str(out))


def _check_vehicle(vehicle: str | None) -> None:
    """``--vehicle``: a non-empty name (whether the log has it is judged once it is read)."""
    from bas_acc.errors import ConfigError

    if vehicle is not None and (not vehicle.strip() or vehicle != vehicle.strip()):
        raise ConfigError(f"vehicle must be a vehicle name such as f3, got vehicle={vehicle!r}")


@one_line_errors
@untrusted
def export_cmd(
    path: Annotated[Path, typer.Argument(help="an MCAP log", show_default=False)],
    out: Annotated[Path, typer.Option("-o", "--out", help="table file; events go next to it")],
    format: Annotated[
        str | None, typer.Option("--format", help="csv | parquet (default: from OUT's suffix)")
    ] = None,
    vehicle: Annotated[str | None, typer.Option(help=_VEHICLE_HELP)] = None,
) -> None:
    """Export a log as a table, one row per control step (and vehicle), plus its events table."""
    from bas_acc.analysis import export_log
    from bas_acc.analysis.export import export_paths

    _check_vehicle(vehicle)
    export_paths(out, format, inputs=[path])
    log = _read(path)
    for written in export_log(log, out, format, vehicle=vehicle):
        typer.echo(str(written))


@one_line_errors
@untrusted
def layout_cmd(
    path: Annotated[Path, typer.Argument(help="an MCAP log", show_default=False)],
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="layout JSON (default: LOG's name with .layout.json)"),
    ] = None,
) -> None:
    """Write the Foxglove layout of a log: per-vehicle panels for a platoon, on its topics."""
    from bas_acc.analysis.layout import layout_path, log_layout, write_layout
    from bas_acc.outputs import output_file

    target = layout_path(path) if out is None else out
    if out is None:  # a name of ours: never over an existing file
        output_file(target, "out", inputs=[path], named=False, why=" (the default beside LOG)")
    else:
        output_file(target, "out", inputs=[path])
    log = _read(path)
    typer.echo(str(write_layout(log_layout(log), target, inputs=[path])))


LOG_COMMANDS: dict[str, Callable[..., Any]] = {
    "inspect": inspect_cmd,
    "check": check_cmd,
    "plot": plot_cmd,
    "export": export_cmd,
    "layout": layout_cmd,
}
