"""``openacc(path=FILE.csv, vehicle=I)``: a car of a JRC OpenACC platoon file as the lead.

The files are written here in the OpenACC format (the real data are not redistributed).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from scipy.integrate import quad

from bas_acc.cosim.run import resolve_run_config, run
from bas_acc.errors import ConfigError, UnsafeInitialStateError
from bas_acc.lead.parse import parse_lead_profile
from bas_acc.lead.replay import MAX_INTERP_GAP, OpenACCLead
from bas_acc.log import read_log


def openacc_file(path, speeds, spacings, *, t0=1000.0, dt=0.1):
    """An OpenACC CSV: ``speeds[i]`` is car i + 1's column (None: an empty cell)."""
    n = len(speeds)
    header = ["Time"]
    for i in range(1, n + 1):
        header += [f"Speed{i}", f"E{i}", f"N{i}", f"U{i}"] + ([f"IVS{i}"] if i < n else [])
    lines = [
        "Date,2021-03-02",
        "Vehicle_order," + ",".join(f"car{i}" for i in range(1, n + 1)),
        f"Number_of_vehicles,{n}",
        "ACC,1",
        "Distance_setting,long",
        ",".join(header),
    ]
    cell = lambda x: "" if x is None else repr(float(x))  # noqa: E731
    for k in range(len(speeds[0])):
        row = [f"{t0 + k * dt:.1f}"]
        for i in range(n):
            row += [cell(speeds[i][k]), "0", "0", "0"]
            if i < n - 1:
                row.append(cell(spacings[i][k]))
        lines.append(",".join(row))
    path.write_text("\n".join(lines) + "\n")
    return path


def spec(path, vehicle=1):
    return f"openacc(path={path}, vehicle={vehicle})"


K = np.arange(101)  # 10 s at 10 Hz
V1 = 20.0 + np.sin(K / 10.0)


@pytest.fixture
def platoon(tmp_path):
    v2 = list(19.0 + np.sin(K / 10.0))
    v2[50] = None  # one missing cell in the middle
    v3 = [None, None, *(18.0 + 0.1 * K[2:])]  # car 3 recorded from the third row
    return openacc_file(tmp_path / "platoon.csv", [V1, v2, v3], [60.0 + 0 * K, 55.0 + 0 * K])


def test_missing_cells_are_interpolated_linearly(platoon):
    lead = parse_lead_profile(spec(platoon, 2))
    assert isinstance(lead, OpenACCLead) and lead.span == pytest.approx(10.0)
    # row 50 (Time 1005.0, t = 5.0) is empty: linear between its neighbours
    v49, v51 = 19.0 + np.sin(4.9), 19.0 + np.sin(5.1)
    assert lead.speed_accel(5.0)[0] == pytest.approx(0.5 * (v49 + v51))
    assert lead.speed_accel(5.0)[1] == pytest.approx((v51 - v49) / 0.2)
    # the distance covered is the trapezoid area of the recorded samples
    ts = np.array(lead.times)
    area = np.trapezoid(np.array(lead.speeds), ts)
    assert quad(lambda t: lead.speed_accel(t)[0], 0, lead.span, points=ts[1:-1],
                limit=400)[0] == pytest.approx(area, rel=1e-9)  # fmt: skip


def test_time_starts_at_the_cars_first_recorded_speed(platoon):
    lead = parse_lead_profile(spec(platoon, 3))
    # car 3's first value is on the third row (Time 1000.2): that is t = 0
    assert lead.times[0] == 0.0 and lead.span == pytest.approx(9.8)
    assert lead.v0() == pytest.approx(18.2)
    assert "Speed3 of platoon.csv from Time=1000.2 to 1010" in lead.source
    cfg = resolve_run_config(world="analytic", lead=spec(platoon, 3))
    assert cfg.initial == (pytest.approx(18.2), 18.0, 150.0)  # no car behind: the default


