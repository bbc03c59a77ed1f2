"""The batch spec: grid and sample expansion, ids, and one-line errors before any run."""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pytest

from bas_acc.batch import load_batch_spec, parse_batch_spec, run_id
from bas_acc.config import FIELDS
from bas_acc.cosim.run import resolve_run_config
from bas_acc.errors import ConfigError

EXAMPLE = Path(__file__).parents[2] / "bas_acc" / "batch" / "example.toml"


def spec(text: str):
    return parse_batch_spec(text, source="batch.toml")


def test_example_spec_is_a_24_run_grid():
    s = load_batch_spec(EXAMPLE)
    assert s.name == "example" and s.timeout_s == 60.0
    assert len(s.runs) == 2 * 3 * 4
    assert s.axes == ("scenario", "controller", "seed")
    # the last axis varies fastest
    assert [r.params for r in s.runs[:5]] == [
        {"scenario": "paper", "controller": "pidb", "seed": k} for k in range(4)
    ] + [{"scenario": "paper", "controller": "pid", "seed": 0}]
    assert [r.number for r in s.runs] == list(range(1, 25))
    eb = [r for r in s.runs if r.params["scenario"] == "emergency_brake"]
    assert {r.config.initial for r in eb} == {(30.0, 30.0, 80.0)}  # the scenario's [initial]


def test_run_id_is_sha256_of_canonical_config_without_out():
    cfg = resolve_run_config(controller="pid", duration=5.0, seed=3, out="x.mcap")
    d = cfg.to_dict()
    del d["out"]
    text = json.dumps(d, sort_keys=True, separators=(",", ":"))
    assert run_id(cfg) == hashlib.sha256(text.encode()).hexdigest()[:16]
    assert run_id(cfg) == run_id(resolve_run_config(controller="pid", duration=5.0, seed=3))
    assert run_id(cfg) != run_id(resolve_run_config(controller="pid", duration=5.0, seed=4))


def test_range_and_linspace_axes():
    s = spec(
        """
        [axes]
        seed = {range = [2, 8, 3]}
        tau_d = {linspace = [1.5, 2.5, 3]}
        """
    )
    assert [(r.params["seed"], r.params["tau_d"]) for r in s.runs] == [
        (2, 1.5), (2, 2.0), (2, 2.5), (5, 1.5), (5, 2.0), (5, 2.5)
    ]  # fmt: skip
    assert s.runs[4].config.tau_d == 2.0 and s.runs[4].config.seed == 5


def test_samples_are_seeded_and_follow_numpy_generator():
    text = """
        [base]
        duration = 5.0
        [axes]
        controller = ["pidb", "pid"]
        [sample]
        n = 50
        seed = 7
        [ranges]
        tau_d = [1.5, 2.5]
        seed = [0, 1000]
        gains = ["K1", "K2"]
    """
    a, b = spec(text), spec(text)
    assert [r.id for r in a.runs] == [r.id for r in b.runs]
    assert len(a.runs) == 100
    rng = np.random.default_rng(7)  # the documented order: keys in file order, n at a time
    tau = rng.uniform(1.5, 2.5, 50)
    seeds = rng.integers(0, 1000, 50, endpoint=True)
    gains = np.array(["K1", "K2"])[rng.integers(0, 2, 50)]
    first = [r for r in a.runs if r.params["controller"] == "pidb"]
    assert [r.config.tau_d for r in first] == list(tau)
    assert [r.config.seed for r in first] == list(seeds)
    assert [r.config.option("gains") for r in first] == list(gains)
    # the same draws for every grid point (paired comparison)
    second = [r for r in a.runs if r.params["controller"] == "pid"]
    assert [r.config.tau_d for r in second] == list(tau)
    assert spec(text.replace("seed = 7", "seed = 8")).runs[0].id != a.runs[0].id


def test_points_resolving_to_one_configuration_are_one_run():
    s = spec('[axes]\ncontroller = ["pidb", "PIDB", "pid"]')
    assert len(s.runs) == 2 and s.merged == 1
    assert [r.number for r in s.runs] == [1, 2]


