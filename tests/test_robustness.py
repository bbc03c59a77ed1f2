"""bas_acc.robustness and ``bas-acc robustness``: the paper's ISSf bound, sweeps, the command."""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import pytest

import bas_acc.robustness
from bas_acc.config import make_run_config
from bas_acc.errors import ConfigError, WorldError
from bas_acc.robustness import SweepConfig, parse_controllers, parse_floats, run_sweep

ROOT = Path(__file__).resolve().parents[1]

# ---------------------------------------------------------------- the paper's ISSf case study
KZ = 2.0


def alpha_u(r):
    """Paper, "Case Study": the class-K gain of ẋ = −x + x²u, h = 2 − x, u = −K_z z + d."""
    return 2 * r / KZ if r < 0.5 else (r + 0.5) / KZ


def _case_study(x0, d, hold, T=8.0, dt=1e-3, x_escape=-1e3):
    """RK4 of the safety-embedded system (x, z), z integrated; ``d`` is (n, n_blocks).

    A realization whose x leaves towards −∞ (past ``x_escape``) is frozen there and
    flagged: x then escapes (in finite time for ‖d‖∞ > 1) while z → −0.5 stays bounded.
    """
    x = np.full(d.shape[0], x0, dtype=float)
    z = 1 / (2 - x) - 0.5  # z(0) = B(h(x0)) − B(h(0)), the paper's choice
    sup = np.abs(z).copy()
    escaped = np.zeros(x.shape, bool)
    per = int(round(hold / dt))

    def rhs(x, z, dk):
        xdot = -x + x**2 * (-KZ * z + dk)
        xdot[escaped] = 0.0
        return xdot, (z + 0.5) ** 2 * xdot  # ż = B'(h)·ḣ with the inverse barrier (γ term 0)

    for k in range(int(round(T / dt))):
        dk = d[:, k // per]
        a1, b1 = rhs(x, z, dk)
        a2, b2 = rhs(x + 0.5 * dt * a1, z + 0.5 * dt * b1, dk)
        a3, b3 = rhs(x + 0.5 * dt * a2, z + 0.5 * dt * b2, dk)
        a4, b4 = rhs(x + dt * a3, z + dt * b3, dk)
        x = x + dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
        z = z + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4)
        escaped |= ~(x >= x_escape)  # the solution ends there: z of that step is not kept
        sup[~escaped] = np.maximum(sup[~escaped], np.abs(z[~escaped]))
    return x, z, sup, escaped


@pytest.mark.parametrize("x0", [1.6, 0.5, -1.0])
def test_issf_case_study_bound_holds_over_a_sweep(x0):
    rng = np.random.default_rng(3)
    T, hold = 8.0, 0.05
    amps = np.array([0.1, 0.3, 0.49, 0.5, 0.9, 3.0, 10.0])
    n_seeds, per_amp = 8, 10
    blocks = int(T / hold) + 1
    # per amplitude: 8 uniform realizations, then +r and −r held constant (the extremes)
    d = np.concatenate([
        np.concatenate([r * rng.uniform(-1, 1, (n_seeds, blocks)),
                        np.full((1, blocks), r), np.full((1, blocks), -r)])
        for r in amps
    ])  # fmt: skip
    x, z, sup, escaped = _case_study(x0, d, hold, T)
    z0 = abs(1 / (2 - x0) - 0.5)
    ok = ~escaped
    np.testing.assert_allclose(z[ok], 0.5 * x[ok] / (2 - x[ok]), rtol=1e-6, atol=1e-5)
    assert (x < 2).all()  # safe for every realization
    bound = np.repeat([max(z0, alpha_u(r)) for r in amps], per_amp)
    assert (sup <= bound * (1 + 1e-9)).all(), (sup - bound).max()
    esc = escaped.reshape(len(amps), per_amp)
    assert not esc[amps < 1].any()  # for ‖d‖∞ < 1 x stays bounded too
    if x0 == 1.6:
        # not vacuous: under d ≡ +10 z settles at the stable root of
        # 4 K_z z² − (4d − 2) z + 1 = 0, 4.72, within 15 % of alpha_u(10) = 5.25
        i = (len(amps) - 1) * per_amp + n_seeds
        z_star = ((4 * 10 - 2) + np.sqrt((4 * 10 - 2) ** 2 - 16 * KZ)) / (8 * KZ)
        assert z[i] == pytest.approx(z_star, rel=1e-6)
        assert z_star > 0.85 * alpha_u(10.0)
    if x0 == -1.0:
        # ISSf is not ISS here: with d ≡ −r, r > 1, from x0 = −1 the state escapes to −∞
        # in finite time (u < −1/|x|) while z → −0.5 stays bounded
        assert esc[amps > 1, n_seeds + 1].all()
    assert (sup[escaped] <= max(z0, 0.5)).all()


