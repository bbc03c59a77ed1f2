"""One run from a configuration: resolve it, build the parts, simulate, record.

:func:`bas_acc.config.resolve_run_config` (re-exported here) fills what the
user left unset from the scenario and checks everything; :func:`run` builds the
world, the controller and the recorder and calls
:func:`bas_acc.cosim.loop.simulate`. Every check happens before the first step.
Nothing here names a world: the world class (:func:`bas_acc.cosim.world.world_class`)
builds itself from the configuration and gives the log its attachments and metadata.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bas_acc.config import RunConfig, log_stride, resolve_run_config
from bas_acc.cosim.loop import RunResult, simulate, simulate_platoon
from bas_acc.errors import ConfigError, UnsafeInitialStateError

if TYPE_CHECKING:
    from bas_acc.log.live import LiveView
    from bas_acc.log.recorder import Recorder

__all__ = [
    "RunOutcome",
    "resolve_run_config",
    "build_controller",
    "build_world",
    "run",
    "default_log_path",
]


@dataclass
class RunOutcome:
    """A finished run: its configuration, how it ended, where its log is, its metrics inputs.

    ``columns`` holds what the summary reads, kept as the run went
    (:class:`~bas_acc.log.columns.StepColumns`); :meth:`summary_log` is the
    :class:`~bas_acc.log.Log` to summarize.
    """

    config: RunConfig
    result: RunResult
    path: Path | None
    columns: Any = None

    def summary_log(self) -> Any:
        """The :class:`~bas_acc.log.Log` to summarize: built from the columns, else read back.

        Read back (``read_log``) only when the columns overflowed
        (:data:`~bas_acc.log.columns.MAX_STEPS`); None then for a run without a log.
        """
        log = self.columns.log() if self.columns is not None else None
        if log is None and self.path is not None:
            from bas_acc.log import read_log

            log = read_log(self.path)
        return log


def build_controller(cfg: RunConfig) -> Any:
    """The controller named by the configuration, with its options and the run's v_d, τ_d."""
    from bas_acc.controllers import make_controller

    return make_controller(
        cfg.controller, v_d=cfg.v_desired, tau_d=cfg.tau_d, **cfg.controller_options
    )


def build_world(cfg: RunConfig, disturbance: Any = None) -> Any:
    """The world named by the configuration (its class's ``from_config``), not yet reset."""
    from bas_acc.cosim.world import world_class

    return world_class(cfg.world).from_config(cfg, disturbance)


def default_log_path(cfg: RunConfig, folder: str | Path = "logs") -> Path:
    """``logs/<time>-<scenario>-<controller>.mcap``."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    name = Path(cfg.sumo_config).stem if cfg.sumo_config else cfg.scenario or cfg.world
    return Path(folder) / f"{stamp}-{name}-{cfg.controller.replace(':', '.')}.mcap"


def _check_initial_state(cfg: RunConfig, world: Any) -> None:
    """The world's initial state must be safe (a simulator's is known only once it is reset)."""
    snap = world.observe()
    if snap.D is None:
        return
    v_f, D = snap.ego_v, snap.D
    h = D - cfg.tau_d * v_f
    if h <= 0:
        raise UnsafeInitialStateError(
            f"initial state must be safe (h = D - tau_d*v_f > 0), got h={h:.3f} m "
            f"with D={D:g} m, v_f={v_f:g} m/s, tau_d={cfg.tau_d:g} s"
        )


def _log_path(cfg: RunConfig, out: str | Path | None) -> Path | None:
    """The log's path (``out``, ``cfg.out``, the default), its folder made; None: no log."""
    if not cfg.record:
        return None
    path = Path(out or cfg.out or default_log_path(cfg))
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _recorder(path: Path, meta: dict[str, Any], world: Any, **options: Any) -> Recorder:
    """A :class:`~bas_acc.log.Recorder` of ``path`` with the world's attachments, not started.

    The caller starts it once it holds it, so that :func:`_finish` closes what a failed
    ``start()`` opened.
    """
    from bas_acc.log import Recorder

    return Recorder(path, meta, attachments=world.attachments(), **options)


def fixed_topics(cfg: RunConfig) -> tuple[str, ...]:
    """The per-step topics whose values ``cfg`` fixes, left out of its log (zeros)."""
    return () if cfg.disturbances else ("/disturbance",)


def _finish(recorder: Recorder | None, world: Any) -> None:
    """Finish the log (raises if it could not be written), then close the world anyway."""
    try:
        if recorder is not None:
            recorder.finish()
    finally:
        world.close()  # SUMO/highway temporary folders go, whatever happened


