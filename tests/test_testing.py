"""bas_acc.testing: the assertion, the plugin checkers, the acc_run fixture, the README example."""

from __future__ import annotations

import importlib
import importlib.metadata
import math
import random
import re
from pathlib import Path

import numpy as np
import pytest

from bas_acc.controllers import Command, Observation
from bas_acc.cosim.analytic import AnalyticWorld
from bas_acc.cosim.world import WorldEvent
from bas_acc.errors import ConfigError, LogError
from bas_acc.log import read_log
from bas_acc.plugins import PluginError
from bas_acc.testing import (  # noqa: F401  (acc_run: the fixture)
    acc_run,
    assert_no_headway_violation,
    check_controller,
    check_world,
)

pytest_plugins = ["pytester"]

README = Path(__file__).resolve().parents[1] / "README.md"
BEGIN, END = "<!-- example:testing -->", "<!-- /example -->"


def test_pid_violation_message_says_when_how_long_how_deep(acc_run):  # noqa: F811
    log = acc_run(controller="pid", duration=60)
    with pytest.raises(AssertionError) as info:
        assert_no_headway_violation(log)
    text = str(info.value)
    m = re.fullmatch(
        r"headway violated at t=(\d+\.\d\d) s for (\d+\.\d\d) s(?: \(still violated at the end\))?,"
        r" min h=(-\d+\.\d\d) m \(D=-?\d+\.\d\d m, v=\d+\.\d\d m/s at t=\d+\.\d\d s, tau=1\.8 s\)"
        r" in 01-paper-pid\.mcap; collision at t=(\d+\.\d{3}) s \(ego hit lead\)",
        text,
    )
    assert m, text
    # independent: the first step with h = D - 1.8 v <= 0, from the arrays of the log
    gap, ego = log.topic("/acc/gap"), log.topic("/ego/state")
    h = gap["D"] - 1.8 * ego["v"][: gap["D"].size]
    assert float(m.group(1)) == pytest.approx(gap["t"][(h <= 0).argmax()], abs=0.005)
    assert float(m.group(3)) == pytest.approx(h.min(), abs=0.005)
    # the collision the run's event names: the first step with no gap left (D <= 0)
    assert float(m.group(4)) == pytest.approx(gap["t"][(gap["D"] <= 0).argmax()], abs=5e-4)


def test_pidb_k2_passes_from_a_path_too(acc_run):  # noqa: F811
    log = acc_run(controller="pidb", gains="K2", duration=30)
    assert_no_headway_violation(log)
    assert_no_headway_violation(str(log.path))
    assert_no_headway_violation(log.path, tau=1.8, grace=0.5)
    assert read_log(log.path).run_config["controller"] == "pidb"
    with pytest.raises(AssertionError, match=r"^headway violated at t="):
        assert_no_headway_violation(log, tau=4.0)  # a stricter headway than it was run with


def readme_example() -> str:
    text = README.read_text() if README.is_file() else ""
    if BEGIN not in text or END not in text:
        pytest.fail(f"README.md has no {BEGIN} ... {END} block with the testing example")
    block = text.split(BEGIN, 1)[1].split(END, 1)[0]
    code = re.search(r"```python\n(.*?)```", block, re.S)
    assert code, "the example block has no ```python code fence"
    return code.group(1)


def test_readme_example_runs_verbatim(pytester):
    pytester.makepyfile(test_readme_example=readme_example())
    installed = any(
        ep.name == "bas_acc" for ep in importlib.metadata.entry_points(group="pytest11")
    )
    args = [] if installed else ["-p", "bas_acc.testing"]
    result = pytester.runpytest_inprocess(*args, "-q", "-p", "no:cacheprovider")
    result.assert_outcomes(passed=1)


