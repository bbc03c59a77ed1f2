"""The example plugin, installed into a folder of its own: its own tests, `bas-acc run`, a batch."""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
PLUGIN = REPO / "examples" / "controller-plugin"


@pytest.fixture(scope="module")
def plugin_site(tmp_path_factory):
    site = tmp_path_factory.mktemp("plugin") / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
         "--target", str(site), str(PLUGIN)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    return site


def _bas_acc(cli, site, cwd, *args):
    """``bas-acc ARGS`` in a real process that finds the plugin on its path."""
    path = os.pathsep.join([str(site), str(REPO)])
    return cli.process(*args, cwd=cwd, env={"PYTHONPATH": path}, timeout=300)


def test_the_plugin_is_listed_with_its_options(cli, plugin_site, tmp_path):
    p = _bas_acc(cli, plugin_site, tmp_path, "controllers", "--json")
    assert p.returncode == 0, p.stderr
    found = {c["name"]: c for c in json.loads(p.stdout)["controllers"]}
    assert found["linear-cth"]["class"] == "bas_acc_linear_cth:LinearCTH"
    assert [o["name"] for o in found["linear-cth"]["options"]][:2] == ["k1", "k2"]
    assert "pidb" in found  # the built-ins are still there


def test_the_plugin_runs_and_settles_at_the_constant_time_headway_gap(cli, plugin_site, tmp_path):
    p = _bas_acc(cli, plugin_site, tmp_path, "run", "--world", "analytic", "--controller",
                 "linear-cth", "--k1", "0.3", "--duration", "100", "--out", "cth.mcap",
                 "--json")  # fmt: skip
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    assert summary["config"]["controller"] == "linear-cth" and summary["config"]["k1"] == 0.3
    assert summary["collisions"] == 0
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    probe = subprocess.run(
        [sys.executable, "-c", "from bas_acc.log import read_log; l = read_log('cth.mcap'); "
         "print(l.topic('/acc/gap')['D'][-1], l.topic('/ego/state')['v'][-1])"],
        cwd=tmp_path, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    D, v = map(float, probe.stdout.split())
    # the law's equilibrium: the lead's speed (10 m/s) and D = s0 + tau*v = 2 + 1.8*10 m
    assert v == pytest.approx(10.0, abs=1e-3) and D == pytest.approx(2.0 + 1.8 * 10.0, abs=1e-2)


def test_the_plugin_refuses_a_bad_option_in_one_line(cli, plugin_site, tmp_path):
    p = _bas_acc(cli, plugin_site, tmp_path, "run", "--world", "analytic", "--controller",
                 "linear-cth", "--k1", "-1")  # fmt: skip
    assert p.returncode == 2 and p.stderr == "error: k1 must be > 0 [1/s²], got k1=-1.0\n"


def test_the_plugin_runs_in_a_batch_next_to_pidb(cli, plugin_site, tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        '[base]\nworld = "analytic"\nduration = 5.0\n\n'
        '[axes]\ncontroller = ["pidb", "linear-cth"]\n'
    )
    p = _bas_acc(cli, plugin_site, tmp_path, "batch", str(spec), "--workers", "1", "-o", "out")
    assert p.returncode == 0, p.stderr
    with (tmp_path / "out" / "results.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert sorted(r["controller"] for r in rows) == ["linear-cth", "pidb"]
    assert all(r["status"] == "ok" for r in rows)


def test_the_plugins_own_tests_pass_the_checker(plugin_site, tmp_path):
    # the example's CI as its author runs it: pytest in the plugin's folder, bas_acc installed
    env = {**os.environ, "PYTHONPATH": str(plugin_site)}
    p = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir", str(PLUGIN),
         str(PLUGIN / "tests")],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert p.returncode == 0, p.stdout + p.stderr
    assert "3 passed" in p.stdout.splitlines()[-1]