def test_the_follower_starts_as_the_recorded_one_and_the_run_replays_the_lead(platoon):
    cfg = resolve_run_config(world="analytic", lead=spec(platoon, 1))
    assert cfg.initial == pytest.approx((20.0, 19.0, 60.0))  # car 1, car 2 and IVS1 at row 0
    assert cfg.duration == pytest.approx(10.0)
    assert resolve_run_config(world="analytic", lead=spec(platoon, 2)).initial == (
        pytest.approx(19.0), 18.0, 150.0)  # car 3's first cell is empty: the default  # fmt: skip
    out = run(cfg, out=platoon.parent / "run.mcap")
    log = read_log(out.path)
    assert out.result.reason == "duration"
    assert platoon.name in log.attachments
    assert log.run_config["lead"] == spec(platoon, 1)
    # at the file's instants (every 10th step of 10 ms) the lead has the recorded speed
    np.testing.assert_allclose(log.topic("/lead/state")["v"][::10], V1, atol=1e-9)


def test_a_recorded_short_gap_is_refused_under_a_longer_tau(tmp_path):
    path = openacc_file(tmp_path / "close.csv", [V1, V1], [20.0 + 0 * K])  # 1 s at 20 m/s
    message = "initial state recorded in lead openacc(path="
    with pytest.raises(UnsafeInitialStateError, match=re.escape(message)):
        resolve_run_config(world="analytic", lead=spec(path))
    cfg = resolve_run_config(world="analytic", lead=spec(path), tau_d=0.9)
    assert cfg.initial == pytest.approx((20.0, 20.0, 20.0))


def _gap_file(tmp_path):
    v = list(V1)
    v[10:36] = [None] * 26  # 2.6 s without a value
    return openacc_file(tmp_path / "gap.csv", [v, V1], [60.0 + 0 * K])


@pytest.mark.parametrize(
    ("make", "lead", "message"),
    [
        (None, "openacc(vehicle=1)", "lead openacc needs path=FILE.csv"),
        (None, "openacc(path=/no/such.csv)", "lead openacc path must be an existing CSV file"),
        ("platoon", "vehicle=4", "lead openacc vehicle must be an integer in [1, 3] "
         "(Number_of_vehicles of platoon.csv), got vehicle=4"),
        ("platoon", "vehicle=0", "lead openacc vehicle must be an integer >= 1"),
        ("platoon", "vehicle=1.5", "got vehicle='1.5'"),
        ("platoon", "vehicle=first", "got vehicle='first'"),
        ("platoon", "duration", "duration must be at most 10 s, the span of lead openacc("),
        ("metadata", "vehicle=1", "line 3: Number_of_vehicles must be one integer"),
        ("time", "vehicle=1", "line 12: Time must increase, got 1000.4 after 1000.5"),
        ("empty", "vehicle=2", "column Speed2 is empty throughout"),
        ("nan", "vehicle=1", "line 9: Speed1 must be a finite number or empty, got 'nan'"),
        ("gap", "vehicle=1", f"Speed1 is missing for 2.60 s after Time=1000.9; a lead is "
         f"interpolated across at most {MAX_INTERP_GAP:g} s"),
        ("single", "vehicle=2", "Speed2 has one value only; a lead needs two"),
    ],
)  # fmt: skip
def test_hostile_files_and_options_are_refused(tmp_path, platoon, make, lead, message):
    if make is not None:
        if make == "platoon":
            path = platoon
        elif make == "gap":
            path = _gap_file(tmp_path)
        else:
            text = platoon.read_text().splitlines(keepends=True)
            if make == "metadata":
                text[2] = "Number_of_vehicles,3.0\n"
            elif make == "time":
                text[10], text[11] = text[11], text[10]  # 1000.5 before 1000.4
            elif make == "empty":  # car 2's column empty throughout
                text[6:] = [",".join("" if j == 6 else c for j, c in enumerate(r.split(",")))
                            for r in text[6:]]  # fmt: skip
            elif make == "nan":
                text[8] = text[8].replace(repr(float(V1[2])), "nan", 1)
            elif make == "single":
                text[6:] = [",".join("" if j == 6 and i else c for j, c in enumerate(r.split(",")))
                            for i, r in enumerate(text[6:])]  # fmt: skip
            path = tmp_path / "bad.csv"
            path.write_text("".join(text))
        lead = spec(path) if lead == "duration" else f"openacc(path={path}, {lead})"
    kw = {"duration": 11.0} if "duration must" in message else {}
    with pytest.raises(ConfigError, match=re.escape(message)) as err:
        resolve_run_config(world="analytic", lead=lead, **kw)
    assert "\n" not in str(err.value)
