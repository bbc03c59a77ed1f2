"""The ``bas-acc`` command line.

Bad input prints one line on stderr and exits 2; ``--json`` prints exactly one
JSON object on stdout. Heavy imports happen inside the commands so that
``bas-acc --help`` stays fast.
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Annotated, Any

import typer

from bas_acc import interrupt
from bas_acc.cli.batch import batch_app
from bas_acc.cli.common import (
    one_line_errors,
    print_json,
    raise_if_stopped,
    run_app,
    run_output,
)
from bas_acc.cli.logs import check_cmd, export_cmd, inspect_cmd, layout_cmd, plot_cmd
from bas_acc.cli.openacc import openacc_cmd
from bas_acc.cli.options import with_controller_options
from bas_acc.cli.robustness import robustness_cmd
from bas_acc.cli.serve import serve_cmd, token_app
from bas_acc.cli.tables import summary_table
from bas_acc.errors import ConfigError, ConfigWarning
from bas_acc.plugins import stdout_to_stderr
from bas_acc.progress import LazyProgress

__all__ = ["app", "main"]

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    help="Adaptive cruise control co-simulation with barrier-state controllers, logged to MCAP.",
)


def _unlogged_summary(outcome: Any) -> dict[str, Any]:
    """What a run without a log can say past ``MAX_STEPS`` steps: how it ended, its events."""
    events = outcome.result.events
    starts = [
        e["t"] for e in events if e["kind"] == "violation" and e["detail"].get("state") == "start"
    ]
    total = sum(
        e["detail"].get("duration", 0.0)
        for e in events
        if e["kind"] == "violation" and e["detail"].get("state") in ("end", "open")
    )
    return {
        "duration_s": outcome.result.t_end,
        "end_reason": outcome.result.reason,
        "min_h_m": None,
        "min_time_headway_s": None,
        "violations": {
            "count": len(starts),
            "first_t_s": starts[0] if starts else None,
            "total_s": round(total, 9),
        },
        "collisions": sum(1 for e in events if e["kind"] == "collision"),
        "max_abs_z": None,
        "max_abs_accel_g": None,
        "config": outcome.config.to_dict(),
        "path": None,
    }


def _live_view(live: bool, port: int | None, speed: float | None, cfg: Any) -> Any:
    """``bas-acc run --live``'s started server (None without ``--live``); prints its address."""
    if not live:
        given = [f"--{n}" for n, v in (("port", port), ("speed", speed)) if v is not None]
        if given:
            verb = "apply" if len(given) > 1 else "applies"
            raise ConfigError(f"{' and '.join(given)} {verb} only with --live")
        return None
    if not cfg.record:
        raise ConfigError("--live streams the log as it is written: it cannot go with --no-record")
    from bas_acc.cosim.run import fixed_topics
    from bas_acc.log.live import DEFAULT_PORT, DEFAULT_SPEED, LiveView

    view = LiveView(
        port=DEFAULT_PORT if port is None else port,
        speed=DEFAULT_SPEED if speed is None else speed,
        omit=fixed_topics(cfg),  # the channels the log has, and only those
    ).start()
    typer.echo(
        f"live: {view.url} (in Foxglove: Open connection… → Foxglove WebSocket; "
        f"or open {view.app_url()})",
        err=True,
    )
    return view


