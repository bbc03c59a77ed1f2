"""One run from a configuration: resolve it, build the parts, simulate, record.

:func:`bas_acc.config.resolve_run_config` (re-exported here) fills what the
user left unset from the scenario and checks everything; :func:`run` builds the
world, the controller and the recorder and calls
:func:`bas_acc.cosim.loop.simulate`. Every check happens before the first step.
Nothing here names a world: the world class (:func:`bas_acc.cosim.world.world_class`)
builds itself from the configuration and gives the log its attachments and metadata.

The controller and the world are plugins: each call into them is guarded
(:func:`bas_acc.plugins.plugin_call`, and the loop's own guard), so what one does
wrong is one :class:`~bas_acc.plugins.PluginError` line and a log that ends with
``error``; a step that does not return after a signal is stopped by
:mod:`bas_acc.interrupt`'s watchdog, which closes the log (:func:`_abandon`).
"""

from __future__ import annotations

import datetime as _dt
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bas_acc.config import RunConfig, log_stride, resolve_run_config
from bas_acc.cosim.loop import RunResult, simulate, simulate_platoon, stuck_at
from bas_acc.errors import ConfigError, UnsafeInitialStateError
from bas_acc.interrupt import Interrupted, on_abandon, signal_name
from bas_acc.plugins import failure, plugin_call, plugin_name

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
    return _make_controller(cfg.controller, v_d=cfg.v_desired, tau_d=cfg.tau_d,
                            **cfg.controller_options)  # fmt: skip


def _make_controller(name: str, **options: Any) -> Any:
    """:func:`~bas_acc.controllers.make_controller`, its constructor guarded as a plugin call."""
    from bas_acc.controllers import CONTROLLERS, make_controller

    return plugin_call(CONTROLLERS.load(name), "constructor", make_controller, name, **options)


def build_world(cfg: RunConfig, disturbance: Any = None) -> Any:
    """The world named by the configuration (its class's ``from_config``), not yet reset."""
    from bas_acc.cosim.world import world_class

    cls = world_class(cfg.world)
    world = plugin_call(cls, "from_config", cls.from_config, cfg, disturbance)
    if world is None:
        raise failure(cls, "from_config", "returned None, expected the world")
    return world


def default_log_path(cfg: RunConfig, folder: str | Path = "logs") -> Path:
    """``logs/<time>-<scenario>-<controller>.mcap``."""
    stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S-%f")
    name = Path(cfg.sumo_config).stem if cfg.sumo_config else cfg.scenario or cfg.world
    return Path(folder) / f"{stamp}-{name}-{cfg.controller.replace(':', '.')}.mcap"


def _check_initial_state(cfg: RunConfig, world: Any) -> None:
    """The world's initial state must be safe (a simulator's is known only once it is reset)."""
    snap = plugin_call(world, "observe", world.observe)
    if getattr(snap, "D", None) is None:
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

    attachments = plugin_call(world, "attachments", world.attachments)
    return Recorder(path, meta, attachments=attachments, **options)


def _metadata(world: Any) -> dict[str, Any]:
    """What the world adds to the ``run`` metadata (a plugin's: a mapping, checked)."""
    meta = plugin_call(world, "metadata", world.metadata)
    if not isinstance(meta, dict):
        raise failure(world, "metadata", f"returned {type(meta).__name__}, expected a dict")
    return meta


def fixed_topics(cfg: RunConfig) -> tuple[str, ...]:
    """The per-step topics whose values ``cfg`` fixes, left out of its log (zeros)."""
    return () if cfg.disturbances else ("/disturbance",)


def _finish(recorder: Recorder | None, world: Any, closing: threading.Lock) -> None:
    """Finish the log (raises if it could not be written), then close the world anyway.

    Under ``closing``, which the watchdog's :func:`_abandon` takes for good.
    """
    with closing:
        try:
            if recorder is not None:
                recorder.finish()
        finally:
            plugin_call(world, "close", world.close)  # temporary folders go, whatever happened