# ---------------------------------------------------------------- sweeps


def _sweep(controllers, amps, holds, seeds=3, duration=40.0):
    base = make_run_config(world="analytic", duration=duration, record=False)
    return SweepConfig(base=base, amplitudes=amps, seeds=tuple(range(seeds)),
                       controllers=parse_controllers(controllers), holds=holds)  # fmt: skip


def test_vectorized_sweep_equals_the_one_run_loop_sweep():
    cfg = _sweep("pidb,pid:K1", (0.0, 10.0), (0.01, 0.1))
    fast = run_sweep(cfg)
    slow = run_sweep(cfg, vectorized=False)
    assert {r.path for r in fast.rows} == {"vectorized"}
    assert {r.path for r in slow.rows} == {"loop"}
    for a, b in zip(fast.rows, slow.rows, strict=True):
        assert (a.controller, a.hold_s, a.amplitude) == (b.controller, b.hold_s, b.amplitude)
        assert (a.violations, a.diverged, a.collisions, a.safe) == \
            (b.violations, b.diverged, b.collisions, b.safe)  # fmt: skip
        assert a.min_h_m == pytest.approx(b.min_h_m, rel=1e-9)
        assert (a.max_abs_z is None) == (b.max_abs_z is None)
        if a.max_abs_z is not None:
            assert a.max_abs_z == pytest.approx(b.max_abs_z, rel=1e-9)
    assert fast.alpha_u == slow.alpha_u


def test_cbf_qp_goes_through_the_loop_on_the_same_realizations():
    res = run_sweep(_sweep("cbf-qp", (0.0, 1.0), (0.1,), seeds=2, duration=15.0))
    assert [r.path for r in res.rows] == ["loop", "loop"]
    assert [r.n_seeds for r in res.rows] == [2, 2]
    assert all(r.max_abs_z is None and r.z_status == "no barrier" for r in res.rows)


# close to the lead (h(x0) = 2 m), so 2 s show violations, divergences and a collision
NEAR = dict(world="analytic", duration=2.0, initial=(20.0, 22.0, 46.0), record=False)


def _table(result):
    return [{k: v for k, v in asdict(r).items() if k != "wall_s"} for r in result.rows]


def test_workers_1_and_2_give_the_same_table():
    cfg = SweepConfig(
        base=make_run_config(**NEAR),
        amplitudes=(0.0, 3.0, 30.0),
        seeds=(0, 1),
        controllers=parse_controllers("pidb,pid,cbf-qp"),
        holds=(0.1, 1.0),
    )
    one = run_sweep(cfg, workers=1, vectorized=False)
    two = run_sweep(cfg, workers=2, vectorized=False)
    assert {r.path for r in two.rows} == {"loop"}
    assert _table(one) == _table(two)  # exactly: the same runs, in other processes
    assert one.alpha_u == two.alpha_u
    assert not all(r.safe for r in two.rows) and any(r.safe for r in two.rows)  # not vacuous
    assert any(r.diverged for r in two.rows) and any(r.collisions for r in two.rows)
    busy = [r for r in two.rows if r.amplitude > 0]
    assert all(r.wall_s > 0 for r in busy)  # the time its runs took, summed over workers


BREAKS = """
from bas_acc.controllers.pid import PID


class Breaks(PID):
    def step(self, observation, dt):
        if observation.t >= 0.5:
            raise RuntimeError("broken on purpose")
        return super().step(observation, dt)
"""


