"""Headway checks for your own tests, checkers for plugins, and the ``acc_run`` pytest fixture.

This module is a pytest plugin (entry point ``bas_acc``), so with bas_acc
installed a test can ask for ``acc_run`` without any import::

    from bas_acc.testing import assert_no_headway_violation

    def test_pidb_keeps_its_distance(acc_run):
        log = acc_run(controller="pidb", gains="K2", duration=30)
        assert_no_headway_violation(log)

A plugin's own test suite runs :func:`check_controller` or :func:`check_world` on its
class, as Gymnasium's ``check_env`` runs on an environment: each raises the error a run
would end with, naming the plugin and the rule it breaks, and warns of what it
cannot judge. bas_acc's own contract tests run them on every registered plugin.
"""

from __future__ import annotations

import json
import math
import os
import re
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest

from bas_acc.analysis.headway import check_headway

__all__ = [
    "assert_no_headway_violation",
    # plugin checkers
    "check_controller",
    "check_world",
    # the pytest fixture
    "acc_run",
    "AccRun",
]

AccRun = Callable[..., Any]  # acc_run(**run options) -> bas_acc.log.Log


def assert_no_headway_violation(
    path_or_log: str | os.PathLike[str] | Any,
    tau: float | None = None,
    grace: float = 0.0,
    *,
    min_gap: float | None = None,
) -> None:
    """Raise :class:`AssertionError` unless ``bas-acc check`` would certify the log.

    That is, it has no headway violation ``h = D − τ·v_f ≤ 0`` and it can be
    judged: complete, ran its configured duration or ended for a stated
    reason, finite h at every gap step (see :mod:`bas_acc.analysis.judgeable`).
    ``path_or_log`` is an MCAP path or a :class:`bas_acc.log.Log`. ``tau`` [s]
    defaults to the run's own τ_d (1.8 s if the log has no configuration);
    ``grace`` [s] and ``min_gap`` [m] are those of ``bas-acc check``. The
    message says when, for how long and how deep: ``headway violated at
    t=12.34 s for 2.10 s, min h=-3.21 m (D=…, v=… at t=…, tau=1.8 s) in pid.mcap``,
    or why the log cannot be certified: ``cannot certify pid.mcap: truncated at …``.
    A log that cannot be read raises :class:`bas_acc.errors.LogError`.
    """
    if isinstance(path_or_log, (str, os.PathLike)):
        from bas_acc.log import read_log

        log = read_log(path_or_log)
    else:
        log = path_or_log
    result = check_headway(log, tau, min_gap=min_gap, grace=grace)
    if not result.passed:
        raise AssertionError(result.message())


_CHECK_DT = 0.01  # [s] the checkers' step
_CHECK_S = 10.0  # [s] how long check_controller runs the controller in the analytic world


def _json_text(value: Any) -> str | None:
    """Why ``value`` cannot be written to a log as JSON (None: it can)."""
    try:
        json.dumps(value, allow_nan=False)
    except (TypeError, ValueError) as exc:
        return str(exc)
    return None


def _number_or_none(x: object) -> bool:
    return x is None or (isinstance(x, (int, float)) and not isinstance(x, bool))


class _Steps:
    """A recorder that keeps each step's record, and the events, to compare two runs."""

    def __init__(self) -> None:
        self.steps: list[tuple[Any, ...]] = []

    def record(self, step: tuple[Any, ...]) -> None:
        self.steps.append(step)

    def event(self, t: float, kind: str, detail: dict) -> None:
        pass


