"""bas_acc.testing: the assertion, the acc_run fixture, and the README example run verbatim."""

from __future__ import annotations

import importlib.metadata
import re
from pathlib import Path

import pytest

from bas_acc.errors import LogError
from bas_acc.log import read_log
from bas_acc.testing import acc_run, assert_no_headway_violation  # noqa: F401  (fixture)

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
