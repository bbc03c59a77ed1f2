"""The ``bas-acc robustness`` command: an IS³ sweep over ‖d‖∞, hold time, seeds and controllers.

A plain typer function, registered in :mod:`bas_acc.cli` with
``app.command("robustness")(robustness_cmd)``. Bad input prints one line on
stderr and exits 2; ``--json`` prints exactly one JSON object on stdout.
Writes ``robustness.csv``, ``robustness.json`` and ``robustness.png`` into ``-o DIR``;
those paths and ``--plot`` are checked before the first run (never one of the
sweep's inputs). ``--workers N`` runs the one-run-loop seeds on the batch pool,
so SIGINT/SIGTERM stop the sweep within about a second with exit 130/143.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path
from typing import Annotated, Any

import typer

from bas_acc.cli.common import one_line_errors, print_json, run_inputs
from bas_acc.cli.options import with_controller_options
from bas_acc.progress import LazyProgress

__all__ = ["robustness_cmd"]


def _table(result: Any) -> None:
    from rich.console import Console
    from rich.table import Table

    cfg = result.config
    unit = "" if cfg.unit == "1" else f" [{cfg.unit}]"
    table = Table(title=f"robustness · {len(cfg.seeds)} seeds · {cfg.channel.value}")
    for col in ("controller", "hold [s]", f"‖d‖∞{unit}", "max |z|", "min h [m]", "violations",
                "diverged", "safe"):  # fmt: skip
        table.add_column(col, justify="left" if col == "controller" else "right")
    for r in result.rows:
        z = "—" if r.max_abs_z is None else f"{r.max_abs_z:.4g}"
        table.add_row(
            r.controller, f"{r.hold_s:g}", f"{r.amplitude:g}",
            z + (" (diverged)" if r.diverged else ""),
            "—" if r.min_h_m is None else f"{r.min_h_m:.3f}",
            f"{r.violations}/{r.n_seeds}", f"{r.diverged}/{r.n_seeds}", "yes" if r.safe else "no",
        )  # fmt: skip
    console = Console()
    console.print(table)
    alpha = Table(title="α_u: largest ‖d‖∞ up to which every seed stayed safe")
    for col in ("controller", "hold [s]", f"α_u{unit}", f"first unsafe{unit}"):
        alpha.add_column(col, justify="left" if col == "controller" else "right")
    for a in result.alpha_u:
        alpha.add_row(
            a["controller"], f"{a['hold_s']:g}",
            "none safe" if a["alpha_u"] is None else f"{a['alpha_u']:g}",
            "—" if a["first_unsafe"] is None else f"{a['first_unsafe']:g}",
        )  # fmt: skip
    console.print(alpha)
    for k, v in result.files.items():
        console.print(f"{k}: {v}")


def _outputs(folder: Path, plot: Path | None, inputs: list[Path]) -> dict[str, Path]:
    """The CSV, JSON and PNG paths, checked (and their folders made) before anything runs."""
    from bas_acc.errors import ConfigError
    from bas_acc.outputs import output_file, output_folder, same_file

    output_folder(folder, "-o")
    paths = {
        "csv": output_file(folder / "robustness.csv", "-o", inputs=inputs),
        "json": output_file(folder / "robustness.json", "-o", inputs=inputs),
        "png": output_file(plot or folder / "robustness.png", "--plot", inputs=inputs),
    }
    for kind in ("csv", "json"):
        if same_file(paths["png"], paths[kind]):
            raise ConfigError(
                f"--plot must not be the sweep's {kind.upper()}, got --plot='{paths['png']}'"
            )
    return paths


MAX_SWEEP_SEEDS = 100_000  # realizations per point: far past any convergence of max |z|


@one_line_errors
@with_controller_options
def robustness_cmd(
    amplitudes: Annotated[
        str, typer.Option(help="‖d‖∞ values A1,A2,... in --unit (default M·g on actuator)")
    ],
    seeds: Annotated[int, typer.Option(help="realizations per point: seeds SEED..SEED+N-1")],
    hold: Annotated[
        str, typer.Option(help="hold times S1,S2,... [s] of each draw (0: one per step)")
    ] = "0.01,0.1,1",
    controllers: Annotated[
        str,
        typer.Option(
            help="NAME[:GAINS],... of registered controllers (bas-acc controllers) "
            "or package.module:Class"
        ),
    ] = "pidb,pid,cbf-qp",
    channel: Annotated[
        str, typer.Option(help="actuator | actuator_force | sensor_D | sensor_v")
    ] = "actuator",
    shape: Annotated[
        str,
        typer.Option(
            help="uniform | gauss | a template like 'decaying(amp={amp}, hold={hold}, rate=0.1)'"
        ),  # fmt: skip
    ] = "uniform",
    unit: Annotated[
        str | None, typer.Option(help="unit of the amplitudes, e.g. M*g (actuator default) or 1")
    ] = None,
    world: Annotated[
        str, typer.Option(help="a registered world (analytic, sumo, highway, a plugin's)")
    ] = "analytic",
    scenario: Annotated[str | None, typer.Option(help="scenario name")] = None,
    sumo_config: Annotated[str | None, typer.Option(help="a .sumocfg instead")] = None,
    ego: Annotated[str | None, typer.Option(help="id of the follower vehicle")] = None,
    initial: Annotated[str | None, typer.Option(help="V_LEAD,V_EGO,GAP (analytic)")] = None,
    lead: Annotated[str | None, typer.Option(help="lead profile (analytic)")] = None,
    v_desired: Annotated[float | None, typer.Option(help="desired speed v_d [m/s]")] = None,
    tau: Annotated[float | None, typer.Option(help="time headway τ_d [s]")] = None,
    disturbance: Annotated[
        list[str] | None, typer.Option(help="extra disturbance in every run (repeatable)")
    ] = None,
    duration: Annotated[float | None, typer.Option(help="simulated time [s]")] = None,
    dt: Annotated[float | None, typer.Option(help="control period [s]")] = None,
    seed: Annotated[int | None, typer.Option(help="first seed")] = None,
    config: Annotated[Path | None, typer.Option(help="run.toml with run options")] = None,
    workers: Annotated[
        int, typer.Option(help="worker processes for the one-run-loop runs (the batch pool)")
    ] = 1,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="output folder (default logs/robustness-TIME)"),
    ] = None,
    plot: Annotated[Path | None, typer.Option(help="PNG path (default DIR/robustness.png)")] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="print the table as one JSON object")
    ] = False,
    **options: Any,
) -> None:
    """Sweep ‖d‖∞ × hold × seeds × controllers on the same realizations: max |z|, min h, α_u."""
    from bas_acc.config import MAX_SEED, MAX_WORKERS, load_run_toml, resolve_run_config
    from bas_acc.errors import ConfigError
    from bas_acc.interrupt import Interrupted, signals_deferred
    from bas_acc.plugins import stdout_to_stderr
    from bas_acc.robustness import (
        SweepConfig,
        parse_controllers,
        parse_floats,
        plot_sweep,
        run_sweep,
        write_csv,
        write_json,
    )

    if not 1 <= seeds <= MAX_SWEEP_SEEDS:
        raise ConfigError(
            f"seeds must be an integer in [1, {MAX_SWEEP_SEEDS}], got seeds={seeds!r}"
        )
    if not 1 <= workers <= MAX_WORKERS:
        raise ConfigError(
            f"workers must be an integer in [1, {MAX_WORKERS}], got workers={workers!r}"
        )
    with stdout_to_stderr(as_json):  # a plugin's print (its import too) is not --json's
        given: dict[str, Any] = load_run_toml(config) if config else {}
        cli = dict(world=world, scenario=scenario, sumo_config=sumo_config, ego=ego,
                   initial=initial, lead=lead, v_desired=v_desired, tau_d=tau, duration=duration,
                   dt=dt, seed=seed, disturbances=tuple(disturbance) if disturbance else None,
                   **options)  # fmt: skip
        given.update({k: v for k, v in cli.items() if v is not None})
        base = resolve_run_config(**given, record=False)
        if base.seed + seeds - 1 > MAX_SEED:
            raise ConfigError(
                f"seed + seeds - 1 must be at most {MAX_SEED}, got seed={base.seed}, seeds={seeds}"
            )
        sweep = SweepConfig(
            base=base,
            amplitudes=parse_floats(amplitudes, "amplitudes"),
            seeds=tuple(range(base.seed, base.seed + seeds)),
            controllers=parse_controllers(controllers, base.option("gains") or "K2"),
            holds=parse_floats(hold, "hold"),
            channel=channel,  # type: ignore[arg-type]
            shape=shape,
            unit=unit,
        )
        folder = out or Path("logs") / f"robustness-{_dt.datetime.now():%Y%m%d-%H%M%S}"
        paths = _outputs(folder, plot, run_inputs(base, config))  # a run's input files
        progress = LazyProgress("robustness", unit="runs", after_s=1.0)
        try:
            result = run_sweep(sweep, workers=workers, progress=progress.update)
        except Interrupted as exc:
            exc.detail = f"{exc.detail} (nothing written)".lstrip()
            raise
        finally:
            progress.close()
        result.files = {k: str(paths[k]) for k in ("csv", "png", "json")}
        with signals_deferred() as stop:  # a signal now waits for the files to be whole
            write_csv(result, paths["csv"])
            plot_sweep(result, paths["png"])
            write_json(result, paths["json"])
    if as_json:
        print_json(result.to_dict())
    else:
        _table(result)
    if stop.signum is not None:
        raise Interrupted(stop.signum, f"after the sweep (its files are written: {folder})")