def check_controller(cls: type, **options: Any) -> None:
    """Check that the controller class ``cls`` keeps the contract a run relies on.

    ``options`` are its run options (``k1=0.3``), checked against the ``Option``
    objects it declares, defaults filled in. The class must have what the registry asks
    (``reset``, ``step``), take the run's ``v_d`` and ``tau_d`` keywords, return a
    finite :class:`~bas_acc.controllers.base.Command` from ``step`` with and
    without a lead (``D=None``), report ``internal_state()`` as a dict (its ``z`` and
    ``beta``, and ``barrier_state()`` if defined, numbers or None), and, run
    by the real loop in the analytic world (the paper's start, 10 s), command the
    same again after ``reset``: a controller is a function of its observations and
    of its own state, which ``reset`` restarts. A controller whose
    ``simulator_model`` hands the follower to a simulator is not run in the loop.

    Raises
    ------
    bas_acc.errors.ConfigError
        The class cannot be used as a controller (lacks ``step``, an option that is
        not an ``Option``, a bad option value).
    bas_acc.plugins.PluginError
        It does what would end a run: ``controller 'x' step returned None, expected a
        Command at t=0.000 s``.

    Warns
    -----
    UserWarning
        It has no ``name``, or its ``internal_state()`` has no ``z`` or ``beta``.
    """
    from bas_acc.config import resolve_run_config
    from bas_acc.controllers import CONTROLLERS, Observation
    from bas_acc.cosim.loop import _bad_command, _what, simulate
    from bas_acc.cosim.world import world_class
    from bas_acc.log.topics import StepRecord
    from bas_acc.plugins import check_options, failure, plugin_call, plugin_name
    from bas_acc.vehicle import resistance

    name = CONTROLLERS.name_of(cls)
    CONTROLLERS.check(cls, name)
    declared = CONTROLLERS.declared(cls, name)
    given = check_options(f"controller {name!r}", declared, options)
    given = {k: v for k, v in given.items() if v is not None}
    who = plugin_name(cls)
    notes: set[str] = set()  # warned of at the end, once each
    if not isinstance(getattr(cls, "name", None), str):
        notes.add(f"{who} has no name (a str class attribute)")
    cfg = resolve_run_config(world="analytic", duration=_CHECK_S, dt=_CHECK_DT, record=False)
    controller = plugin_call(cls, "constructor", cls, v_d=cfg.v_desired, tau_d=cfg.tau_d, **given)
    dt = cfg.dt
    world_cls = world_class(cfg.world)
    with world_cls.from_config(cfg) as world:  # the paper's start: the lead 150 m ahead
        s = world.reset(seed=cfg.seed)
    v = s.ego_v
    ahead = Observation(0.0, v, 0.0, resistance(v), s.D, s.lead.v, s.lead.a, s.lead.id)
    free = Observation(0.0, v, 0.0, resistance(v))
    for obs, case in ((ahead, ""), (free, " with no lead (D=None)")):
        plugin_call(controller, "reset" + case, controller.reset, obs)
        cmd = plugin_call(controller, "step" + case, controller.step, obs, dt)
        why = _bad_command(cmd)
        if why is not None:
            raise failure(controller, "step" + case, f"returned {why}", 0.0)
        state = plugin_call(controller, "internal_state", controller.internal_state)
        if not isinstance(state, dict):
            raise failure(controller, "internal_state", f"returned {_what(state)}, expected a dict")
        if not {"z", "beta"} <= set(state):
            notes.add(
                f"{who} internal_state() has no z or beta (None if it has no barrier state): "
                f"{sorted(state)}"
            )
        values = [("internal_state", (state.get("z"), state.get("beta")))]
        barrier_of = getattr(controller, "barrier_state", None)
        if barrier_of is not None:
            values.append(("barrier_state", plugin_call(controller, "barrier_state", barrier_of)))
        for call, zb in values:  # what the loop logs on /acc/bas each step
            if not (isinstance(zb, tuple) and len(zb) == 2 and all(_number_or_none(x) for x in zb)):
                raise failure(controller, call, f"gave (z, beta) = {zb!r}, expected two numbers "
                              "or None")  # fmt: skip
    for note in sorted(notes):
        warnings.warn(note, UserWarning, stacklevel=2)
    if getattr(controller, "simulator_model", ""):
        return  # a simulator drives the follower: the analytic world cannot run it
    runs = []
    for _ in range(2):
        steps = _Steps()
        with world_cls.from_config(cfg) as world:
            simulate(world, controller, duration=cfg.duration, tau_d=cfg.tau_d,
                     recorder=steps, seed=cfg.seed)  # fmt: skip
        runs.append(steps.steps)
    first, again = runs
    for a, b in zip(first, again, strict=False):
        if a != b:
            name, was, now = next((n, x, y) for n, x, y in zip(StepRecord._fields, a, b,
                                                               strict=True) if x != y)  # fmt: skip
            raise failure(
                controller,
                "reset",
                f"did not restart it: the same start then gave {name}={now!r} where the first "
                f"run gave {name}={was!r} (a controller is a function of its observations and "
                "of its own state, which reset restarts)",
                a[0],
            )
    if len(first) != len(again):
        raise failure(controller, "reset", f"did not restart it: the run after it took "
                      f"{len(again)} steps, the first {len(first)}")  # fmt: skip


