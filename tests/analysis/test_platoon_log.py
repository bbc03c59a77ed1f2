"""bas_acc.analysis.platoon_log.string_of: the string's gains and verdict by hand."""

from __future__ import annotations

import numpy as np
import pytest

from bas_acc.analysis.platoon_log import STRING_TOLERANCE, string_of, string_unstable_reason

LEAD = np.array([10.0, 11.0, 10.0, 9.0, 10.0])  # deviations 0, 1, 0, -1, 0


def test_a_damping_string_is_stable_with_the_gains_by_hand():
    f1 = 10.0 + 0.5 * (LEAD - 10.0)  # halves the lead's deviation
    f2 = 20.0 + 0.25 * (LEAD - 10.0)  # halves f1's, about another mean
    s = string_of(["lead", "f1", "f2"], [LEAD, f1, f2])
    assert s["first"] == "lead" and s["last"] == "f2" and s["samples"] == 5
    assert s["amplification_peak"] == pytest.approx(0.25)
    assert s["amplification_l2"] == pytest.approx(0.25)
    assert [(p["from"], p["to"]) for p in s["pairs"]] == [("lead", "f1"), ("f1", "f2")]
    assert all(p["amplification_peak"] == pytest.approx(0.5) for p in s["pairs"])
    assert s["stable"] is True and s["unjudged"] is None


def test_one_amplifying_pair_makes_the_string_unstable():
    f1 = 10.0 + 0.5 * (LEAD - 10.0)
    f2 = 10.0 + 0.9 * (LEAD - 10.0)  # f1 → f2 amplifies 1.8×, lead → f2 does not
    s = string_of(["lead", "f1", "f2"], [LEAD, f1, f2])
    assert s["amplification_peak"] == pytest.approx(0.9)
    assert s["pairs"][1]["amplification_l2"] == pytest.approx(1.8)
    assert s["stable"] is False
    reason = string_unstable_reason({**s, "tolerance": STRING_TOLERANCE})
    assert reason is not None and reason.startswith("string unstable: f1->f2 amplification_peak")


def test_a_still_lead_leaves_the_string_unjudged_and_its_infinite_gains_none():
    still = np.full(4, 12.0)
    s = string_of(["lead", "ego"], [still, np.array([12.0, 13.0, 12.0, 12.0])])
    assert s["stable"] is None and "does not vary" in s["unjudged"]
    assert s["amplification_peak"] is None and s["pairs"][0]["amplification_l2"] is None
    assert s["samples"] == 4
