"""Plugins cannot take a run down with them: real `bas-acc` processes, plugins in a temp package.

The plugins (controllers and worlds that raise, exit, return garbage, print, block,
have a syntax error or a clock that goes back) are written into a package in a
temporary folder put on PYTHONPATH and named as ``package.module:Class``. Every
case checks what the user sees (the exit code, one ``error:`` line naming the plugin,
never a traceback, ``--json``'s stdout one object) and what the log says, read back
with bas_acc's reader and with the official ``mcap`` reader: an ``error`` end that
``check`` refuses, or an ``interrupted`` end when a signal stopped a step that did
not return. The processes of a group start together and are waited for afterwards,
so the file takes seconds, not one process's time per case.
"""

from __future__ import annotations

import csv
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.stream_reader import StreamReader
from typer.testing import CliRunner

from bas_acc.cli.commands import app
from bas_acc.log import read_log

ROOT = Path(__file__).resolve().parents[1]
PKG = "hostile_pkg"
AT = 1.0  # [s] a plugin misbehaves at its first step after this time
DT = 0.01  # [s] the analytic world's default control period
T_BAD = f"{AT + DT:.3f}"  # the time of that first step, as the messages print it

CONTROLLERS = textwrap.dedent(
    """
    import os
    import signal
    import sys
    import time
    from pathlib import Path

    from bas_acc.controllers.pid import PID

    AT = float(os.environ["HOSTILE_AT"])
    MARK = os.environ.get("HOSTILE_MARK")


    def blocking():
        if MARK:
            Path(MARK).write_text("blocked")


    class Raises(PID):
        def step(self, obs, dt):
            return 1 / 0 if obs.t > AT else super().step(obs, dt)


    class Unprintable(Exception):
        def __str__(self):
            raise RuntimeError("and cannot say why")


    class RaisesUnprintable(PID):
        def step(self, obs, dt):
            if obs.t > AT:
                raise Unprintable()
            return super().step(obs, dt)


    class RaisesInit(PID):
        def __init__(self, **kw):
            raise ValueError("no gains for you")


    class RaisesReset(PID):
        def reset(self, obs):
            raise RuntimeError("cannot reset")


    class ReturnsNone(PID):
        def step(self, obs, dt):
            return None if obs.t > AT else super().step(obs, dt)


    class ReturnsStr(PID):
        def step(self, obs, dt):
            return "fast" if obs.t > AT else super().step(obs, dt)


    class ReturnsNaN(PID):
        def step(self, obs, dt):
            c = super().step(obs, dt)
            return c._replace(u=float("nan")) if obs.t > AT else c


    class Exits(PID):
        def step(self, obs, dt):
            if obs.t > AT:
                sys.exit(0)
            return super().step(obs, dt)


    class Prints(PID):
        def step(self, obs, dt):
            print("hello from the plugin")
            os.write(1, b"raw fd 1\\n")
            return super().step(obs, dt)


    class NoStep:
        name = "nostep"

        def __init__(self, **kw):
            pass

        def reset(self, obs):
            pass


    class Sleepy(PID):
        def step(self, obs, dt):
            if obs.t > AT:
                blocking()
                time.sleep(1e9)
            return super().step(obs, dt)


    class Busy(PID):
        def step(self, obs, dt):
            if obs.t > AT:
                blocking()
                while True:
                    pass
            return super().step(obs, dt)


    class Deaf(PID):
        # stuck where no signal reaches it, as in a C call that never returns
        def step(self, obs, dt):
            if obs.t > AT:
                signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
                blocking()
                time.sleep(1e9)
            return super().step(obs, dt)
    """
)
WORLDS = textwrap.dedent(
    """
    import os

    from bas_acc.cosim.analytic import AnalyticWorld

    AT = float(os.environ["HOSTILE_AT"])


    class BackClock(AnalyticWorld):
        def observe(self):
            s = super().observe()
            return s._replace(t=s.t - 2 * self.dt) if s.t > AT else s


    class RaisesStep(AnalyticWorld):
        def step(self):
            if self.observe().t > AT:
                raise KeyError("lane")
            return super().step()


    class NoneObserve(AnalyticWorld):
        def observe(self):
            s = super().observe()
            return None if s.t > AT else s
    """
)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("hostile_site")
    pkg = root / PKG
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "ctrl.py").write_text(CONTROLLERS)
    (pkg / "world.py").write_text(WORLDS)
    (pkg / "broken.py").write_text("def oops(:\n    pass\n")
    (pkg / "noisy.py").write_text(  # prints when imported: in the parent, checking the spec
        "print('imported noisily')\nfrom bas_acc.controllers.pid import PID as Noisy\n"
    )
    return root