def _check_snapshot(world: Any, call: str, snap: Any, t: float | None, notes: set[str]) -> Any:
    """The loop's check of a snapshot, then the gap: ``D = lead.x − ego_x``.

    What is not wrong but not plain (a number that is not a ``float``) goes to ``notes``.
    """
    from bas_acc.cosim.loop import _snapshot
    from bas_acc.plugins import failure, plugin_name

    snap = _snapshot(world, call, snap, t)
    lead = snap.lead
    if lead is not None and (not isinstance(lead.id, str) or not lead.id):
        raise failure(world, call, f"returned a lead whose id is {lead.id!r}, expected a "
                      "non-empty string", t)  # fmt: skip
    numbers = {"t": snap.t, "ego_x": snap.ego_x, "ego_v": snap.ego_v, "ego_a": snap.ego_a,
               "D": snap.D, **({} if lead is None else {"lead.x": lead.x, "lead.v": lead.v,
                                                        "lead.a": lead.a})}  # fmt: skip
    odd = [f"{k} a {type(v).__name__}" for k, v in numbers.items() if v is not None
           and type(v) is not float]  # fmt: skip
    if odd:
        notes.add(f"{plugin_name(world)} {call} returned a snapshot with {', '.join(odd)}, "
                  "expected float (plain records)")  # fmt: skip
    if snap.lead is not None and snap.D is not None:
        if not math.isclose(snap.D, snap.lead.x - snap.ego_x, abs_tol=1e-6):
            raise failure(world, call, f"returned D={snap.D!r} m, but lead.x - ego_x = "
                          f"{snap.lead.x - snap.ego_x!r} m (D is lead rear bumper minus "
                          "follower front bumper)", t)  # fmt: skip
    elif (snap.lead is None) != (snap.D is None):
        raise failure(world, call, f"returned lead={snap.lead!r} with D={snap.D!r}: "
                      "no lead, no gap", t)  # fmt: skip
    return snap


def _drive(
    world: Any, first: Any, speed: Callable[[Any], float], steps: int, notes: set[str]
) -> list[Any]:
    """``steps`` steps at ``speed(snapshot)`` [m/s], each checked as the loop checks it.

    The follower is put where the loop would put it (its position advanced by the
    trapezoid of the speed); the world must report it there, one ``dt`` later.
    """
    from bas_acc.cosim.loop import _CLOCK_TOL, _bad_events, _clock_error
    from bas_acc.plugins import failure, plugin_call
    from bas_acc.vehicle import FollowerState, resistance

    dt = world.dt
    s, out = first, []
    for _ in range(steps):
        if s.ended is not None:
            break
        t = s.t
        v = speed(s)
        x = s.ego_x + 0.5 * (s.ego_v + v) * dt
        plugin_call(world, "apply", world.apply, FollowerState(x=x, v=v, F=resistance(v)))
        events = plugin_call(world, "step", world.step)
        why = _bad_events(events)
        if why is not None:
            raise failure(world, "step", f"returned {why}", t)
        s = _check_snapshot(
            world, "observe", plugin_call(world, "observe", world.observe), t, notes
        )
        if not dt * (1 - _CLOCK_TOL) < s.t - t < dt * (1 + _CLOCK_TOL):
            raise _clock_error(world, t, s.t, dt)
        for e in events:
            if e.t > s.t + 1e-9:
                raise failure(world, "step", f"returned an event at t={e.t!r} s, after the "
                              f"step's end t={s.t!r} s", t)  # fmt: skip
            bad = _json_text(e.detail)
            if bad is not None:
                raise failure(world, "step", f"returned a {e.kind} event whose detail is "
                              f"not JSON: {bad}", t)  # fmt: skip
        if not (math.isclose(s.ego_v, v, abs_tol=1e-9) and math.isclose(s.ego_x, x, abs_tol=1e-6)):
            raise failure(world, "step", f"left the follower at x={s.ego_x!r} m, "
                          f"v={s.ego_v!r} m/s, where apply put it at x={x!r} m, v={v!r} m/s "
                          "(the loop moves the follower; the world follows)", t)  # fmt: skip
        out.append((s, list(events)))
    return out