@app.command()
@one_line_errors
@with_controller_options
def run(
    world: Annotated[
        str | None,
        typer.Option(
            help="a registered world (analytic, sumo, highway, a plugin's) or module:Class"
        ),
    ] = None,
    scenario: Annotated[
        str | None, typer.Option(help="scenario name (see `bas-acc scenarios`)")
    ] = None,
    sumo_config: Annotated[
        str | None, typer.Option(help="a .sumocfg instead of a scenario")
    ] = None,
    ego: Annotated[
        str | None,
        typer.Option(help="id of the follower vehicle; a,b,c (or 'all'): several, each controlled"),
    ] = None,
    penetration: Annotated[
        str | None,
        typer.Option(help="control this fraction [0, 1] of the scenario's vehicles (by the seed)"),
    ] = None,
    penetration_count: Annotated[
        str | None,
        typer.Option(help="control this many of the scenario's vehicles (chosen by the seed)"),
    ] = None,
    controller_by_vtype: Annotated[
        str | None,
        typer.Option(help="a controller per SUMO vType, e.g. 'ego_acc=pidb,human=idm'"),
    ] = None,
    controller: Annotated[
        str | None,
        typer.Option(help="a registered controller (bas-acc controllers) or package.module:Class"),
    ] = None,
    initial: Annotated[str | None, typer.Option(help="V_LEAD,V_EGO,GAP (analytic world)")] = None,
    platoon: Annotated[
        str | None,
        typer.Option(
            help="N controlled followers behind the lead, each at V_LEAD and GAP (analytic)"
        ),
    ] = None,
    lead: Annotated[
        str | None, typer.Option(help="lead profile, e.g. 'brake(v=30, decel=8)'")
    ] = None,
    scenario_file: Annotated[
        Path | None, typer.Option(help="an OpenSCENARIO 1.x file (.xosc), or alks:4.3.2 (shipped)")
    ] = None,
    param: Annotated[
        list[str] | None,
        typer.Option(help="NAME=VALUE: a ParameterDeclaration of the --scenario-file (repeatable)"),
    ] = None,
    v_desired: Annotated[float | None, typer.Option(help="desired speed v_d [m/s]")] = None,
    tau: Annotated[float | None, typer.Option(help="time headway τ_d [s]")] = None,
    disturbance: Annotated[
        list[str] | None, typer.Option(help="disturbance spec (repeatable)")
    ] = None,
    duration: Annotated[float | None, typer.Option(help="simulated time [s]")] = None,
    dt: Annotated[float | None, typer.Option(help="control period [s]")] = None,
    seed: Annotated[int | None, typer.Option(help="random seed")] = None,
    config: Annotated[Path | None, typer.Option(help="run.toml with any of these keys")] = None,
    out: Annotated[Path | None, typer.Option("-o", "--out", help="output .mcap path")] = None,
    record: Annotated[
        bool | None, typer.Option("--record/--no-record", help="write the MCAP log (default on)")
    ] = None,
    log_rate: Annotated[
        float | None,
        typer.Option(help="write the per-step topics at this rate [Hz] (dividing 1/dt)"),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON summary object")] = False,
    live: Annotated[
        bool, typer.Option("--live", help="stream the run to Foxglove (WebSocket) as it runs")
    ] = False,
    port: Annotated[
        int | None, typer.Option(help="--live: the WebSocket port (default 8765; 0: any free)")
    ] = None,
    speed: Annotated[
        float | None,
        typer.Option(help="--live: times real time (default 1; 0: as fast as it goes)"),
    ] = None,
    **options: Any,
) -> None:
    """Run one co-simulation and write its MCAP log (controller options: see each controller)."""
    from bas_acc.analysis import summarize

    with stdout_to_stderr(as_json):  # a plugin's print (its import too) is not --json's
        outcome, cfg, stop = _run(world=world, scenario_file=scenario_file, param=param,
                                  scenario=scenario, sumo_config=sumo_config, ego=ego,
                                  penetration=penetration, penetration_count=penetration_count,
                                  controller_by_vtype=controller_by_vtype, controller=controller,
                                  initial=initial, platoon=platoon, lead=lead,
                                  v_desired=v_desired, tau=tau, disturbance=disturbance,
                                  duration=duration, dt=dt, seed=seed, config=config, out=out,
                                  record=record, log_rate=log_rate, live=live, port=port,
                                  speed=speed, **options)  # fmt: skip
    log = outcome.summary_log()  # kept as the run went: the log is not read back
    if log is not None:
        summary = summarize(log)
        summary["path"] = None if outcome.path is None else str(outcome.path)
    else:  # a run without a log, longer than the columns keep
        summary = _unlogged_summary(outcome)
    summary["wall_s"] = round(outcome.result.wall_s, 4)
    if as_json:
        print_json(summary)
    else:
        rt = cfg.duration / outcome.result.wall_s if outcome.result.wall_s > 0 else float("inf")
        summary_table(
            summary,
            f"{cfg.world} · {cfg.scenario} · {cfg.controller} ({rt:.0f}× real time)",
        )
    raise_if_stopped(stop, outcome)  # exit 130/143 once the summary is out


def _run(
    *,
    world: str | None,
    scenario_file: Path | None,
    param: list[str] | None,
    scenario: str | None,
    sumo_config: str | None,
    ego: str | None,
    penetration: str | None,
    penetration_count: str | None,
    controller_by_vtype: str | None,
    controller: str | None,
    initial: str | None,
    platoon: str | None,
    lead: str | None,
    v_desired: float | None,
    tau: float | None,
    disturbance: list[str] | None,
    duration: float | None,
    dt: float | None,
    seed: int | None,
    config: Path | None,
    out: Path | None,
    record: bool | None,
    log_rate: float | None,
    live: bool,
    port: int | None,
    speed: float | None,
    **options: Any,
) -> tuple[Any, Any, Any]:
    """``bas-acc run`` up to its summary: the outcome, the configuration, the signal's stop."""
    from bas_acc.config import load_run_toml, resolve_run_config
    from bas_acc.cosim.run import run as run_one

    given: dict[str, Any] = load_run_toml(config) if config else {}
    if scenario_file is not None and world is None and "world" not in given:
        world = "openscenario"  # a .xosc file is run by the world that reads it
    cli = dict(
        world=world,
        scenario_file=str(scenario_file) if scenario_file else None,
        param=param or None,
        scenario=scenario,
        sumo_config=sumo_config,
        ego=ego,
        penetration=penetration,
        penetration_count=penetration_count,
        controller_by_vtype=controller_by_vtype,
        controller=controller,
        initial=initial,
        platoon=platoon,
        lead=lead,
        v_desired=v_desired,
        tau_d=tau,
        disturbances=tuple(disturbance) if disturbance else None,
        duration=duration,
        dt=dt,
        seed=seed,
        out=str(out) if out else None,
        record=record,
        log_rate=log_rate,
        **options,
    )
    given.update({k: v for k, v in cli.items() if v is not None})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConfigWarning)
        cfg = resolve_run_config(**given)
    for w in caught:
        typer.echo(f"warning: {w.message}", err=True)
    progress = LazyProgress(f"{cfg.scenario} · {cfg.controller}", unit="s simulated")
    path = run_output(cfg, config)  # checked before anything starts
    if live and cfg.controlled_count is not None:  # refused before the server starts
        raise ConfigError(
            f"--live does not stream several controlled vehicles yet, got {cfg.controlled_count}"
        )
    view = _live_view(live, port, speed, cfg)  # binds the port, so one in use fails here
    try:
        with interrupt.signals_deferred() as stop:  # SIGINT/SIGTERM end the run after a whole step
            outcome = run_one(
                cfg, out=path, progress=lambda t: progress.update(t, cfg.duration), live=view
            )
    finally:
        progress.close()
        if view is not None:
            view.stop()
    return outcome, cfg, stop