# the run fields (not out/record, set by the batch) and the options the controllers declare
CONTROLLER_OPTIONS = {"gains", "gamma", "barrier_mode", "braking_decel", "margin", "safety_first"}
ALLOWED = ", ".join(sorted({f for f in FIELDS if f not in ("out", "record")} | CONTROLLER_OPTIONS))


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            '[axes]\ncontroler = ["pidb"]',
            f"batch.toml: axes.controler is not a run option (allowed: {ALLOWED})",
        ),
        (
            '[axes]\ncontroller = ["pidb"]\ntau_d = [1.8, -1]',
            "batch.toml: run 2 (controller='pidb', tau_d=-1): "
            "tau_d must be in (0, 60] s, got tau_d=-1",
        ),
        (
            '[axes]\ncontroller = ["pidb", "lqr"]',
            "batch.toml: run 2 (controller='lqr'): controller must be one of "
            "cbf-qp, idm, pid, pidb, pidb-iso, sumo-acc, sumo-cacc, sumo-idm "
            "or package.module:Class, "
            "got controller='lqr'",
        ),
        (
            "[base]\nduraton = 5",
            f"batch.toml: base.duraton is not a run option (allowed: {ALLOWED})",
        ),
        ("[base]\nout = 'x.mcap'", "batch.toml: base.out is set by the batch"),
        ("[grid]\nseed = [1]", "batch.toml: unknown table [grid]"),
        ("[batch]\ntimeout_s = 0", "batch.toml: batch.timeout_s must be > 0"),
        (
            "[batch]\nworkers = 2",
            "batch.toml: batch.workers is not a key (allowed: name, timeout_s)",
        ),
        ("[axes]\nseed = []", "batch.toml: axes.seed must list at least one value"),
        ("[axes]\nseed = 3", "batch.toml: axes.seed must be a list of values, got axes.seed=3"),
        ("[axes]\nseed = {range = [0, 0]}", "batch.toml: axes.seed.range [0, 0] is empty"),
        ("[ranges]\ntau_d = [1, 2]", "batch.toml: [ranges] needs [sample]"),
        ("[sample]\nn = 0\n[ranges]\ntau_d = [1, 2]", "batch.toml: sample.n must be an integer"),
        (
            "[sample]\nn = 3\n[ranges]\ntau_d = [2, 1]",
            "batch.toml: ranges.tau_d must be [low, high] with low < high",
        ),
        (
            "[axes]\ntau_d = [1.8]\n[sample]\nn = 3\n[ranges]\ntau_d = [1, 2]",
            "batch.toml: tau_d is both in [axes] and [ranges]",
        ),
        (
            '[axes]\ngains = ["K2", "1,2,3"]',
            "batch.toml: run 2 (gains='1,2,3'): ",
        ),
        (
            '[axes]\ndisturbances = ["actuator:uniform(amp=1*M*g)", "actuator:wobble(amp=1)"]',
            "batch.toml: run 2 (disturbances='actuator:wobble(amp=1)'): ",
        ),
        (
            '[base]\nworld = "analytic"\ninitial = [10, 30, 50]',
            "batch.toml: run 1: initial state must be safe (h = D - tau_d*v_f > 0), got h=-4.000 m",
        ),
        ('[axes]\nscenario = ["paper", "nowhere"]', "batch.toml: run 2 (scenario='nowhere'): "),
        ("[base\n", "batch.toml: not valid TOML"),
    ],
)
def test_bad_specs_fail_with_one_line_naming_the_key(text, message):
    with pytest.raises(ConfigError, match="^" + re.escape(message)) as info:
        spec(text)
    assert "\n" not in str(info.value)


def test_a_bad_value_in_the_last_run_fails_before_anything_runs(tmp_path):
    # 200 good runs and one bad one at the end: the whole spec is refused
    path = tmp_path / "b.toml"
    path.write_text("[axes]\nseed = {range = [0, 200]}\ngamma = [1.0, 0.0]\n")
    with pytest.raises(ConfigError, match=re.escape("b.toml: run 2 (seed=0, gamma=0.0)")):
        load_batch_spec(path)
    assert list(tmp_path.iterdir()) == [path]


def test_missing_spec_file(tmp_path):
    with pytest.raises(ConfigError, match="spec must be an existing TOML file"):
        load_batch_spec(tmp_path / "nope.toml")


def test_sample_example_expands_to_600_checked_runs():
    s = load_batch_spec(Path(__file__).parent / "data" / "sample.toml")
    assert len(s.runs) == 600 and s.name == "tau-gamma-sample"
    assert s.axes == ("controller", "tau_d", "gamma", "seed", "gains")
    taus = [r.config.tau_d for r in s.runs]
    assert min(taus) >= 1.5 and max(taus) <= 2.5
    qp = [r.config for r in s.runs if r.config.controller == "cbf-qp"]
    assert {r.config.option("gains") for r in s.runs if r.config not in qp} == {"K1", "K2"}
    # cbf-qp takes no gains and no gamma: left out of its runs, and said once
    assert {(c.option("gains"), c.option("gamma")) for c in qp} == {(None, None)}
    assert any(w.startswith("gains is not used by controller cbf-qp") for w in s.warnings)