def check_world(cls: type, **options: Any) -> None:
    """Check that the world class ``cls`` keeps the contract a run relies on.

    ``options`` are the run's keywords (``scenario="paper"``, ``seed=4``, the world's
    own options), resolved as ``bas-acc run`` resolves them; the class must be
    registered or importable as ``package.module:Class``. Checked: what the registry
    asks (``BaseWorld``'s names, every option an ``Option``), the class attributes'
    types, ``from_config`` and ``with``; the snapshots and events of
    ``reset``/``observe``/``step`` as the loop checks them (types, finite numbers,
    one ``dt`` a step, ``observe`` not advancing, ``D = lead.x − ego_x``, the
    follower where ``apply`` put it, JSON-able event details); the same seed giving
    the same first second (``reset`` again, no seed meaning the run's, another world
    of the same run); ``attachments`` and ``metadata`` after ``reset``; ``close``
    twice.

    Raises
    ------
    bas_acc.errors.ConfigError
        The class cannot be used as a world, or ``options`` are not its own.
    bas_acc.plugins.PluginError
        It does what would end a run, named: ``world 'x' step moved its clock from
        t=0.000 s to t=0.000 s, expected t=0.010 s (one step of dt=0.01 s)``.

    Warns
    -----
    UserWarning
        Its first snapshot has no lead, so the gap was not checked at the start; or a
        snapshot holds numbers that are not ``float`` (a numpy scalar, an ``int``).
    """
    from bas_acc.config import resolve_run_config
    from bas_acc.cosim.world import WORLDS, TrafficSnapshot, World
    from bas_acc.errors import ConfigError
    from bas_acc.plugins import failure, plugin_call, plugin_name

    name = WORLDS.name_of(cls)
    WORLDS.check(cls, name)
    declared = WORLDS.declared(cls, name)
    who = plugin_name(cls)
    names = [o.name for o in declared]
    if len(names) != len(set(names)):
        twice = sorted({n for n in names if names.count(n) > 1})
        raise ConfigError(f"{who} declares option {twice[0]} twice")
    if not isinstance(cls.simulator_models, frozenset):  # type: ignore[attr-defined]
        raise ConfigError(f"{who} simulator_models must be a frozenset, "
                          f"got {cls.simulator_models!r}")  # type: ignore[attr-defined]  # fmt: skip
    if type(cls.scripted_lead) is not bool:  # type: ignore[attr-defined]
        raise ConfigError(f"{who} scripted_lead must be True or False, "
                          f"got {cls.scripted_lead!r}")  # type: ignore[attr-defined]  # fmt: skip
    if WORLDS.load(name) is not cls:
        raise ConfigError(f"{who}: the name {name!r} loads {WORLDS.load(name)!r}, not {cls!r}")
    cfg = resolve_run_config(world=name, **{"duration": 30.0, "dt": _CHECK_DT, "record": False,
                                            **options})  # fmt: skip
    extra = sorted(set(cfg.world_options) - set(names))
    if extra:
        raise ConfigError(f"{who} resolve_options returned {extra[0]}, which it does not declare")

    notes: set[str] = set()  # warned of at the end, once each

    def make() -> Any:
        world = plugin_call(cls, "from_config", cls.from_config, cfg)  # type: ignore[attr-defined]
        if not isinstance(world, World):
            raise failure(cls, "from_config", f"returned {world!r}, expected a World")
        return world

    def first_second(world: Any, seed: int | None) -> list[Any]:
        s = _check_snapshot(world, "reset", plugin_call(world, "reset", world.reset, seed=seed),
                            None, notes)  # fmt: skip
        return [s, *_drive(world, s, lambda s: s.ego_v + 0.5, round(1.0 / world.dt), notes)]

    world = make()
    with world as entered:
        if entered is not world:
            raise failure(world, "__enter__", f"returned {entered!r}, expected the world itself")
        if not math.isclose(world.dt, cfg.dt, rel_tol=1e-12):
            raise failure(world, "dt", f"is {world.dt!r}, the run's dt is {cfg.dt!r} s")
        s0 = _check_snapshot(world, "reset", plugin_call(world, "reset", world.reset, seed=0),
                             None, notes)  # fmt: skip
        again = plugin_call(world, "observe", world.observe)
        if again != s0:
            raise failure(world, "observe", f"after reset returned {again!r}, reset returned "
                          f"{s0!r} (observe must not advance)")  # fmt: skip
        if s0.lead is None:
            notes.add(f"{who} has no lead at the start: its gap was not checked there")
        v0 = s0.ego_v

        def profile(s: Any) -> float:  # 0.5 s at +2 m/s², then 0.5 s at -3 m/s²
            k = round((s.t - s0.t) / world.dt)
            return max(0.0, v0 + (2.0 * k if k < 50 else 100.0 - 3.0 * (k - 50)) * world.dt)

        _drive(world, s0, profile, 100, notes)
        files = plugin_call(world, "attachments", world.attachments)
        if not isinstance(files, list) or not all(os.path.isfile(p) for p in files):
            raise failure(world, "attachments", f"returned {files!r}, expected a list of "
                          "existing files")  # fmt: skip
        meta = plugin_call(world, "metadata", world.metadata)
        if not isinstance(meta, dict) or _json_text(meta) is not None:
            raise failure(world, "metadata", f"returned {meta!r}, expected a JSON-able dict")
        traffic_of = getattr(world, "traffic", None)
        if traffic_of is not None:
            traffic = plugin_call(world, "traffic", traffic_of)
            if traffic is not None and not (isinstance(traffic, TrafficSnapshot)
                                            and len(traffic.ids) == len(traffic.v)):  # fmt: skip
                raise failure(world, "traffic", f"returned {traffic!r}, expected None or a "
                              "TrafficSnapshot of as many speeds as ids")  # fmt: skip
        seeded = first_second(world, 3)
        _same(world, "reset(seed=3) again", seeded, first_second(world, 3))
        _same(world, f"reset() (the run's seed {cfg.seed})", first_second(world, cfg.seed),
              first_second(world, None))  # fmt: skip
    plugin_call(world, "close", world.close)  # a second close: safe
    with make() as other:  # the first released its simulator: another starts
        _same(other, "reset(seed=3) in another world of the run", seeded, first_second(other, 3))
    for note in sorted(notes):
        warnings.warn(note, UserWarning, stacklevel=2)


