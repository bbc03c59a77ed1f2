"""bas_acc.analysis.platoon and ``bas-acc openacc``: a small OpenACC file computed by hand."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from bas_acc.analysis.platoon import max_deceleration, summarize_platoon

# 3 cars, 10 Hz, times from 100 s; IVS2 misses one cell; position and driver columns unused
FILE = """Date,2019-07-04
Vehicle_order,Tesla,BMW,Audi
Number_of_vehicles,3
ACC,1
Distance_setting,short
Time,Speed1,E1,N1,U1,IVS1,Speed2,IVS2,Speed3,Driver3
100.0,10,0,0,0,20,10,15,10,ACC
100.1,11,1,0,0,21,10,14,12,ACC
100.2,10,2,0,0,22,12,,10,ACC
100.3,9,3,0,0,20,10,16,6,ACC
100.4,10,4,0,0,18,8,12,12,ACC
"""


@pytest.fixture
def platoon(tmp_path):
    p = tmp_path / "platoon.csv"
    p.write_text(FILE)
    return p


def _json(cli, *args):
    res = cli("openacc", *args, "--json")
    assert res.exit_code == 0, res.output
    return json.loads(res.stdout)


def test_metrics_by_hand(cli, platoon):
    s = _json(cli, platoon)
    assert s["vehicles"] == 3 and s["samples"] == 5
    assert s["duration_s"] == pytest.approx(0.4)
    assert s["metadata"]["vehicle_order"] == ["Tesla", "BMW", "Audi"]
    assert s["metadata"]["time_offset_s"] == 100.0
    car2, car3 = s["followers"]
    # car 2: speeds 10 10 12 10 8 (mean 10, squared deviations 0 0 4 0 4), IVS1 20 21 22 20 18
    assert car2["speed_std_mps"] == pytest.approx(math.sqrt(8 / 5))
    assert car2["min_spacing_m"] == 18.0
    assert car2["min_time_gap_s"] == pytest.approx(22 / 12)  # min of 2, 2.1, 1.833, 2, 2.25
    # central differences: 0, (12-10)/0.2, 0, (8-12)/0.2, one-sided (8-10)/0.1 at the end
    assert car2["max_decel_mps2"] == pytest.approx(20.0)
    # car 3: speeds 10 12 10 6 12, IVS2 15 14 _ 16 12
    assert car3["speed_std_mps"] == pytest.approx(math.sqrt(24 / 5))
    assert car3["min_spacing_m"] == 12.0 and car3["missing_spacing"] == 1
    assert car3["min_time_gap_s"] == pytest.approx(1.0)  # 12 / 12 (15/10, 14/12, 16/6 larger)
    assert car3["max_decel_mps2"] == pytest.approx(30.0)  # (6 - 12) / 0.2
    assert s["first"]["max_decel_mps2"] == pytest.approx(10.0)
    string = s["string"]
    assert (string["first"], string["last"]) == (1, 3)
    assert string["amplification_peak"] == pytest.approx(4.0)  # max |dev| 4 over 1
    assert string["amplification_l2"] == pytest.approx(math.sqrt(24 / 2))
    pairs = [(p["amplification_peak"], p["amplification_l2"]) for p in string["pairs"]]
    assert pairs == [pytest.approx((2.0, 2.0)), pytest.approx((2.0, math.sqrt(3.0)))]


def test_amplification_uses_the_samples_both_cars_have():
    t = np.arange(6) * 0.1
    first = np.array([10.0, 11.0, 10.0, 9.0, 10.0, 50.0])
    last = np.array([10.0, 12.0, 10.0, 6.0, 12.0, np.nan])  # the 50 m/s row is not compared
    s = summarize_platoon(t, [first, last], [np.full(6, 20.0)])
    assert s["string"]["amplification_peak"] == pytest.approx(4.0)
    assert s["string"]["samples"] == 5
    assert s["followers"][0]["missing_speed"] == 1


def test_a_lead_at_constant_speed_has_no_gain_and_the_json_stays_strict(cli, tmp_path):
    lines = FILE.splitlines(keepends=True)
    rows = [
        ",".join(["10" if j == 1 else c for j, c in enumerate(r.split(","))]) for r in lines[6:]
    ]
    p = tmp_path / "steady.csv"
    p.write_text("".join(lines[:6] + rows))
    s = _json(cli, p)  # json.loads of print_json's strict output: no NaN, no Infinity
    assert s["string"]["amplification_peak"] is None  # 4 / 0: no disturbance to amplify
    assert s["string"]["amplification_l2"] is None
    assert s["first"]["speed_std_mps"] == 0.0


def test_max_deceleration_skips_missing_samples():
    t = np.array([0.0, 0.1, 0.2, 0.3])
    v = np.array([10.0, np.nan, 8.0, 8.0])
    # samples at 0, 0.2, 0.3: one-sided -10, central (8-10)/0.3, one-sided 0
    assert max_deceleration(t, v) == pytest.approx(10.0)


def test_table_output_names_the_metrics(cli, platoon):
    res = cli("openacc", platoon, env={"COLUMNS": "200"})
    assert res.exit_code == 0, res.output
    for words in ("amplification 1 → 3 (peak)", "4.000", "3.464", "min time gap", "1.83", "BMW"):
        assert words in res.stdout


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (FILE.replace("ACC,1", "ACC,2"), "line 4: ACC must be 0 or 1"),
        (FILE.replace("100.3,", "100.0,"), "line 10: Time must increase"),
        (FILE.replace(",22,12,", ",22,NaN,"), "Speed2 must be a finite number or empty, got 'NaN'"),
        (
            "".join(
                line
                if i < 6
                else ",".join(c if j != 8 else "" for j, c in enumerate(line.split(",")))
                for i, line in enumerate(FILE.splitlines(keepends=True))
            ),
            "column Speed3 is empty throughout",
        ),
    ],
)
def test_bad_files_exit_2_with_one_line(tmp_path, text, message):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    out = subprocess.run(
        [sys.executable, "-m", "bas_acc.cli", "openacc", str(p), "--json"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode == 2
    assert out.stdout == ""
    assert out.stderr.startswith("error: ") and message in out.stderr
    assert out.stderr.count("\n") == 1, out.stderr


def test_missing_file_exits_2(cli, tmp_path):
    res = cli("openacc", tmp_path / "none.csv")
    assert res.exit_code == 2
    assert "no such file (an OpenACC CSV expected)" in res.output