def test_a_run_that_fails_in_a_worker_stops_the_sweep_with_one_line(tmp_path, monkeypatch):
    (tmp_path / "sweep_breaks.py").write_text(BREAKS)
    monkeypatch.syspath_prepend(str(tmp_path))
    path = os.pathsep.join([str(tmp_path), *filter(None, [os.environ.get("PYTHONPATH")])])
    monkeypatch.setenv("PYTHONPATH", path)  # the pool's workers import it too
    controllers = parse_controllers("sweep_breaks:Breaks")
    cfg = SweepConfig(base=make_run_config(**NEAR), amplitudes=(1.0,), seeds=(0, 1, 2),
                      controllers=controllers, holds=(0.1,))  # fmt: skip
    point = re.escape("robustness run sweep_breaks:Breaks-K2 (hold 0.1 s, amplitude 1, seed ")
    why = (
        re.escape(
            ") failed: PluginError: controller 'sweep_breaks:Breaks' step raised RuntimeError: "
            "broken on purpose at t="
        )
        + r"\d+\.\d{3} s"
    )
    before = set(_children(os.getpid()))  # other tests' helpers (a Dask cluster...) may live on
    with pytest.raises(WorldError, match=f"^{point}[012]{why}$"):  # whichever seed fails first
        run_sweep(cfg, workers=2)
    assert not [p for p in set(_children(os.getpid())) - before if _alive(p)]  # workers gone


@pytest.mark.parametrize(
    ("controller", "amplitude", "hold"),
    [("pidb", 30.0, 0.1), ("cbf-qp", 30.0, 1.0), ("pid", 30.0, 1.0), ("idm", 3.0, 0.1)],
)
def test_min_h_and_z_seen_by_the_sweep_equal_the_runs_log(controller, amplitude, hold):
    """The loop path takes h from the world and z from the controller, not from a recorder:
    the numbers must be those the loop writes into a run's log."""
    spec = f"actuator:uniform(amp={amplitude}*M*g, hold={hold})"
    cfg = make_run_config(**NEAR, controller=controller, disturbances=(spec,))
    for seed in (0, 1):
        seen = bas_acc.robustness._loop_stats(cfg, seed)
        logged = bas_acc.robustness._run_stats(cfg, seed)
        assert seen[:3] == logged[:3]
        assert seen[3] == logged[3] or (np.isnan(seen[3]) and np.isnan(logged[3]))


def test_bad_axes_are_rejected_before_any_run():
    with pytest.raises(ConfigError, match="amplitudes must be numbers >= 0"):
        parse_floats("1,-2", "amplitudes")
    with pytest.raises(ConfigError, match="controller must be one of"):
        parse_controllers("pidb,lqr")
    with pytest.raises(ConfigError, match="controllers must be distinct"):
        parse_controllers("pidb,pidb:K2")
    with pytest.raises(ConfigError, match="shape must be one of uniform, gauss"):
        _sweep("pidb", (1.0,), (0.01,)).__class__(
            base=make_run_config(world="analytic"), amplitudes=(1.0,), seeds=(0,),
            controllers=parse_controllers("pidb"), shape="triangle(x=1)")  # fmt: skip


# ---------------------------------------------------------------- the command

ARGS = ["robustness", "--amplitudes", "0,1,10", "--seeds", "4", "--hold", "0.01,0.1",
        "--controllers", "pidb,pid", "--duration", "60"]  # fmt: skip


@pytest.fixture(scope="module")
def sweep_run(cli, tmp_path_factory):
    out = tmp_path_factory.mktemp("rob")
    res = cli(*ARGS, "-o", out, "--json")
    assert res.exit_code == 0, (res.output, res.exception)
    return out, res