def _same(world: Any, label: str, a: list[Any], b: list[Any]) -> None:
    """Raise unless two seeded first seconds are the same, step by step."""
    from bas_acc.plugins import failure

    for k, (x, y) in enumerate(zip(a, b, strict=False)):
        if x != y:
            raise failure(world, "reset", f"is not reproducible: {label} differs at step {k}: "
                          f"{y!r}, first {x!r}")  # fmt: skip
    if len(a) != len(b):
        raise failure(world, "reset", f"is not reproducible: {label} ran {len(b) - 1} steps, "
                      f"first {len(a) - 1}")  # fmt: skip


@pytest.fixture
def acc_run(tmp_path: Path) -> Iterator[AccRun]:
    """Run a co-simulation and return its log: ``acc_run(controller="pid", duration=30)``.

    The keywords are those of :func:`bas_acc.cosim.run.resolve_run_config`
    (``world``, ``scenario``, ``controller``, ``gains``, ``initial``, ``lead``,
    ``tau_d``, ``disturbances``, ``duration``, ``dt``, ``seed``, …); each log is
    written to the test's ``tmp_path`` and read back with the real reader.
    """
    from bas_acc.cosim.run import resolve_run_config, run
    from bas_acc.log import read_log

    count = 0

    def _run(**options: Any) -> Any:
        nonlocal count
        count += 1
        cfg = resolve_run_config(**options)
        label = re.sub(r"[^A-Za-z0-9_.-]+", "_", f"{cfg.scenario}-{cfg.controller}")
        outcome = run(cfg, out=tmp_path / f"{count:02d}-{label}.mcap")
        return read_log(outcome.path)

    yield _run