def test_a_log_that_cannot_be_certified_fails_the_assertion(acc_run, tmp_path):  # noqa: F811
    log = acc_run(world="analytic", controller="pidb", duration=3)
    assert_no_headway_violation(log)
    data = log.path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])  # the run's first half, no end event
    with pytest.raises(AssertionError, match=r"^cannot certify cut\.mcap: truncated at t=") as info:
        assert_no_headway_violation(cut)
    assert str(info.value).endswith(" s of 3 s (no end event)")
    damaged = bytearray(data)
    damaged[len(data) // 3] ^= 0x01
    cut.write_bytes(bytes(damaged))
    with pytest.raises(LogError, match=r"^cut\.mcap: corrupt "):
        assert_no_headway_violation(cut)


# ------------------------------------------------------------------ the plugin checkers
# Each class below breaks one rule; the checker must name the class and the rule.
EXAMPLE_SRC = Path(__file__).resolve().parents[1] / "examples" / "controller-plugin" / "src"


def ref(cls: type) -> str:
    """How bas_acc names a class that no entry point registers: ``module:Class``."""
    return f"{cls.__module__}:{cls.__qualname__}"


class Counting:
    """A controller whose command is its step count: ``reset`` forgets to restart it."""

    name = "counting"

    def __init__(self, *, v_d: float, tau_d: float) -> None:
        self.n = 0

    def reset(self, observation: Observation) -> None:
        pass

    def step(self, observation: Observation, dt: float) -> Command:
        self.n += 1
        return Command(u=float(self.n), F=observation.F, a_cmd=0.0)

    def internal_state(self) -> dict[str, float | None]:
        return {"z": None, "beta": None}


class ReturnsNone(Counting):
    def step(self, observation, dt):
        return None


class NaNOnFreeRoad(Counting):
    def step(self, observation, dt):
        u = math.nan if observation.D is None else 0.0
        return Command(u=u, F=observation.F, a_cmd=0.0)


class NoTauD(Counting):
    def __init__(self, *, v_d: float) -> None:
        self.n = 0


class StateNotADict(Counting):
    def reset(self, observation):
        self.n = 0

    def internal_state(self):
        return ("z", None)


class BadBarrier(StateNotADict):
    def internal_state(self):
        return {"z": None, "beta": None}

    def barrier_state(self):
        return "z"


class NoStep:
    def reset(self, observation):
        pass


@pytest.fixture
def linear_cth(monkeypatch):
    monkeypatch.syspath_prepend(str(EXAMPLE_SRC))
    return importlib.import_module("bas_acc_linear_cth").LinearCTH


def test_the_example_plugins_controller_passes_with_its_options_checked(linear_cth):
    check_controller(linear_cth)
    check_controller(linear_cth, k1=0.3, s0=4.0)
    with pytest.raises(ConfigError, match=re.escape("k1 must be > 0 [1/s²], got k1=-1")):
        check_controller(linear_cth, k1=-1)
    with pytest.raises(ConfigError, match=re.escape(
        "controller 'bas_acc_linear_cth:LinearCTH' takes k1, k2, kv, s0, a_max, a_brake, "
        "got gains='K1'"
    )):  # fmt: skip
        check_controller(linear_cth, gains="K1")


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (ReturnsNone, "step returned None, expected a Command at t=0.000 s"),
        (
            NaNOnFreeRoad,
            "step with no lead (D=None) returned a Command with u=nan, "
            "expected a finite number at t=0.000 s",
        ),  # fmt: skip
        (
            NoTauD,
            "constructor raised TypeError: NoTauD.__init__() got an unexpected keyword "
            "argument 'tau_d'",
        ),  # fmt: skip
        (StateNotADict, "internal_state returned tuple ('z', None), expected a dict"),
        (BadBarrier, "barrier_state gave (z, beta) = 'z', expected two numbers or None"),
    ],
)
def test_check_controller_names_the_plugin_and_the_rule(cls, message):
    with pytest.raises(PluginError, match="^" + re.escape(f"controller {ref(cls)!r} {message}")):
        check_controller(cls)


def test_check_controller_finds_a_reset_that_does_not_restart_the_controller():
    # u = the step count: two direct steps (n = 1, 2), then the checker's first run in the
    # loop, 10 s at dt = 0.01 s and its step at t = 0 (n = 3 ... 1003); the run after reset
    # starts at n = 1004 where the first started at 3
    first = 3
    again = first + round(10.0 / 0.01) + 1
    with pytest.raises(PluginError, match="^" + re.escape(
        f"controller {ref(Counting)!r} reset did not restart it: the same start then gave "
        f"u={float(again)!r} where the first run gave u={float(first)!r} (a controller is a "
        "function of its observations and of its own state, which reset restarts) at t=0.000 s"
    ) + "$"):  # fmt: skip
        check_controller(Counting)


