"""IS³ robustness sweeps: ‖d‖∞ × hold time × controller over seeded disturbance realizations.

For each controller, hold time and amplitude every seed is run on the same
realization (the stream depends on the seed only, see
:mod:`bas_acc.disturbances`), so controllers are compared on identical
disturbances. A row reports max |z| (the barrier state, PIDB only), min h,
how many seeds violated ``h = D − τ_d·v > 0``, how many ended because the
barrier state diverged, and the per-(controller, hold) empirical safe
disturbance level α_u: the largest swept amplitude up to which
every amplitude was safe for every seed (no violation, no divergence).

Runs go the fastest way that gives the loop's numbers: the analytic world with
PIDB or PID through :func:`bas_acc.cosim.vectorized.simulate_batch` (in this
process), other controllers of the analytic world through
:func:`bas_acc.cosim.loop.simulate`, other worlds through
:func:`bas_acc.cosim.run.run` and the log summary; with ``workers`` > 1 those
one-run seeds go to the batch pool (:func:`bas_acc.batch.pool.run_local`).
"""

from __future__ import annotations

import csv
import json
import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bas_acc.config import RunConfig, make_run_config
from bas_acc.cosim.world import WorldSnapshot
from bas_acc.disturbances import Channel, make_disturbance
from bas_acc.errors import ConfigError, WorldError
from bas_acc.outputs import write_atomic

__all__ = [
    "SHAPES",
    "SweepController",
    "SweepConfig",
    "SweepRow",
    "SweepResult",
    "parse_controllers",
    "parse_floats",
    "run_sweep",
    "write_csv",
    "write_json",
    "plot_sweep",
]

#: Shape templates by name; ``{amp}`` is the amplitude times the unit, ``{hold}`` the hold [s].
SHAPES: dict[str, str] = {
    "uniform": "uniform(amp={amp}, hold={hold})",
    "gauss": "gauss(sigma={amp}/3, clip={amp}, hold={hold})",
}
_DEFAULT_UNIT = {Channel.ACTUATOR: "M*g", Channel.ACTUATOR_FORCE: "M*g"}
_PATHS = ("vectorized", "loop", "run")


@dataclass(frozen=True)
class SweepController:
    """One controller of the sweep: its registered name, its options (gains) and table label."""

    name: str
    options: dict[str, Any]
    label: str


def parse_controllers(text: str, default_gains: str = "K2") -> tuple[SweepController, ...]:
    """``pidb,pid:K1,cbf-qp`` → controllers; ``NAME:GAINS`` sets the gains of one that has them.

    Any registered controller (or ``package.module:Class``) that bas_acc drives; not
    SUMO's own models, which a disturbance on our command cannot reach.
    """
    from bas_acc.controllers import CONTROLLERS

    out: list[SweepController] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        name, _, gains = part.partition(":")
        name, gains = name.strip(), gains.strip()
        if name not in CONTROLLERS.names() and gains:  # package.module:Class
            name, gains = part, ""
        cls = CONTROLLERS.load(name)
        if getattr(cls, "simulator_model", ""):
            raise ConfigError(
                f"controllers must be ones bas_acc drives, got controller={name!r} "
                "(SUMO's own model: a disturbance on u cannot reach it)"
            )
        has_gains = "gains" in {o.name for o in CONTROLLERS.options(name)}
        if gains and not has_gains:
            raise ConfigError(f"controller {name} takes no gains, got {part!r}")
        g = gains or default_gains
        options = {"gains": g} if has_gains else {}
        out.append(SweepController(name, options, f"{name}-{g}" if has_gains else name))
    if not out:
        raise ConfigError(f"controllers must name at least one controller, got {text!r}")
    labels = [c.label for c in out]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"controllers must be distinct, got {text!r}")
    return tuple(out)