@contextmanager
def _guarded(recorder: Any, world: Any, closing: threading.Lock, vehicles: int | None = None,
             ) -> Iterator[None]:  # fmt: skip
    """Within: a stuck step is abandoned cleanly (:func:`_abandon`); an Interrupted says where."""

    def abandon(signum: int, frame: Any) -> str | None:
        return _abandon(signum, frame, recorder, world, closing, vehicles)

    try:
        with on_abandon(abandon):
            yield
    except Interrupted as exc:
        path = getattr(recorder, "path", None) if recorder is not None else None
        if path is not None and not isinstance(path, str | Path):
            path = None
        if path is not None:
            exc.detail = f"{exc.detail}; the log ends there: {path}".lstrip("; ")
        raise


def _abandon(
    signum: int,
    frame: Any,
    recorder: Any,
    world: Any,
    closing: threading.Lock,
    vehicles: int | None,
) -> str | None:
    """The watchdog's last act for a run whose step did not return: end its log, close its world.

    Runs in the watchdog's thread. Only while the main thread is inside a plugin call
    (the loop's ``doing``), so that the recorder is not written from two threads; the
    lock is kept, so the main thread cannot finish the log as well. The world is
    closed only when the plugin stuck is not the world itself (then its temporary
    folders stay).
    """
    where = stuck_at(frame)
    if where is None or where[2] is None or not closing.acquire(timeout=1.0):
        return None  # not in a plugin (the recorder, a clean-up): leave it to the main thread
    t, step, (stuck, call) = where
    said = f"{plugin_name(stuck)} {call} did not return"
    if recorder is not None:
        end: dict[str, Any] = {"reason": "interrupted", "steps": step}
        if vehicles is not None:
            end["vehicles"] = vehicles
        end["signal"] = signal_name(signum)
        try:
            recorder.event(0.0 if t is None else t, "end", end)
            recorder.finish()
            said += f"; the log ends at t={t or 0.0:.2f} s: {recorder.path}"
        except Exception:  # noqa: BLE001 - nothing more can be done for the log
            said += "; the log could not be closed"
    if stuck is not world:
        closer = threading.Thread(target=world.close, daemon=True)
        closer.start()
        closer.join(2.0)
    return said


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
    closing = threading.Lock()
    try:
        from bas_acc.log.columns import StepColumns

        first = plugin_call(world, "reset", world.reset, seed=cfg.seed)
        _check_initial_state(cfg, world)
        meta = cfg.to_dict()
        if disturbance is not None:
            meta["disturbances_resolved"] = disturbance.describe()
        meta.update(_metadata(world))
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
        with _guarded(recorder, world, closing):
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
        _finish(recorder, world, closing)
    return RunOutcome(config=cfg, result=result, path=path, columns=columns)


def platoon_controllers(cfg: RunConfig, n: int, names: list[str] | None = None) -> list[Any]:
    """One controller instance per controlled vehicle, each with the run's options it declares.

    ``names`` default to ``cfg.controllers`` (one name: all of them).
    """
    if names is None:
        names = list(cfg.controllers if len(cfg.controllers) == n else cfg.controllers * n)
    return [
        _make_controller(name, v_d=cfg.v_desired, tau_d=cfg.tau_d,
                         **cfg.controller_options_of(name))
        for name in names
    ]  # fmt: skip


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
        from bas_acc.cosim.sumo.options import vehicle_controllers

        names = vehicle_controllers(cfg, vehicles)
    controllers = platoon_controllers(cfg, n, names)
    driven = [bool(getattr(c, "simulator_model", "")) for c in controllers]
    recorder = None
    closing = threading.Lock()
    try:
        if vehicles is None:
            plugin_call(world, "reset", world.reset, seed=cfg.seed)
            _check_initial_state(cfg, world)
            vehicles = tuple(f"f{i}" for i in range(1, n + 1))
        path = _log_path(cfg, out)
        if path is not None:
            from bas_acc.log.scene import VEHICLE_LENGTH

            meta = cfg.to_dict()
            meta.update(_metadata(world))
            meta["vehicle_length"] = VEHICLE_LENGTH
            meta["vehicles"] = list(vehicles)  # the namespaces, in string order
            if names is not None:
                meta["vehicle_controllers"] = dict(zip(vehicles, names, strict=True))
            recorder = _recorder(path, meta, world, vehicles=list(vehicles), omit=fixed_topics(cfg))
            recorder.start()
        with _guarded(recorder, world, closing, n):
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
        _finish(recorder, world, closing)
    return RunOutcome(config=cfg, result=result, path=path)
