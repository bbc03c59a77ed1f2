"""Installed as a wheel, outside the source tree, bas_acc finds its scenarios, layout and specs."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel_site(tmp_path_factory):
    """bas_acc built as a wheel and installed alone into a folder (its dependencies: the venv's)."""
    root = tmp_path_factory.mktemp("wheel")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
         str(REPO), "-w", str(root / "dist")],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    (wheel,) = (root / "dist").glob("bas_acc-*.whl")
    site = root / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site),
         str(wheel)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    return site


def _bas_acc(site, cwd, *args):
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run(
        [sys.executable, "-m", "bas_acc.cli", *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def test_the_wheel_imports_from_its_install_not_the_source(wheel_site, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(wheel_site)}
    p = subprocess.run(
        [sys.executable, "-c", "import bas_acc; print(bas_acc.__file__)"],
        cwd=tmp_path, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert Path(p.stdout.strip()).is_relative_to(wheel_site)


def test_a_wheel_lists_its_scenarios_and_ships_its_data(wheel_site, tmp_path):
    p = _bas_acc(wheel_site, tmp_path, "scenarios", "--json")
    assert p.returncode == 0, p.stderr
    names = {s["name"] for s in json.loads(p.stdout)["scenarios"]}
    assert {"paper", "ring", "emergency_brake", "highway_merge"} <= names
    pkg = wheel_site / "bas_acc"
    assert json.loads((pkg / "foxglove_layout.json").read_text())
    assert (pkg / "batch" / "example.toml").is_file()
    assert (pkg / "scenarios" / "highway_env" / "lanes_3.net.xml").is_file()
    alks = pkg / "openscenario" / "data" / "alks"  # ASAM's ALKS files with their licence
    assert (alks / "LICENSE").is_file()
    assert len(list((alks / "concrete_scenarios").glob("*_template.xosc"))) == 15
    concrete = alks / "concrete_scenarios"
    assert (concrete / "catalogs" / "vehicles" / "vehicle_catalog.xosc").is_file()
    assert (concrete / "road_networks" / "alks_road_straight.xodr").is_file()


def test_a_wheel_runs_the_default_sumo_scenario_and_a_batch(wheel_site, tmp_path):
    p = _bas_acc(wheel_site, tmp_path, "run", "--duration", "2", "--out", "run.mcap", "--json")
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    assert summary["config"]["world"] == "sumo" and summary["config"]["scenario"] == "paper"
    assert summary["collisions"] == 0 and summary["min_h_m"] > 0
    assert (tmp_path / "run.mcap").stat().st_size > 0
    spec = wheel_site / "bas_acc" / "batch" / "example.toml"
    p = _bas_acc(wheel_site, tmp_path, "batch", str(spec), "--dry-run", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["runs"] == 24