def parse_floats(text: str, name: str, *, minimum: float = 0.0) -> tuple[float, ...]:
    """``"0,1,10"`` → floats, each finite and >= ``minimum``, sorted, distinct."""
    try:
        values = tuple(float(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError(f"{name} must be comma-separated numbers, got {name}={text!r}") from None
    if not values or not all(math.isfinite(v) and v >= minimum for v in values):
        raise ConfigError(f"{name} must be numbers >= {minimum:g}, got {name}={text!r}")
    return tuple(sorted(set(values)))


@dataclass(frozen=True)
class SweepConfig:
    """What a sweep runs: a base run, the axes, the disturbance channel and shape.

    ``amplitudes`` are in ``unit`` (an expression of numbers, ``M`` and ``g``;
    default ``M*g`` on the actuator channels, so 10 is the paper's
    ‖d‖∞/(M g) = 10); ``holds`` [s] (0: one draw per control step);
    ``shape`` is a name in :data:`SHAPES` or a template with ``{amp}``.
    The base run's own disturbances are added to every run.
    """

    base: RunConfig
    amplitudes: tuple[float, ...]
    seeds: tuple[int, ...]
    controllers: tuple[SweepController, ...]
    holds: tuple[float, ...] = (0.01,)
    channel: Channel = Channel.ACTUATOR
    shape: str = "uniform"
    unit: str | None = None

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        try:
            set_(self, "channel", Channel(self.channel))
        except ValueError:
            allowed = ", ".join(c.value for c in Channel if c is not Channel.LEAD)
            raise ConfigError(
                f"channel must be one of {allowed}, got channel={self.channel!r}"
            ) from None
        if self.channel is Channel.LEAD:
            raise ConfigError("channel lead is not swept by amplitude; use --disturbance")
        if self.unit is None:
            set_(self, "unit", _DEFAULT_UNIT.get(self.channel, "1"))
        if not self.seeds:
            raise ConfigError("seeds must be at least 1")
        if not self.amplitudes or not self.holds:
            raise ConfigError("amplitudes and holds must not be empty")
        for a in self.amplitudes:
            for hold in self.holds:
                make_disturbance([self.spec(a, hold)], seed=0, dt=self.base.dt)  # checks early

    @property
    def template(self) -> str:
        """The shape template with ``{amp}`` (and ``{hold}``)."""
        t = SHAPES.get(self.shape, self.shape)
        if "{amp}" not in t:
            raise ConfigError(
                f"shape must be one of {', '.join(SHAPES)} or a template with {{amp}}, "
                f"got shape={self.shape!r}"
            )
        return t

    def spec(self, amplitude: float, hold: float) -> str:
        """The disturbance spec of one sweep point."""
        amp = repr(float(amplitude)) if self.unit == "1" else f"{float(amplitude)!r}*{self.unit}"
        return f"{self.channel.value}:" + self.template.format(amp=amp, hold=repr(float(hold)))

    def hold_s(self, hold: float) -> float:
        """The resolved hold [s]: 0 means one draw per control step."""
        return hold if hold > 0 else self.base.dt

    def to_dict(self) -> dict[str, Any]:
        """JSON-able description."""
        return {
            "base": self.base.to_dict(),
            "amplitudes": list(self.amplitudes),
            "unit": self.unit,
            "seeds": list(self.seeds),
            "holds_s": [self.hold_s(h) for h in self.holds],
            "controllers": [c.label for c in self.controllers],
            "channel": self.channel.value,
            "shape": self.template,
        }


@dataclass
class SweepRow:
    """One (controller, hold, amplitude) over all seeds."""

    controller: str
    hold_s: float
    amplitude: float
    sup_norm: float  # ‖d‖∞ of the swept term [channel unit]
    n_seeds: int
    max_abs_z: float | None  # largest finite |z| seen (None: no barrier state)
    diverged: int  # seeds whose barrier state diverged (the run ended there)
    min_h_m: float | None
    violations: int  # seeds with h ≤ 0 at some step
    violation_rate: float
    collisions: int
    non_finite: int
    safe: bool  # no violation, no divergence, finite: the ISSf bound held for every seed
    z_status: str  # "bounded", "diverged k/N" or "no barrier"
    path: str  # "vectorized", "loop" or "run"
    wall_s: float  # [s] its runs took (summed over workers); 0 if it reuses another point's


@dataclass
class SweepResult:
    """The rows and the per-(controller, hold) α_u of a sweep."""

    config: SweepConfig
    rows: list[SweepRow]
    alpha_u: list[dict[str, Any]] = field(default_factory=list)
    files: dict[str, str] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """One strict-JSON object (no NaN or Infinity)."""
        return {
            "sweep": self.config.to_dict(),
            "rows": [asdict(r) for r in self.rows],
            "alpha_u": self.alpha_u,
            "files": self.files,
        }


# ---------------------------------------------------------------------------- runs

_SeedStats = tuple[str, float, bool, float]  # (end reason, min h [m], violated, max |z|)


def _fin(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


class _SafetyWatch:
    """A world passed through to the loop, noting h = D − τ_d·v [m] of every snapshot.

    The loop judges safety on exactly the snapshots it gets from ``reset`` and
    ``observe``, with the same expression, so min h and "violated" equal what it
    would record, without depending on how the loop calls a recorder.
    """

    def __init__(self, world: Any, tau_d: float) -> None:
        self._world, self._tau_d = world, tau_d
        self.__wrapped__ = world  # errors name the world (bas_acc.plugins.plugin_name)
        self.min_h, self.violated = math.inf, False

    def __getattr__(self, name: str) -> Any:
        return getattr(self._world, name)

    def reset(self, *, seed: int | None = None) -> Any:  # noqa: D102
        return self._seen(self._world.reset(seed=seed))

    def observe(self) -> Any:  # noqa: D102
        return self._seen(self._world.observe())

    def _seen(self, snap: Any) -> Any:
        if isinstance(snap, WorldSnapshot) and snap.D is not None:  # else the loop says what
            h = snap.D - self._tau_d * snap.ego_v
            self.min_h = min(self.min_h, h)
            self.violated = self.violated or h <= 0.0
        return snap


class _BarrierWatch:
    """A controller passed through to the loop, noting the largest finite |z| after each step.

    z is what the loop logs: ``barrier_state()`` (or ``internal_state()["z"]``)
    read right after ``step``.
    """

    def __init__(self, controller: Any) -> None:
        self._controller = controller
        self.__wrapped__ = controller  # errors name the controller
        barrier = getattr(controller, "barrier_state", None)
        self._z: Callable[[], float | None] = (
            (lambda: barrier()[0]) if barrier is not None
            else (lambda: controller.internal_state().get("z"))
        )  # fmt: skip
        self.max_z = math.nan

    def __getattr__(self, name: str) -> Any:
        return getattr(self._controller, name)

    def step(self, observation: Any, dt: float) -> Any:  # noqa: D102
        command = self._controller.step(observation, dt)
        z = self._z()
        if z is not None and math.isfinite(z) and not abs(z) <= self.max_z:
            self.max_z = abs(z)
        return command


def _loop_stats(cfg: RunConfig, seed: int) -> _SeedStats:
    """(end reason, min h, violated, max |z|) of one analytic run through the one-run loop."""
    from bas_acc.cosim.loop import simulate
    from bas_acc.cosim.run import build_controller, build_world

    disturbance = make_disturbance(cfg.disturbances, seed=seed, dt=cfg.dt) if cfg.disturbances \
        else None  # fmt: skip
    world = _SafetyWatch(build_world(cfg, disturbance), cfg.tau_d)
    controller = _BarrierWatch(build_controller(cfg))
    try:
        res = simulate(world, controller, duration=cfg.duration, tau_d=cfg.tau_d,
                       disturbance=disturbance, seed=seed)  # fmt: skip
    finally:
        world.close()
    return res.reason, world.min_h, world.violated, controller.max_z


def _run_stats(cfg: RunConfig, seed: int) -> _SeedStats:
    """The same through :func:`bas_acc.cosim.run.run` (any world), judged by ``summarize``."""
    from bas_acc.analysis import summarize
    from bas_acc.cosim.run import run

    # judged on the summary's metrics, kept as the run goes: no log is written or read
    out = run(make_run_config(cfg, seed=seed, record=False))
    log = out.summary_log()
    if log is None:  # longer than StepColumns keeps: write the log and read it back
        with tempfile.TemporaryDirectory() as tmp:
            out = run(make_run_config(cfg, seed=seed, record=True), out=Path(tmp) / "run.mcap")
            log = out.summary_log()
    s = summarize(log)
    min_h = s["min_h_m"] if s["min_h_m"] is not None else math.inf
    z = s["max_abs_z"] if s["max_abs_z"] is not None else math.nan
    return out.result.reason, min_h, s["verdict"] == "fail", z  # check's rule


@dataclass(frozen=True)
class _SeedRun:
    """One seed of one sweep point: a task of the batch pool (:class:`bas_acc.batch.execute.Task`).

    Its row holds ``stats`` (:data:`_SeedStats`) and ``wall_s`` [s]; a signal that ended
    the run makes it ``interrupted`` (not a result).
    """

    id: str
    config: RunConfig
    seed: int

    def run(self) -> dict[str, Any]:
        """Run the seed in this process: the loop for the analytic world, else a logged run."""
        from bas_acc.batch.execute import INTERRUPTED

        t0 = time.perf_counter()
        fn = _loop_stats if self.config.world == "analytic" else _run_stats
        stats = fn(self.config, self.seed)
        status = INTERRUPTED if stats[0] == INTERRUPTED else "ok"
        return {"id": self.id, "status": status, "error": None, "stats": stats,
                "wall_s": time.perf_counter() - t0}  # fmt: skip


@dataclass
class _Point:
    """One (controller, hold, amplitude) of a sweep: what it runs, then what its runs gave."""

    controller: SweepController
    hold_s: float
    amplitude: float
    sup_norm: float
    config: RunConfig
    seeds: tuple[int, ...]  # one seed when the point is deterministic (no disturbance)
    same_as: int | None = None  # index of an identical point whose runs this one reuses
    path: str = ""
    stats: dict[int, _SeedStats] = field(default_factory=dict)  # by seed index
    wall_s: float = 0.0


def _plan(cfg: SweepConfig, vectorized: bool) -> list[_Point]:
    """Every point of ``cfg`` in table order, with its run configuration and path."""
    if vectorized:
        from bas_acc.cosim.vectorized import supports
    points: list[_Point] = []
    first_quiet: dict[tuple[str, float], int] = {}
    for c in cfg.controllers:
        for hold in cfg.holds:
            for amp in cfg.amplitudes:
                spec = cfg.spec(amp, hold)
                sup = make_disturbance([spec], seed=0, dt=cfg.base.dt).sup_norms()[
                    cfg.channel.value]  # fmt: skip
                # a zero amplitude without other disturbances is deterministic: run once
                quiet = sup == 0.0 and not cfg.base.disturbances
                dist = cfg.base.disturbances + (() if quiet else (spec,))
                run_cfg = _controller_config(cfg.base, c, dist)
                if vectorized and supports(run_cfg) is None:
                    path = "vectorized"
                else:
                    path = "loop" if run_cfg.world == "analytic" else "run"
                point = _Point(c, cfg.hold_s(hold), amp, sup, run_cfg,
                               cfg.seeds[:1] if quiet else cfg.seeds, path=path)  # fmt: skip
                if quiet and (c.label, amp) in first_quiet:
                    point.same_as = first_quiet[(c.label, amp)]
                elif quiet:
                    first_quiet[(c.label, amp)] = len(points)
                points.append(point)
    return points


def _run_vectorized(point: _Point, weight: int, advance: Callable[[int], None]) -> None:
    from bas_acc.cosim.vectorized import simulate_batch
    from bas_acc.interrupt import check

    done = [0]

    def tick(k: int) -> None:
        check()  # after each chunk: a signal whose Interrupted was swallowed stops here
        advance((k - done[0]) * weight)
        done[0] = k

    t0 = time.perf_counter()
    b = simulate_batch(point.config, point.seeds, progress=tick)
    point.wall_s = time.perf_counter() - t0
    stats = zip(b.reasons(), b.min_h, b.violation_steps, b.max_abs_z, strict=True)
    point.stats = {k: (r, float(h), bool(v > 0), float(z)) for k, (r, h, v, z) in
                   enumerate(stats)}  # fmt: skip


def _warm(tasks: list[_SeedRun]) -> None:
    """Import what the runs need while a signal still ends the sweep at once (nothing runs).

    Deferred, a signal would wait for these imports (qpsolvers and SciPy for cbf-qp take
    seconds on a loaded machine); the pool's workers do the same before they take a task.
    """
    from bas_acc.batch.execute import warm
    from bas_acc.cosim.run import build_controller

    if tasks:
        warm()
    for cfg in {t.config.controller: t.config for t in tasks}.values():
        build_controller(cfg)  # a controller may import its solver when built


def _run_seeds(points: list[_Point], n: int, workers: int, advance: Callable[[int], None]) -> None:
    """Run the seeds of the loop and run points: in this process, or on the batch pool."""
    from bas_acc.batch.execute import INTERRUPTED
    from bas_acc.interrupt import Interrupted, pending, signals_deferred

    tasks = [_SeedRun(f"{i}/{k}", p.config, s) for i, p in enumerate(points)
             if p.same_as is None and p.path != "vectorized"
             for k, s in enumerate(p.seeds)]  # fmt: skip

    def on_row(row: dict[str, Any]) -> None:
        i, k = (int(x) for x in row["id"].split("/"))
        p = points[i]
        if row["status"] != "ok":  # the worker died, or the run raised in it
            raise WorldError(
                f"robustness run {p.controller.label} (hold {p.hold_s:g} s, amplitude "
                f"{p.amplitude:g}, seed {p.seeds[k]}) failed: {row['error']}"
            )
        p.stats[k] = tuple(row["stats"])  # type: ignore[assignment]
        p.wall_s += row["wall_s"]
        advance(n // len(p.seeds))

    # Deferred, not raised: a signal only marks PENDING, and the loop ends its run after
    # the current whole step. Raised inside a step it could be swallowed: qpsolvers turns
    # any BaseException out of Clarabel's set-up into a ProblemError, which cbf-qp answers
    # by braking, so the run went on. The pool defers the same way in its parent and workers.
    pool = workers > 1 and len(tasks) > 1
    if not pool:
        _warm(tasks)
    with signals_deferred() as stop:
        if pool:
            from bas_acc.batch.pool import run_local

            run_local(tasks, on_row, workers=workers)  # raises Interrupted on a signal
        else:
            for task in tasks:
                row = task.run()
                if row["status"] == INTERRUPTED:  # not a result
                    break
                on_row(row)
                if pending() is not None:
                    break
    if stop.signum is not None:
        raise Interrupted(stop.signum)


def _row(p: _Point, n: int, source: _Point) -> SweepRow:
    stats = [source.stats[k] for k in range(len(source.seeds))]
    reasons = [s[0] for s in stats]
    diverged = reasons.count("barrier_state_diverged")
    z = [s[3] for s in stats if math.isfinite(s[3])]
    min_h = min(s[1] for s in stats)
    violations = sum(s[2] for s in stats) * (n // len(stats))
    diverged *= n // len(stats)
    collisions = reasons.count("collision") * (n // len(stats))
    non_finite = reasons.count("non_finite_state") * (n // len(stats))
    status = "no barrier" if not z and not diverged else (
        "bounded" if not diverged else f"diverged {diverged}/{n}")  # fmt: skip
    return SweepRow(
        controller=p.controller.label, hold_s=p.hold_s, amplitude=p.amplitude,
        sup_norm=p.sup_norm, n_seeds=n, max_abs_z=max(z) if z else None, diverged=diverged,
        min_h_m=_fin(min_h), violations=violations, violation_rate=violations / n,
        collisions=collisions, non_finite=non_finite,
        safe=not (violations or diverged or non_finite), z_status=status, path=source.path,
        wall_s=round(p.wall_s, 4),
    )  # fmt: skip


def _alpha_u(rows: list[SweepRow], cfg: SweepConfig) -> list[dict[str, Any]]:
    out = []
    for c in cfg.controllers:
        for hold in cfg.holds:
            hs = cfg.hold_s(hold)
            mine = sorted((r for r in rows if r.controller == c.label and r.hold_s == hs),
                          key=lambda r: r.amplitude)  # fmt: skip
            alpha, sup, first_unsafe = None, None, None
            for r in mine:
                if not r.safe:
                    first_unsafe = r.amplitude
                    break
                alpha, sup = r.amplitude, r.sup_norm
            out.append({"controller": c.label, "hold_s": hs, "alpha_u": alpha,
                        "alpha_u_sup_norm": sup, "first_unsafe": first_unsafe,
                        "unit": cfg.unit})  # fmt: skip
    return out


def run_sweep(
    cfg: SweepConfig,
    *,
    workers: int = 1,
    progress: Callable[[int, int], None] | None = None,
    vectorized: bool = True,
) -> SweepResult:
    """Run every (controller, hold, amplitude, seed) of ``cfg``; ``progress(done, total)``.

    A zero amplitude without other disturbances is deterministic and runs once.
    ``vectorized=False`` sends PIDB and PID through the one-run loop too;
    ``workers`` > 1 runs the one-run-loop seeds of all points on the batch pool
    (:func:`bas_acc.batch.pool.run_local`), the same numbers as ``workers=1``.
    On SIGINT or SIGTERM the pool's runs end after their current step, its
    worker processes exit, and :class:`~bas_acc.interrupt.Interrupted` is raised
    (``detail``: how many runs were done).
    """
    from bas_acc.interrupt import Interrupted

    n = len(cfg.seeds)
    total = len(cfg.controllers) * len(cfg.holds) * len(cfg.amplitudes) * n
    done = [0]

    def advance(k: int) -> None:
        done[0] += k
        if progress is not None:
            progress(done[0], total)

    points = _plan(cfg, vectorized)
    try:
        for p in points:
            if p.path == "vectorized" and p.same_as is None:
                _run_vectorized(p, n // len(p.seeds), advance)
        _run_seeds(points, n, workers, advance)
    except Interrupted as exc:
        exc.detail = exc.detail or f"after {done[0]} of {total} runs"
        raise
    rows = []
    for p in points:
        if p.same_as is not None:
            advance(n)
        rows.append(_row(p, n, points[p.same_as] if p.same_as is not None else p))
    return SweepResult(config=cfg, rows=rows, alpha_u=_alpha_u(rows, cfg))


def _controller_config(base: RunConfig, c: SweepController, dist: tuple[str, ...]) -> RunConfig:
    """``base`` driven by ``c`` (base's controller options kept if it is the same controller)."""
    return make_run_config(base, controller=c.name, **c.options, disturbances=dist, record=False)


# ---------------------------------------------------------------------------- output


def write_csv(result: SweepResult, path: str | Path) -> Path:
    """The rows as CSV (empty cells for None), written whole (a temporary name, renamed)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    names = [f for f in SweepRow.__dataclass_fields__]

    def write(target: Path) -> None:
        with target.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(names)
            for r in result.rows:
                w.writerow(["" if getattr(r, k) is None else getattr(r, k) for k in names])

    return write_atomic(p, write, errors=())


def write_json(result: SweepResult, path: str | Path) -> Path:
    """The whole result as one JSON object, written whole."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(result.to_dict(), allow_nan=False, indent=1) + "\n"
    return write_atomic(p, lambda target: target.write_text(text), errors=())


def plot_sweep(result: SweepResult, path: str | Path, *, title: str | None = None) -> Path:
    """Plot max |z| and min h against ‖d‖∞ (log x), one curve per (controller, hold).

    Colour is the controller, line style the hold. Zero amplitudes are left out
    (log axis). Where the barrier state diverged for some seed (the run ended
    there) the point is a × on the min h curve and in a row per hold at the top
    of the max |z| panel, whose curves show only bounded points.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.transforms import blended_transform_factory

    cfg = result.config
    fig, (ax_z, ax_h) = plt.subplots(1, 2, figsize=(12, 5.4))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = ["-", "--", ":", "-."]
    bounded = [r.max_abs_z for r in result.rows if r.max_abs_z and not r.diverged]
    zmax = max(bounded, default=1.0)
    top = 10 ** math.ceil(math.log10(zmax * 3))
    any_div = False
    for ci, c in enumerate(cfg.controllers):
        color = colors[ci % len(colors)]
        for hi, hold in enumerate(cfg.holds):
            hs = cfg.hold_s(hold)
            rows = sorted(
                (r for r in result.rows
                 if r.controller == c.label and r.hold_s == hs and r.amplitude > 0),
                key=lambda r: r.amplitude,
            )  # fmt: skip
            if not rows:
                continue
            ls = styles[hi % len(styles)]
            a = np.array([r.amplitude for r in rows])
            h = np.array([np.nan if r.min_h_m is None else r.min_h_m for r in rows])
            div = np.array([r.diverged > 0 for r in rows])
            ax_h.plot(a, h, ls, color=color, marker="o", ms=3.5)
            z = np.array([np.nan if (r.max_abs_z is None or r.diverged) else r.max_abs_z
                          for r in rows])  # fmt: skip
            if np.isfinite(z).any():
                ax_z.plot(a, z, ls, color=color, marker="o", ms=3.5)
            if div.any():
                any_div = True
                ax_h.plot(a[div], h[div], "x", color=color, ms=9, mew=2)
                jitter = 1.0 + 0.04 * (ci - (len(cfg.controllers) - 1) / 2)
                ax_z.plot(a[div] * jitter, np.full(div.sum(), top * 3.0**hi), "x", color=color,
                          ms=8, mew=2)  # fmt: skip
    if any_div:
        tr = blended_transform_factory(ax_z.transAxes, ax_z.transData)
        for hi, hold in enumerate(cfg.holds):
            ax_z.text(0.01, top * 3.0**hi, f"diverged, hold {cfg.hold_s(hold):g} s", fontsize=7,
                      va="center", transform=tr)  # fmt: skip
    unit = "" if cfg.unit == "1" else f" / ({cfg.unit.replace('*', '·')})"
    xlabel = f"‖d‖∞ on {cfg.channel.value}{unit}"
    ax_z.set(xscale="log", yscale="log", xlabel=xlabel, ylabel="max |z| over seeds",
             title="barrier state z (bounded points; × = diverged for some seed)")  # fmt: skip
    ax_h.axhline(0.0, color="k", lw=0.8)
    ax_h.set(xscale="log", xlabel=xlabel, ylabel="min h = D − τ·v over seeds [m]",
             title="safety function (h ≤ 0: violation)")  # fmt: skip
    ax_h.set_yscale("symlog", linthresh=0.1)
    for ax in (ax_z, ax_h):
        ax.grid(True, which="both", alpha=0.3)
    handles = [Line2D([], [], color=colors[i % len(colors)], lw=2, label=c.label)
               for i, c in enumerate(cfg.controllers)]  # fmt: skip
    for i, hold in enumerate(cfg.holds):
        ls = styles[i % len(styles)]
        handles.append(Line2D([], [], color="k", ls=ls, label=f"hold {cfg.hold_s(hold):g} s"))
    if any_div:
        handles.append(Line2D([], [], color="k", marker="x", ls="", mew=2,
                              label="z diverged (run ended)"))  # fmt: skip
    fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=8, frameon=False)
    base = cfg.base
    shape = cfg.template.split("(")[0]
    default = (
        f"{base.world} · {base.scenario} · {len(cfg.seeds)} seeds per point · "
        f"{shape} disturbance on {cfg.channel.value} · dt {base.dt:g} s · {base.duration:g} s"
    )
    fig.suptitle(title or default)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fmt = p.suffix[1:].lower() or "png"  # the temporary name's suffix is not the format
    try:
        write_atomic(p, lambda target: fig.savefig(target, format=fmt, dpi=120), errors=())
    finally:
        plt.close(fig)
    return p