def run(
    cfg: RunConfig,
    *,
    out: str | Path | None = None,
    progress: Callable[[float], None] | None = None,
    live: LiveView | None = None,
) -> RunOutcome:
    """Run ``cfg``; its log goes to ``out``, else ``cfg.out``, else :func:`default_log_path`.

    ``live``, a started :class:`~bas_acc.log.live.LiveView`, streams the log's
    messages to Foxglove and paces the run (it needs ``cfg.record``; the caller stops it).
    """
    if live is not None and not cfg.record:
        raise ConfigError("a live view streams the log: it needs record=true, got record=false")
    many = cfg.controlled_count
    if many is not None:
        if live is not None:
            raise ConfigError(
                f"a live view does not stream several controlled vehicles yet, got {many}"
            )
        if cfg.log_rate is not None:
            raise ConfigError(
                f"log_rate is not yet supported with several controlled vehicles ({many}), "
                f"got log_rate={cfg.log_rate:g}"
            )
        return _run_platoon(cfg, many, out=out, progress=progress)
    controller = build_controller(cfg)
    disturbance = None
    if cfg.disturbances:
        from bas_acc.disturbances import make_disturbance

        disturbance = make_disturbance(cfg.disturbances, seed=cfg.seed, dt=cfg.dt)
    world = build_world(cfg, disturbance)
    recorder = None
    try:
        from bas_acc.log.columns import StepColumns

        first = world.reset(seed=cfg.seed)
        _check_initial_state(cfg, world)
        meta = cfg.to_dict()
        if disturbance is not None:
            meta["disturbances_resolved"] = disturbance.describe()
        meta.update(world.metadata())
        stride = log_stride(cfg)
        if stride > 1:
            meta["log_decimation"] = {"rate_hz": cfg.log_rate, "every_steps": stride}
        path = _log_path(cfg, out)
        columns = StepColumns(meta, path=path, omit=fixed_topics(cfg))  # the summary
        sink: Any = columns  # without a log; with one, the recorder keeps them
        if path is not None:
            from bas_acc.log.recorder import Decimated

            recorder = _recorder(
                path,
                meta,
                world,
                context=None if live is None else live.context,
                columns=columns,  # the recorder's step code keeps them
                omit=fixed_topics(cfg),
            )
            recorder.start()
            sink = recorder if stride == 1 else Decimated(recorder, stride)
            sink = sink if live is None else live.paced(sink)
        result = simulate(
            world,
            controller,
            duration=cfg.duration,
            tau_d=cfg.tau_d,
            recorder=sink,
            disturbance=disturbance,
            seed=cfg.seed,
            initial=first,
            follower_driven_by_world=bool(cfg.simulator_model),
            progress=progress,
        )
    finally:
        _finish(recorder, world)
    return RunOutcome(config=cfg, result=result, path=path, columns=columns)


def platoon_controllers(cfg: RunConfig, n: int, names: list[str] | None = None) -> list[Any]:
    """One controller instance per controlled vehicle, each with the run's options it declares.

    ``names`` default to ``cfg.controllers`` (one name: all of them).
    """
    from bas_acc.controllers import make_controller

    if names is None:
        names = list(cfg.controllers if len(cfg.controllers) == n else cfg.controllers * n)
    return [
        make_controller(name, v_d=cfg.v_desired, tau_d=cfg.tau_d, **cfg.controller_options_of(name))
        for name in names
    ]


def _run_platoon(
    cfg: RunConfig,
    n: int,
    *,
    out: str | Path | None,
    progress: Callable[[float], None] | None,
) -> RunOutcome:
    """:func:`run` for several controlled vehicles: one namespace ``/{vehicle}/...`` each.

    An analytic ``platoon`` (``f1`` … ``fN``), or a SUMO list of ``ego`` or a penetration
    (the SUMO ids); the ``run`` metadata lists them as ``vehicles``.
    """
    world = build_world(cfg)
    vehicles = getattr(world, "vehicles", None) if hasattr(world, "observe_vehicles") else None
    names = None
    if vehicles is not None:  # a world that controls several itself (SUMO)
        from bas_acc.cosim.sumo import vehicle_controllers

        names = vehicle_controllers(cfg, vehicles)
    controllers = platoon_controllers(cfg, n, names)
    driven = [bool(getattr(c, "simulator_model", "")) for c in controllers]
    recorder = None
    try:
        if vehicles is None:
            world.reset(seed=cfg.seed)
            _check_initial_state(cfg, world)
            vehicles = tuple(f"f{i}" for i in range(1, n + 1))
        path = _log_path(cfg, out)
        if path is not None:
            from bas_acc.log.scene import VEHICLE_LENGTH

            meta = cfg.to_dict()
            meta.update(world.metadata())
            meta["vehicle_length"] = VEHICLE_LENGTH
            meta["vehicles"] = list(vehicles)  # the namespaces, in string order
            if names is not None:
                meta["vehicle_controllers"] = dict(zip(vehicles, names, strict=True))
            recorder = _recorder(path, meta, world, vehicles=list(vehicles), omit=fixed_topics(cfg))
            recorder.start()
        result = simulate_platoon(
            world,
            controllers,
            duration=cfg.duration,
            tau_d=cfg.tau_d,
            recorder=recorder,
            seed=cfg.seed,
            driven_by_world=driven,
            progress=progress,
        )
    finally:
        _finish(recorder, world)
    return RunOutcome(config=cfg, result=result, path=path)