def _env(site: Path, tmpdir: Path, **extra: str) -> dict[str, str]:
    tmpdir.mkdir(exist_ok=True)
    path = os.pathsep.join([str(site), str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])])
    env = dict(os.environ, PYTHONPATH=path, TMPDIR=str(tmpdir), HOSTILE_AT=str(AT),
               PYTHONUNBUFFERED="1")  # fmt: skip
    env.update(extra)
    return env


def _start(site: Path, folder: Path, *args: str, **extra: str) -> subprocess.Popen:
    folder.mkdir(parents=True, exist_ok=True)
    return subprocess.Popen(
        [sys.executable, "-m", "bas_acc.cli", *args],
        cwd=folder,
        env=_env(site, folder / "tmp", **extra),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # noqa: PLW1509
    )


def _finish(proc: subprocess.Popen, timeout: float = 120.0) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out, err


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert "Traceback" not in err and len(lines) == 1, err
    return lines[0]


def _events_official(path: Path) -> list[dict]:
    """``/events`` as the official mcap reader reads them (summary and index included)."""
    with path.open("rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None  # finished: not a truncated file
        return [json.loads(m.data) for _s, _c, m in reader.iter_messages(topics=["/events"])]


def _check(path: Path) -> tuple[int, str]:
    """``bas-acc check`` of ``path`` (in this process: it only reads the log)."""
    result = CliRunner().invoke(app, ["check", str(path)])
    return result.exit_code, result.output


# -- a plugin that fails ------------------------------------------------------------------

CTRL = f"{PKG}.ctrl"
FAILS = {
    # case: (the run's options, the line on stderr, whether a log is written)
    "step raises": (
        ["--controller", f"{CTRL}:Raises"],
        f"controller '{CTRL}:Raises' step raised ZeroDivisionError: division by zero "
        f"at t={T_BAD} s",
        True,
    ),
    "step raises what cannot print itself": (
        ["--controller", f"{CTRL}:RaisesUnprintable"],
        f"controller '{CTRL}:RaisesUnprintable' step raised Unprintable: (its message could "
        f"not be printed) at t={T_BAD} s",
        True,
    ),
    "constructor raises": (
        ["--controller", f"{CTRL}:RaisesInit"],
        f"controller '{CTRL}:RaisesInit' constructor raised ValueError: no gains for you",
        False,
    ),
    "reset raises": (
        ["--controller", f"{CTRL}:RaisesReset"],
        f"controller '{CTRL}:RaisesReset' reset raised RuntimeError: cannot reset",
        True,
    ),
    "step returns None": (
        ["--controller", f"{CTRL}:ReturnsNone"],
        f"controller '{CTRL}:ReturnsNone' step returned None, expected a Command at t={T_BAD} s",
        True,
    ),
    "step returns a string": (
        ["--controller", f"{CTRL}:ReturnsStr"],
        f"controller '{CTRL}:ReturnsStr' step returned str 'fast', expected a Command "
        f"at t={T_BAD} s",
        True,
    ),
    "step returns NaN": (
        ["--controller", f"{CTRL}:ReturnsNaN"],
        f"controller '{CTRL}:ReturnsNaN' step returned a Command with u=nan, expected a finite "
        f"number at t={T_BAD} s",
        True,
    ),
    "step calls sys.exit(0)": (
        ["--controller", f"{CTRL}:Exits"],
        f"controller '{CTRL}:Exits' step called sys.exit(0) at t={T_BAD} s",
        True,
    ),
    "no step": (
        ["--controller", f"{CTRL}:NoStep"],
        f"controller '{CTRL}:NoStep' ({CTRL}:NoStep) is not a controller: it lacks step "
        "(see bas_acc.controllers.base.Controller)",
        False,
    ),
    "syntax error": (
        ["--controller", f"{PKG}.broken:Oops"],
        f"controller '{PKG}.broken:Oops' cannot be loaded: SyntaxError: invalid syntax "
        "(broken.py, line 1)",
        False,
    ),
    "world clock goes back": (
        ["--world", f"{PKG}.world:BackClock"],
        # the world's t is 2 dt behind once past AT: from AT (the last good step) to AT - dt
        f"world '{PKG}.world:BackClock' step moved its clock from t={AT:.3f} s to "
        f"t={AT - DT:.3f} s, expected t={AT + DT:.3f} s (one step of dt={DT:g} s)",
        True,
    ),
    "world observe returns None": (
        ["--world", f"{PKG}.world:NoneObserve"],
        # after the step from AT: the run's time is still that step's
        f"world '{PKG}.world:NoneObserve' observe returned None, expected a WorldSnapshot "
        f"at t={AT:.3f} s",
        True,
    ),
    "world step raises": (
        ["--world", f"{PKG}.world:RaisesStep"],
        f"world '{PKG}.world:RaisesStep' step raised KeyError: 'lane' at t={T_BAD} s",
        True,
    ),
}


@pytest.fixture(scope="module")
def failed_runs(site, tmp_path_factory) -> dict[str, tuple[int, str, str, Path, tuple[int, str]]]:
    """Every case of FAILS run at once, then `check` of each log."""
    base = tmp_path_factory.mktemp("fails")
    procs = {}
    for i, (case, (options, _line, _log)) in enumerate(FAILS.items()):
        folder = base / f"c{i}"
        procs[case] = (folder, _start(site, folder, "run", *options, "--duration", "3",
                                      "-o", "run.mcap", "--json"))  # fmt: skip
    results = {}
    for case, (folder, proc) in procs.items():
        path = folder / "run.mcap"
        results[case] = (*_finish(proc), path, _check(path) if path.exists() else None)
    return results


@pytest.mark.parametrize("case", list(FAILS))
def test_a_failing_plugin_is_one_line_and_a_log_that_ends_with_error(failed_runs, case):
    code, out, err, path, check = failed_runs[case]
    _options, line, logged = FAILS[case]
    assert (code, out) == (2, "")  # --json prints nothing for a failed run
    assert _one_line(err) == f"error: {line}"
    assert path.exists() == logged
    if not logged:  # refused before anything ran
        return
    log = read_log(path)
    assert not log.truncated, log.warnings
    kinds = [(e["kind"], e["detail"].get("reason")) for e in log.events]
    assert kinds[-2:] == [("error", None), ("end", "error")], kinds
    assert log.events[-2]["detail"]["message"] == line
    official = _events_official(path)
    assert [(e["kind"], e["detail"].get("reason")) for e in official[-2:]] == kinds[-2:]
    assert official[-2]["detail"]["message"] == line
    check_code, check_text = check
    assert check_code == 2, check_text  # never a verdict
    if case != "reset raises":  # the run has steps: check says why it cannot judge
        assert check_text.startswith("UNJUDGED "), check_text
        assert "ended early (error)" in check_text, check_text


def test_plugin_output_never_reaches_the_json_stdout(site, tmp_path):
    run = _start(site, tmp_path / "run", "run", "--controller", f"{CTRL}:Prints",
                 "--duration", "0.05", "-o", "run.mcap", "--json")  # fmt: skip
    sweep = _start(site, tmp_path / "sweep", "robustness", "--controllers", f"{CTRL}:Prints",
                   "--seeds", "1", "--amplitudes", "0", "--duration", "0.05", "-o", "out",
                   "--json")  # fmt: skip
    spec = tmp_path / "batch" / "spec.toml"
    spec.parent.mkdir()
    spec.write_text(BATCH_SPEC.replace("60.0", "0.05").format(controller=f"{PKG}.noisy:Noisy"))
    batch = _start(site, tmp_path / "batch", "batch", str(spec), "--workers", "1", "-o", "out",
                   "--json")  # fmt: skip
    for proc, key in ((run, "duration_s"), (sweep, "sweep")):
        code, out, err = _finish(proc)
        assert code == 0, err
        assert key in json.loads(out)  # the whole stdout is one JSON object
        assert "hello from the plugin" in err and "raw fd 1" in err  # its output: on stderr
    code, out, err = _finish(batch)
    assert code == 0, err
    assert json.loads(out)["ok"] == 1 and "imported noisily" in err
    steps = round(0.05 / DT) + 1
    assert read_log(tmp_path / "run" / "run.mcap").counts["/ego/state"] == steps


def test_robustness_and_batches_report_a_failing_plugin(site, tmp_path):
    sweep = _start(site, tmp_path / "sweep", "robustness", "--controllers", f"{CTRL}:Exits",
                   "--seeds", "1", "--amplitudes", "0", "--duration", "3", "-o", "out")  # fmt: skip
    spec = tmp_path / "batch" / "spec.toml"
    spec.parent.mkdir()
    spec.write_text(textwrap.dedent(f"""
        [batch]
        name = "hostile"
        [base]
        world = "analytic"
        duration = 2.0
        [axes]
        controller = ["pid", "{CTRL}:Raises", "{CTRL}:ReturnsNone"]
    """))  # fmt: skip
    batch = _start(site, tmp_path / "batch", "batch", str(spec), "--workers", "2", "-o", "out")
    code, _out, err = _finish(sweep)
    assert code == 2
    assert (
        _one_line(err) == f"error: controller '{CTRL}:Exits' step called sys.exit(0) at t={T_BAD} s"
    )
    code, _out, err = _finish(batch)
    assert "Traceback" not in err, err
    with (tmp_path / "batch/out/results.csv").open() as f:
        rows = {r["controller"]: r for r in csv.DictReader(f)}
    assert rows["pid"]["status"] == "ok"  # the batch went on
    assert rows[f"{CTRL}:Raises"]["status"] == "failed"
    assert rows[f"{CTRL}:Raises"]["error"] == (
        f"PluginError: controller '{CTRL}:Raises' step raised ZeroDivisionError: "
        f"division by zero at t={T_BAD} s"
    )
    assert rows[f"{CTRL}:ReturnsNone"]["error"] == (
        f"PluginError: controller '{CTRL}:ReturnsNone' step returned None, expected a Command "
        f"at t={T_BAD} s"
    )


BATCH_SPEC = """
[batch]
name = "hostile"
[base]
world = "analytic"
duration = 60.0
[axes]
controller = ["{controller}"]
"""

# -- a plugin whose step does not return ---------------------------------------------------

LIVENESS_S = 15.0  # [s] the process is gone this soon after the signal (a bound, not a speed)
STUCK = {
    # case: (the run's options, the signals, the exit code, the start of the stderr line)
    "time.sleep, SIGTERM": (["--controller", f"{CTRL}:Sleepy"], [signal.SIGTERM], 143,
                            f"error: interrupted by SIGTERM at t={T_BAD[:-1]} s, in controller "
                            f"'{CTRL}:Sleepy' step; the log ends there: "),
    "busy loop, two SIGINTs": (["--controller", f"{CTRL}:Busy"], [signal.SIGINT, signal.SIGINT],
                               130, f"error: interrupted by SIGINT at t={T_BAD[:-1]} s, in "
                               f"controller '{CTRL}:Busy' step; the log ends there: "),
    "deaf to signals, SIGTERM": (["--controller", f"{CTRL}:Deaf"], [signal.SIGTERM], 143,
                                 "error: interrupted by SIGTERM: the work did not stop "
                                 f"(controller '{CTRL}:Deaf' step did not return; the log ends "
                                 f"at t={T_BAD[:-1]} s: "),
    "deaf to signals in SUMO, SIGTERM": (
        ["--world", "sumo", "--controller", f"{CTRL}:Deaf"], [signal.SIGTERM], 143,
        "error: interrupted by SIGTERM: the work did not stop "
        f"(controller '{CTRL}:Deaf' step did not return; the log ends at t={T_BAD[:-1]} s: "),
}  # fmt: skip


@pytest.fixture(scope="module")
def stuck_runs(site, tmp_path_factory) -> dict[str, tuple[float, int, str, Path, Path]]:
    """Every case of STUCK at once: signalled once blocked; how long each took to exit."""
    base = tmp_path_factory.mktemp("stuck")
    started = {}
    for i, (case, (options, _sigs, _code, _line)) in enumerate(STUCK.items()):
        folder = base / f"s{i}"
        mark = folder / "blocked"
        proc = _start(site, folder, "run", *options, "--duration", "60", "-o", "run.mcap",
                      HOSTILE_MARK=str(mark))  # fmt: skip
        started[case] = (folder, mark, proc)
    folder = base / "batch"  # a batch whose run blocks: its worker's watchdog ends it
    folder.mkdir()
    (folder / "spec.toml").write_text(BATCH_SPEC.format(controller=f"{CTRL}:Sleepy"))
    mark = folder / "blocked"
    proc = _start(site, folder, "batch", "spec.toml", "--workers", "1", "-o", "out",
                  HOSTILE_MARK=str(mark))  # fmt: skip
    started["batch"] = (folder, mark, proc)
    results = {}
    deadline = time.monotonic() + 90
    waiting = dict(started)
    sent: dict[str, float] = {}
    while waiting and time.monotonic() < deadline:  # signal each as soon as it blocks
        for case, (_folder, mark, proc) in list(waiting.items()):
            if mark.exists() or proc.poll() is not None:
                for k, signum in enumerate(STUCK[case][1] if case in STUCK else [signal.SIGTERM]):
                    if k:
                        time.sleep(0.3)
                    proc.send_signal(signum)
                sent[case] = time.monotonic()
                del waiting[case]
        time.sleep(0.02)
    assert not waiting, f"{sorted(waiting)}: the plugin never blocked"
    gone: dict[str, float] = {}  # when each process was seen gone
    until = max(sent.values()) + LIVENESS_S + 30
    while len(gone) < len(started) and time.monotonic() < until:
        for case, (_folder, _mark, proc) in started.items():
            if case not in gone and proc.poll() is not None:
                gone[case] = time.monotonic()
        time.sleep(0.02)
    for case, (folder, _mark, proc) in started.items():
        if case not in gone:  # past the bound: its test fails on `took`
            proc.kill()
        code, _out, err = _finish(proc)
        took = gone.get(case, float("inf")) - sent[case]
        results[case] = (took, code, err, folder / "run.mcap", folder)
    return results


def test_a_signal_stops_a_batch_whose_run_does_not_return(stuck_runs):
    took, code, err, _path, folder = stuck_runs["batch"]
    assert took < LIVENESS_S, f"still running {took:.1f} s after the signal"
    assert code == 143, err
    assert "Traceback" not in err, err
    assert (
        err.strip().splitlines()[-1].startswith("error: interrupted by SIGTERM after 0 of 1 runs")
    ), err
    assert not list((folder / "out").rglob("*.tmp"))  # its unfinished log is gone
    assert not list((folder / "out").rglob("*.mcap"))


@pytest.mark.parametrize("case", list(STUCK))
def test_a_signal_stops_a_step_that_does_not_return(site, stuck_runs, case):
    took, code, err, path, folder = stuck_runs[case]
    _options, _signals, want_code, start = STUCK[case]
    signame = "SIGINT" if want_code == 130 else "SIGTERM"
    assert took < LIVENESS_S, f"{case}: still running {took:.1f} s after the signal"
    assert code == want_code, err
    line = _one_line(err)
    assert line.startswith(start), line
    assert line.rstrip(")").endswith(str(path.name)), line
    log = read_log(path)
    assert not log.truncated, log.warnings
    end = log.events[-1]
    assert (end["kind"], end["detail"]["reason"], end["detail"]["signal"]) == (
        "end", "interrupted", signame)  # fmt: skip
    assert end["t"] == pytest.approx(AT + DT, abs=1e-9)
    official = _events_official(path)
    assert (official[-1]["kind"], official[-1]["detail"]["reason"]) == ("end", "interrupted")
    check_code, check_text = _check(path)
    assert check_code == 2 and check_text.startswith("UNJUDGED "), check_text
    assert list((folder / "tmp").iterdir()) == []  # no temporary folder left (SUMO's)


def test_sigkill_of_a_stuck_run_leaves_a_readable_start_of_the_log(site, tmp_path):
    """SIGKILL cannot be caught: the log's header and `run` metadata are on disk from the start."""
    mark = tmp_path / "blocked"
    proc = _start(site, tmp_path, "run", "--controller", f"{CTRL}:Sleepy", "--duration", "60",
                  "-o", "run.mcap", HOSTILE_MARK=str(mark), HOSTILE_AT="0.2")  # fmt: skip
    deadline = time.monotonic() + 60
    while not mark.exists():
        assert proc.poll() is None and time.monotonic() < deadline, proc.communicate()
        time.sleep(0.02)
    proc.kill()
    _finish(proc)
    path = tmp_path / "run.mcap"
    records = []
    with path.open("rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                records.append(record)
        except Exception:  # noqa: BLE001, S110 - the file ends mid-way: SIGKILL
            pass
    run = [r for r in records if type(r).__name__ == "Metadata" and r.name == "run"]
    assert len(run) == 1 and json.loads(run[0].metadata["config"])["controller"] == f"{CTRL}:Sleepy"
    code, text = _check(path)
    assert code == 2 and re.search(r"truncated", text), text  # never a verdict