def test_command_writes_the_table_plot_and_one_json_object(sweep_run):
    out, res = sweep_run
    obj = json.loads(res.stdout)  # exactly one JSON object on stdout
    assert res.stdout.count("\n") == 1
    with (out / "robustness.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    # one row per (controller, hold, amplitude), in that order
    keys = [(r["controller"], float(r["hold_s"]), float(r["amplitude"])) for r in rows]
    assert keys == [(c, h, a) for c in ("pidb-K2", "pid-K2") for h in (0.01, 0.1)
                    for a in (0.0, 1.0, 10.0)]  # fmt: skip
    assert all(int(r["n_seeds"]) == 4 for r in rows)
    assert len(obj["rows"]) == 12 and obj["files"]["csv"] == str(out / "robustness.csv")
    assert (out / "robustness.png").stat().st_size > 10_000
    assert json.loads((out / "robustness.json").read_text())["rows"] == obj["rows"]
    # ‖d‖∞ of the swept term in N/s: amplitude × M·g
    assert float(rows[2]["sup_norm"]) == pytest.approx(10 * 1650 * 9.81)


def test_pidb_k2_alpha_u_at_10_ms_hold_is_at_least_pids(sweep_run):
    obj = json.loads(sweep_run[1].stdout)
    alpha = {(a["controller"], a["hold_s"]): a for a in obj["alpha_u"]}
    # PID has no barrier and drives into the slower lead even undisturbed
    pid = alpha[("pid-K2", 0.01)]
    assert pid["alpha_u"] is None and pid["first_unsafe"] == 0.0
    pid_rows = [r for r in obj["rows"] if r["controller"] == "pid-K2"]
    assert all(r["violations"] == 4 and r["collisions"] == 4 for r in pid_rows)
    pidb = alpha[("pidb-K2", 0.01)]
    assert pidb["alpha_u"] is not None and pidb["alpha_u"] >= 1.0
    undisturbed = next(r for r in obj["rows"] if r["controller"] == "pidb-K2" and
                       r["amplitude"] == 0.0)  # fmt: skip
    assert undisturbed["safe"] and undisturbed["min_h_m"] > 0
    # and a diverging barrier state is a marked row, not NaN
    for r in obj["rows"]:
        if r["diverged"]:
            assert not r["safe"] and r["z_status"].startswith("diverged")


def test_bad_input_is_one_line_exit_2(cli, tmp_path):
    for extra in (["--amplitudes", "1,x"], ["--controllers", "lqr"], ["--channel", "lead"],
                  ["--seeds", "0"]):  # fmt: skip
        args = [*ARGS, "-o", str(tmp_path)]
        if extra[0] in args:
            args[args.index(extra[0]) + 1] = extra[1]
        else:
            args += extra
        res = cli(*args)
        assert res.exit_code == 2, (extra, res.output)
        assert res.stderr.startswith("error: ") and res.stderr.count("\n") == 1, res.stderr


@pytest.fixture
def no_sweep(monkeypatch):
    """Fail the test if the sweep starts: the outputs must be refused before."""

    def refuse(*args, **kwargs):
        raise AssertionError("the sweep ran")

    monkeypatch.setattr(bas_acc.robustness, "run_sweep", refuse)


def test_outputs_are_checked_before_any_run(cli, tmp_path, no_sweep, monkeypatch):
    monkeypatch.chdir(tmp_path)
    Path("FILE").write_text("mine\n")
    Path("run.toml").write_text("duration = 5.0\n")
    Path("d").mkdir()
    cases = [
        (["-o", "FILE/x"], "-o must be a path in a folder, got -o='FILE/x' ('FILE' is a file)"),
        (["-o", "FILE"], "-o must be a folder, got -o='FILE' (a file)"),
        (["-o", "out", "--plot", "FILE/p.png"],
         "--plot must be a path in a folder, got --plot='FILE/p.png' ('FILE' is a file)"),
        (["-o", "out", "--plot", "d"], "--plot must be a file path, got --plot='d' (a folder)"),
        (["-o", "out", "--config", "run.toml", "--plot", "run.toml"],
         "--plot must not be an input file, got --plot='run.toml' (the input 'run.toml'); "
         "refusing to write over it"),
        (["-o", ".", "--config", "robustness.json"],
         "-o must not be an input file, got -o='robustness.json' (the input "
         "'robustness.json'); refusing to write over it"),
        (["-o", "out", "--plot", "out/robustness.csv"],
         "--plot must not be the sweep's CSV, got --plot='out/robustness.csv'"),
    ]  # fmt: skip
    Path("robustness.json").write_text("duration = 5.0\n")  # a run TOML with that name
    for extra, message in cases:
        res = cli(*ARGS, *extra)
        assert res.exit_code == 2, (extra, res.output, res.exception)
        assert res.stderr == f"error: {message}\n", extra
    assert Path("FILE").read_text() == "mine\n"
    assert Path("run.toml").read_text() == Path("robustness.json").read_text() == "duration = 5.0\n"


def _children(pid: int) -> list[int]:
    """The processes whose parent is ``pid`` (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            if int(stat.rpartition(")")[2].split()[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rpartition(")")[2].split()[0] != "Z"


@pytest.mark.parametrize(
    ("workers", "signum", "code"),
    [(2, signal.SIGTERM, 143), (2, signal.SIGINT, 130), (1, signal.SIGTERM, 143)],
)
def test_a_signal_stops_the_sweep_within_seconds_and_leaves_no_process(
    tmp_path, workers, signum, code
):
    out, tmpdir = tmp_path / "sweep", tmp_path / "tmp"
    tmpdir.mkdir()
    path = os.pathsep.join([str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    env = dict(os.environ, TMPDIR=str(tmpdir), PYTHONPATH=path, PYTHONUNBUFFERED="1")
    # cbf-qp goes through the one-run loop (seconds a run): the workers are mid-run
    cmd = [sys.executable, "-m", "bas_acc.cli", "robustness", "--amplitudes", "1,3",
           "--seeds", "4", "--hold", "0.1", "--controllers", "cbf-qp", "--duration", "600",
           "--workers", str(workers), "-o", str(out)]  # fmt: skip
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        while len(_children(proc.pid)) < (workers if workers > 1 else 0) or not out.is_dir():
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "the sweep did not start within 60 s"
            time.sleep(0.01)
        workers_seen = _children(proc.pid)
        time.sleep(3.0)  # the workers have imported and are inside their first runs
        t0 = time.monotonic()
        proc.send_signal(signum)
        stdout, stderr = proc.communicate(timeout=60)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    name = signal.Signals(signum).name
    assert proc.returncode == code, stderr
    assert took < 5, f"took {took:.1f} s to stop"
    assert stdout == ""
    assert stderr == f"error: interrupted by {name} after 0 of 8 runs (nothing written)\n"
    assert not [p for p in workers_seen if _alive(p)], "worker processes left behind"
    assert list(out.iterdir()) == [] and list(tmpdir.iterdir()) == []


# A controller that, like qpsolvers' Clarabel wrapper (``except BaseException`` around the
# solver's set-up, re-raised as ProblemError) under cbf-qp's ``except Exception``, swallows
# whatever is raised inside its step; it sends the process SIGTERM from in there at step 50.
_SWALLOWING = """
import os, signal, time
from bas_acc.controllers.base import command_from_acceleration

STEPS_AFTER_SIGNAL = []


class Swallowing:
    options = ()

    def __init__(self, *, v_d, tau_d):
        self.k = 0

    def reset(self, observation):
        self.k = 0

    def step(self, observation, dt):
        self.k += 1
        if STEPS_AFTER_SIGNAL:
            STEPS_AFTER_SIGNAL[-1] += 1
        if self.k == 50:
            try:
                os.kill(os.getpid(), signal.SIGTERM)
                time.sleep(0.05)  # a handler that raises does so here, inside the try
            except BaseException:
                pass
            STEPS_AFTER_SIGNAL.append(0)
        return command_from_acceleration(observation, 0.0, dt)

    def internal_state(self):
        return {"z": None, "beta": None}
"""


def test_a_signal_inside_code_that_swallows_exceptions_still_ends_the_sweep(tmp_path, monkeypatch):
    """The CLI raises on a signal; inside the one-run loop the sweep defers it to the next
    whole step, so a library that catches BaseException cannot lose it (the --workers 1 hang).
    """
    import importlib

    from bas_acc.interrupt import Interrupted, signals_raise

    (tmp_path / "swallowing_ctrl.py").write_text(_SWALLOWING)
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("swallowing_ctrl")
    base = make_run_config(world="analytic", duration=60.0, record=False)
    cfg = SweepConfig(base=base, amplitudes=(1.0,), seeds=(0, 1), holds=(0.1,),
                      controllers=parse_controllers("swallowing_ctrl:Swallowing"))  # fmt: skip
    with signals_raise(), pytest.raises(Interrupted) as exc:
        run_sweep(cfg, workers=1)
    assert exc.value.signum == signal.SIGTERM
    assert exc.value.detail == "after 0 of 2 runs"
    assert module.STEPS_AFTER_SIGNAL == [0]  # the run ended after the step the signal came in


def test_import_is_light():
    code = (
        "import sys, bas_acc.cli.robustness; "
        "print(sorted(m for m in ('matplotlib', 'numba', 'rich', 'scipy', 'mcap')"
        " if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