def test_check_controller_refuses_a_class_without_step():
    with pytest.raises(ConfigError, match=re.escape(
        f"controller {ref(NoStep)!r} ({ref(NoStep)}) is not a controller: it lacks step "
        "(see bas_acc.controllers.base.Controller)"
    )):  # fmt: skip
        check_controller(NoStep)


def test_check_controller_warns_of_a_controller_without_a_name():
    class Nameless(StateNotADict):
        name = None

        def internal_state(self):
            return {"z": None}

    with pytest.warns(UserWarning) as record:
        check_controller(Nameless)
    texts = sorted({str(w.message) for w in record})
    assert texts == [
        f"controller {ref(Nameless)!r} has no name (a str class attribute)",
        f"controller {ref(Nameless)!r} internal_state() has no z or beta (None if it has no "
        "barrier state): ['z']",
    ]


class StuckClock(AnalyticWorld):
    def step(self):
        events = super().step()
        self._t -= self.dt
        return events


class ResetLies(AnalyticWorld):
    def reset(self, *, seed=None):
        return super().reset(seed=seed)._replace(ego_v=0.0)


class Unseeded(AnalyticWorld):
    def reset(self, *, seed=None):
        self.initial = (*self.initial[:2], 150.0 + random.Random().random())  # no seed: OS entropy
        return super().reset(seed=seed)


class IgnoresTheFollower(AnalyticWorld):
    def apply(self, follower):
        super().apply(follower._replace(v=follower.v + 1.0))


class BadEvent(AnalyticWorld):
    def step(self):
        return [*super().step(), WorldEvent(self._t, "crash")]


class NumpyClock(AnalyticWorld):
    def observe(self):
        s = super().observe()
        return s._replace(t=np.float64(s.t))


class Bare:
    def reset(self, *, seed=None):
        pass


def test_the_analytic_world_passes():
    check_world(AnalyticWorld)
    check_world(AnalyticWorld, initial=(10.0, 30.0, 60.0), dt=0.05)


@pytest.mark.parametrize(
    ("cls", "message"),
    [
        (
            StuckClock,
            "step moved its clock from t=0.000 s to t=0.000 s, expected t=0.010 s "
            "(one step of dt=0.01 s)",
        ),  # fmt: skip
        (ResetLies, "observe after reset returned WorldSnapshot(t=0.0, ego_x=0.0, ego_v=18.0"),
        (Unseeded, "reset is not reproducible: reset(seed=3) again differs at step 0: "),
        (
            IgnoresTheFollower,
            "step left the follower at x=0.18 m, v=19.0 m/s, where apply put "
            "it at x=0.18 m, v=18.0 m/s (the loop moves the follower; the world "
            "follows) at t=0.000 s",
        ),  # fmt: skip
        (
            BadEvent,
            "step returned the event WorldEvent WorldEvent(t=0.01, kind='crash', "
            "detail=None), expected a WorldEvent(t, kind in collision, end, ",
        ),  # fmt: skip
    ],
)
def test_check_world_names_the_plugin_and_the_rule(cls, message):
    with pytest.raises(PluginError, match="^" + re.escape(f"world {ref(cls)!r} {message}")):
        check_world(cls)


def test_check_world_refuses_a_class_that_is_not_a_world():
    with pytest.raises(ConfigError, match="^" + re.escape(
        f"world {ref(Bare)!r} ({ref(Bare)}) is not a world: it lacks options, "
        "simulator_models, scripted_lead, run_defaults, resolve_options, from_config, "
        "attachments, metadata, observe, apply, step, close, __enter__, __exit__ "
        "(subclass bas_acc.cosim.world.BaseWorld)"
    )):  # fmt: skip
        check_world(Bare)


def test_check_world_warns_of_numbers_that_are_not_plain_floats():
    with pytest.warns(UserWarning) as record:
        check_world(NumpyClock)
    assert sorted(str(w.message) for w in record) == [
        f"world {ref(NumpyClock)!r} {call} returned a snapshot with t a float64, expected float "
        "(plain records)"
        for call in ("observe", "reset")
    ]
