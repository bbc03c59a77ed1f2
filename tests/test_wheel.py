"""Installed as a wheel, outside the source tree, bas_acc finds its scenarios, layout and specs."""

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def wheel(tmp_path_factory):
    """bas_acc built as a wheel by the venv's own build backend, from a copy of the sources.

    A copy, because setuptools builds in the tree and ships whatever an earlier build left
    in ``build/``: a file the mapping no longer covers would still be in the wheel.
    """
    src = tmp_path_factory.mktemp("src")
    junk = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    for name in ("pyproject.toml", "README.md", "bas_acc", "sumo_configs"):
        if (REPO / name).is_dir():
            shutil.copytree(REPO / name, src / name, ignore=junk)
        else:
            shutil.copy2(REPO / name, src / name)
    dist = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
         str(src), "-w", str(dist)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    (path,) = dist.glob("bas_acc-*.whl")
    return path


@pytest.fixture(scope="module")
def wheel_site(wheel, tmp_path_factory):
    """The wheel installed alone into a folder, and a fresh venv that imports it.

    The fresh venv sees the test venv's dependencies through a ``.pth`` line, which adds
    their folder without running its ``.pth`` files, so the editable install's finder (which
    maps ``bas_acc`` and ``bas_acc.sumo_configs`` to this checkout) is not active there: what
    the wheel lacks cannot be found in the source tree.
    """
    root = tmp_path_factory.mktemp("wheel")
    site = root / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--target", str(site),
         str(wheel)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    (fresh_site,) = venv.glob("lib/python*/site-packages")
    deps = dict.fromkeys(sysconfig.get_paths()[k] for k in ("purelib", "platlib"))
    (fresh_site / "test_venv_deps.pth").write_text("".join(f"{p}\n" for p in deps))
    return site


def _python(site):
    """The fresh venv's interpreter (see ``wheel_site``)."""
    return site.parent / "venv" / "bin" / "python"


def _bas_acc(site, cwd, *args):
    env = {**os.environ, "PYTHONPATH": str(site)}
    return subprocess.run(
        [_python(site), "-m", "bas_acc.cli", *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=300,
    )  # fmt: skip


def test_the_wheel_imports_from_its_install_not_the_source(wheel_site, tmp_path):
    env = {**os.environ, "PYTHONPATH": str(wheel_site)}
    p = subprocess.run(
        [_python(wheel_site), "-c", "import bas_acc; print(bas_acc.__file__)"],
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
    assert (pkg / "sumo_configs" / "highway_env" / "lanes_3.net.xml").is_file()
    alks = pkg / "openscenario" / "data" / "alks"  # ASAM's ALKS files with their licence
    assert (alks / "LICENSE").is_file()
    assert len(list((alks / "concrete_scenarios").glob("*_template.xosc"))) == 15
    concrete = alks / "concrete_scenarios"
    assert (concrete / "catalogs" / "vehicles" / "vehicle_catalog.xosc").is_file()
    assert (concrete / "road_networks" / "alks_road_straight.xodr").is_file()


def _source_files(folder):
    return {
        p.relative_to(folder).as_posix()
        for p in folder.rglob("*")
        if p.is_file() and "__pycache__" not in p.parts
    }


def test_the_wheel_maps_sumo_configs_into_the_package_and_leaves_out_nothing(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    shipped = {n.removeprefix("bas_acc/sumo_configs/") for n in names
               if n.startswith("bas_acc/sumo_configs/")}  # fmt: skip
    # every file of the top-level sumo_configs/ (sources, routes, .sumocfg, scenario.toml,
    # generators), at the same place under bas_acc/sumo_configs/, and nothing else
    assert shipped == _source_files(REPO / "sumo_configs")
    assert {"paper/paper.sumocfg", "ring/generate.py", "paper/generate.sh"} <= shipped
    assert not [n for n in names if n.startswith(("sumo_configs/", "bas_acc/scenarios/"))]
    # every module of bas_acc/ is in the wheel (the packages are listed in pyproject.toml)
    modules = {f"bas_acc/{f}" for f in _source_files(REPO / "bas_acc") if f.endswith(".py")}
    assert modules <= set(names)


def test_a_wheel_finds_its_scenarios_in_its_own_install(wheel_site, tmp_path):
    code = (
        "import json; from bas_acc.cosim.scenarios import SCENARIO_ROOT, load_scenario,"
        " scenario_dir; from bas_acc.cosim.highway import HIGHWAY_SUMO_ROOT;"
        " print(json.dumps([str(SCENARIO_ROOT), str(scenario_dir('paper')),"
        " str(load_scenario('ring').sumocfg), str(HIGHWAY_SUMO_ROOT)]))"
    )
    env = {**os.environ, "PYTHONPATH": str(wheel_site)}
    p = subprocess.run([_python(wheel_site), "-c", code], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    assert p.returncode == 0, p.stderr
    root, paper, ring, highway = map(Path, json.loads(p.stdout))
    installed = wheel_site.resolve() / "bas_acc" / "sumo_configs"
    assert root == installed and not root.is_relative_to(REPO)
    assert paper == installed / "paper" and (paper / "paper.net.xml").is_file()
    assert ring == installed / "ring" / "ring.sumocfg"
    assert highway == installed / "highway_env"


def test_a_wheel_runs_the_default_sumo_scenario_and_a_batch(wheel_site, tmp_path):
    p = _bas_acc(wheel_site, tmp_path, "run", "--scenario", "paper", "--duration", "2",
                 "--out", "run.mcap", "--json")  # fmt: skip
    assert p.returncode == 0, p.stderr
    summary = json.loads(p.stdout)
    assert summary["config"]["world"] == "sumo" and summary["config"]["scenario"] == "paper"
    assert summary["collisions"] == 0 and summary["min_h_m"] > 0
    assert (tmp_path / "run.mcap").stat().st_size > 0
    spec = wheel_site / "bas_acc" / "batch" / "example.toml"
    p = _bas_acc(wheel_site, tmp_path, "batch", str(spec), "--dry-run", "--json")
    assert p.returncode == 0, p.stderr
    assert json.loads(p.stdout)["runs"] == 24
