"""`bas-acc plot` of logs of many vehicles: the speed along the string, h per vehicle.

The numbers drawn (min h per vehicle) are checked against D − τ·v from the raw MCAP
messages; the lines' colours against the position colours; bad input is one line.
"""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image
from platoon_logs import platoon_log, raw_topics, rewrite

from bas_acc.analysis import summarize
from bas_acc.analysis.plot import plot_logs, position_colors, string_figure
from bas_acc.analysis.vehicles import view_vehicles
from bas_acc.log import read_log

TAU = 1.8  # [s] the runs' τ_d


@pytest.fixture(scope="module")
def logs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plot")
    pidb = platoon_log(folder / "pidb.mcap", n=4, duration=4.0)
    idm = platoon_log(folder / "idm.mcap", n=4, duration=4.0, controller="idm")
    return pidb, idm


def pixels(path):
    with Image.open(path) as img:
        assert img.format == "PNG"
        return np.asarray(img.convert("RGB")).astype(int)


def near(px, color, tol=12):
    rgb = np.array([round(255 * c) for c in color[:3]])
    return int((np.abs(px - rgb).max(axis=-1) <= tol).sum())


def test_two_platoons_side_by_side_in_position_colours(cli, logs, tmp_path):
    res = cli("plot", *logs, "-o", tmp_path / "two.png")
    assert res.exit_code == 0, res.output
    assert res.stdout.strip() == str(tmp_path / "two.png")
    two = pixels(tmp_path / "two.png")
    assert np.unique(two @ np.array([65536, 256, 1])).size > 200  # distinct colours
    for color in position_colors(4):  # every vehicle's lines and markers are drawn
        assert near(two, color) > 400, color
    read = [read_log(p) for p in logs]
    one = string_figure(read[:1], [view_vehicles(read[0])], None).get_size_inches()
    both = string_figure(read, [view_vehicles(r) for r in read], None).get_size_inches()
    assert two.shape[:2] == (round(both[1] * 120), round(both[0] * 120))  # dpi 120
    assert both[1] == one[1] and both[0] > 1.7 * one[0]  # a column per log


def test_min_h_per_vehicle_is_D_minus_tau_v_from_the_raw_log(logs):
    log = read_log(logs[1])
    fig = string_figure([log], [view_vehicles(log)], None)
    (ax,) = [a for a in fig.axes if a.get_ylabel() == "min h [m]"]
    drawn = ax.collections[0].get_offsets()
    raw = raw_topics(logs[1])
    for i, (x, h) in enumerate(drawn, start=1):
        D = np.array([m["D"] for _, m in raw[f"/f{i}/acc/gap"]])
        v = np.array([m["v"] for _, m in raw[f"/f{i}/ego/state"]])
        assert x == i
        assert h == pytest.approx(np.min(D - TAU * v), abs=1e-9)
    (dev,) = [a for a in fig.axes if a.get_ylabel() == "peak |v − v̄| [m/s]"]
    lead = np.array([m["v"] for _, m in raw["/f1/lead/state"]])
    assert dev.collections[0].get_offsets()[0][1] == pytest.approx(
        np.max(np.abs(lead - lead.mean()))
    )
    assert dev.collections[0].get_offsets()[0][1] == pytest.approx(3.0, abs=0.01)  # the sine's amp
    # the last over the lead is inspect's string amplification (computed on common step times)
    drawn_dev = dev.collections[0].get_offsets()[:, 1]
    string = summarize(log)["string"]
    assert drawn_dev[-1] / drawn_dev[0] == pytest.approx(string["amplification_peak"], rel=1e-12)


def test_vehicles_with_any_names_are_drawn_front_to_back(logs, tmp_path):
    """A SUMO-style log (vehicle ids, not f1 … fN): positions from the log, not from names."""
    names = {"f1": "zed", "f2": "veh.2", "f3": "a", "f4": "m m"}

    def topic(t):
        for old, new in names.items():
            if t.startswith(f"/{old}/"):
                return f"/{new}" + t[len(old) + 1 :]
        return t

    log = read_log(rewrite(logs[0], tmp_path / "ids.mcap", topic))
    assert view_vehicles(log) == ["zed", "veh.2", "a", "m m"]
    fig = string_figure([log], [view_vehicles(log)], None)
    (bar,) = [a for a in fig.axes if a.get_ylabel().startswith("position")]
    assert [t.get_text() for t in bar.get_yticklabels()] == ["zed", "veh.2", "a", "m m"]


def test_one_vehicle_the_single_way(cli, logs, tmp_path):
    res = cli("plot", *logs, "--vehicle", "f3", "-o", tmp_path / "f3.png")
    assert res.exit_code == 0, res.output
    assert pixels(tmp_path / "f3.png").shape == (1200, 1320, 3)  # the single figure, 11 × 10 in


def test_mixing_layouts_or_a_wrong_vehicle_is_one_line_exit_2(cli, logs, pidb_short, tmp_path):
    out = tmp_path / "x.png"
    res = cli("plot", logs[0], pidb_short, "-o", out)
    assert res.exit_code == 2
    assert res.stderr.strip() == (
        "error: plot draws single-follower logs overlaid or platoon logs side by side, not both: "
        "pidb.mcap is a platoon log, pidb-short.mcap is not (pick one vehicle with --vehicle)"
    )
    res = cli("plot", logs[0], "--vehicle", "f5", "-o", out)
    assert res.exit_code == 2
    assert res.stderr.strip() == (
        "error: vehicle must be one of f1, f2, f3, f4 (the vehicles of pidb.mcap), got vehicle='f5'"
    )
    res = cli("plot", pidb_short, "--vehicle", "f1", "-o", out)
    assert res.exit_code == 2 and "pidb-short.mcap is a single-follower log" in res.stderr
    res = cli("plot", logs[0], "--vehicle", " f1", "-o", out)
    assert res.exit_code == 2 and res.stderr.startswith("error: vehicle must be a vehicle name")
    no_ego = rewrite(
        logs[0], tmp_path / "no-ego.mcap", lambda t: None if t == "/f1/ego/state" else t
    )
    res = cli("plot", no_ego, "-o", out)
    assert res.exit_code == 2 and len(res.stderr.splitlines()) == 1
    assert "but no /f1/ego/state messages" in res.stderr
    data = bytearray(logs[0].read_bytes())
    data[len(data) // 2] ^= 0x08
    (tmp_path / "flipped.mcap").write_bytes(bytes(data))
    res = cli("plot", tmp_path / "flipped.mcap", "-o", out)
    assert res.exit_code == 2 and res.stderr.startswith("error: flipped.mcap: corrupt chunk")
    res = cli("plot", logs[0], "-o", logs[0])
    assert res.exit_code == 2 and "must end in .png" in res.stderr
    assert not out.exists()


def test_plot_logs_refuses_an_empty_list(tmp_path):
    from bas_acc.errors import ConfigError

    with pytest.raises(ConfigError, match="at least one log"):
        plot_logs([], tmp_path / "x.png")