@app.command()
@one_line_errors
def gains(
    gains: Annotated[str, typer.Option(help="K1 | K2 | KP,KI,KD,KB")] = "K2",
    gamma: Annotated[float, typer.Option(help="barrier-state gain γ")] = 1.0,
    tau: Annotated[float, typer.Option(help="time headway τ_d [s]")] = 1.8,
    v_desired: Annotated[float, typer.Option(help="desired speed v_d [m/s]")] = 22.0,
    point: Annotated[str, typer.Option(help="linearization point: paper | cruise")] = "paper",
    drag_rate: Annotated[
        str, typer.Option(help="d/dt of f2·v² in the plant: exact (2·f2·v·v̇) | paper (f2·v·v̇)")
    ] = "exact",
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """Closed-loop eigenvalues of the linearized PIDB safety-embedded system."""
    from bas_acc.core import acc

    points = {"paper": acc.paper_point, "cruise": acc.cruise_point}
    if point not in points:
        raise ConfigError(f"point must be paper or cruise, got point={point!r}")
    if drag_rate not in ("exact", "paper"):
        raise ConfigError(f"drag-rate must be exact or paper, got drag_rate={drag_rate!r}")
    k = acc.parse_gains(gains)
    res = acc.pidb_eigenvalues(
        k,
        gamma=gamma,
        tau_d=tau,
        v_d=v_desired,
        point=points[point](tau, v_desired),
        drag_rate=drag_rate,
    )
    if as_json:
        print_json(res)
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"PIDB gains {list(res['gains'])}, γ = {res['gamma']:g}, point '{point}'")
    table.add_column("#")
    table.add_column("eigenvalue", justify="right")
    for i, (re_, im_) in enumerate(res["eigenvalues"], 1):
        table.add_row(str(i), f"{re_:.4f}" + (f" {im_:+.4f}j" if abs(im_) > 1e-12 else ""))
    Console().print(table)
    Console().print(f"linearization: {res['linearization']}")


@app.command()
@one_line_errors
def scenarios(
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """List the bundled SUMO scenarios."""
    from bas_acc.cosim.scenarios import list_scenarios

    items = list_scenarios()
    if as_json:
        print_json({"scenarios": [{"name": s.name, "description": s.description} for s in items]})
        return
    from rich.console import Console
    from rich.table import Table

    table = Table(title="scenarios")
    table.add_column("name")
    table.add_column("description")
    for s in items:
        table.add_row(s.name, s.description)
    Console().print(table)


@app.command()
@one_line_errors
def controllers(
    as_json: Annotated[bool, typer.Option("--json", help="print one JSON object")] = False,
) -> None:
    """List the registered controllers (entry-point group bas_acc.controllers) and their options."""
    from bas_acc.controllers import describe_controllers

    items = describe_controllers()
    if as_json:
        print_json({"controllers": items})
        return
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    table = Table(title="controllers")
    for column in ("name", "options", "description"):
        table.add_column(column)
    for item in items:
        options = ", ".join(
            f"{o['name']}={o['default']}" + (f" [{o['unit']}]" if o["unit"] else "")
            for o in item["options"]
        )
        table.add_row(item["name"], escape(options) or "—", escape(item["description"]))
    Console().print(table)


app.command("inspect")(inspect_cmd)
app.command("check")(check_cmd)
app.command("plot")(plot_cmd)
app.command("export")(export_cmd)
app.command("layout")(layout_cmd)
app.command("openacc")(openacc_cmd)
app.command("robustness")(robustness_cmd)
app.add_typer(batch_app, name="batch")
app.command("serve")(serve_cmd)
app.add_typer(token_app, name="token")


def main() -> None:
    """Entry point of the ``bas-acc`` console script."""
    run_app(app)


if __name__ == "__main__":
    main()
