"""JUnit XML reports of headway checks, one testcase per log (written with junitparser).

A passing log is a plain testcase, a failing one carries a ``<failure>``
whose message is the first violation and whose text lists them all, and the
events that failed it (type ``headway_violation``; ``collision`` when only its
events fail it, a collision or an end by collision; ``iso15622`` or ``min_ttc`` when
only a standard asked for with ``check --iso15622``/``--min-ttc`` was left, named with
where and by how much), and a
log that could not be read or judged (``UNJUDGED``: truncated, no end event,
…) carries an ``<error>``, never a pass. CI systems (GitLab,
Jenkins, GitHub Actions reporters) show these as test results.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from bas_acc.analysis.headway import BadLog, EventFailure, HeadwayCheck
from bas_acc.outputs import write_atomic

__all__ = ["BadLog", "CLASSNAME", "write_junit"]

CLASSNAME = "bas_acc.check"


def _events(result: HeadwayCheck) -> tuple[EventFailure, ...]:
    """The failing events of a check (of every vehicle of a platoon's)."""
    own = getattr(result, "events", None)
    if own is not None:
        return tuple(own)
    return tuple(e for _, c in getattr(result, "checks", ()) for e in c.events)


def write_junit(
    results: Sequence[tuple[HeadwayCheck | BadLog, float]],
    out: str | Path,
    suite_name: str = "bas-acc check",
) -> Path:
    """Write ``(result, seconds)`` pairs to ``out`` as one JUnit testsuite; return the path."""
    from junitparser import Error, Failure, JUnitXml, TestCase, TestSuite

    suite = TestSuite(suite_name)
    for result, seconds in results:
        case = TestCase(result.path, CLASSNAME, round(float(seconds), 3))
        if isinstance(result, BadLog):
            err = Error(result.message, "bad_input")
            err.text = result.message
            case.result = [err]
        elif result.verdict == "unjudged":
            err = Error(result.message(), "unjudged")
            err.text = "\n".join(result.unjudged)
            case.result = [err]
        elif not result.passed:
            if result.counted:
                kind = "headway_violation"
            elif _events(result):
                kind = "collision"
            else:
                kind = result.departures[0].criterion
            fail = Failure(result.message(), kind)
            fail.text = "\n".join(
                [
                    *(
                        f"{v.start_s:.3f}-{v.end_s:.3f} s: min h={v.min_h_m:.3f} m"
                        f" (D={v.D_m:.3f} m, v={v.v_mps:.3f} m/s at t={v.t_min_s:.3f} s)"
                        + (" open" if v.open else "")
                        + (" excused" if v.excused else "")
                        + (" (from its violation events)" if v.evidence == "event" else "")
                        for v in result.violations
                    ),
                    *(e.text() for e in _events(result)),
                ]
            )
            if result.departures:
                fail.text = "\n".join(
                    [*([fail.text] if fail.text else []), *(d.text() for d in result.departures)]
                )
            if result.unjudged:
                fail.text += "\nunjudged: " + "; ".join(result.unjudged)
            case.result = [fail]
        suite.add_testcase(case)
    suite.update_statistics()
    xml = JUnitXml()
    xml.add_testsuite(suite)
    out = Path(out)
    return write_atomic(out, lambda target: xml.write(str(target), pretty=True), "junit")
