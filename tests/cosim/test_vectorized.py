"""bas_acc.cosim.vectorized: the batch path equals the one-run loop, seed by seed."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
import pytest

from bas_acc.config import make_run_config
from bas_acc.cosim.loop import simulate
from bas_acc.cosim.run import build_controller, build_world
from bas_acc.cosim.vectorized import REASONS, simulate_batch, supports
from bas_acc.disturbances import make_disturbance
from bas_acc.errors import ConfigError

SEEDS = (0, 1, 2)


class _Trace:
    """Keeps v, D, z of every step record the loop hands over."""

    def __init__(self) -> None:
        from bas_acc.log.topics import step_fields

        self._v_D_z = step_fields("ego_v", "D", "z")
        self.rows: list[tuple[float, float, float]] = []

    def record(self, step):
        v, D, z = self._v_D_z(step)
        self.rows.append((v, D, np.nan if z is None else z))

    def event(self, t, kind, detail):
        pass


def _loop(cfg, seed):
    trace = _Trace()
    dist = make_disturbance(cfg.disturbances, seed=seed, dt=cfg.dt) if cfg.disturbances else None
    res = simulate(build_world(cfg, dist), build_controller(cfg), duration=cfg.duration,
                   tau_d=cfg.tau_d, recorder=trace, disturbance=dist, seed=seed)  # fmt: skip
    return res, np.array(trace.rows)


def _cfg(controller, gains, *disturbances, **kw):
    return make_run_config(world="analytic", controller=controller, gains=gains,
                           disturbances=disturbances, record=False, **kw)  # fmt: skip


CASES = [
    # the paper's test: K2 at ||d||/(M g) = 10, redrawn every 10 ms and held 0.1 s (diverges)
    ("pidb", "K2", "actuator:uniform(amp=10*M*g, hold=0.01)"),
    ("pidb", "K2", "actuator:uniform(amp=10*M*g, hold=0.1)"),
    ("pidb", "K1", "actuator:uniform(amp=10*M*g, hold=0.01)"),
    ("pid", "K2", "actuator:uniform(amp=1*M*g, hold=0.01)"),
    ("pid", "K2", "actuator:uniform(amp=10*M*g, hold=0.1)"),
]


@pytest.mark.parametrize(("controller", "gains", "spec"), CASES)
def test_batch_equals_one_run_loop(controller, gains, spec):
    cfg = _cfg(controller, gains, spec)
    b = simulate_batch(cfg, SEEDS, record=True)
    reasons = set()
    for i, seed in enumerate(SEEDS):
        res, tr = _loop(cfg, seed)
        n = len(tr)
        assert (int(b.steps[i]), b.reasons()[i]) == (res.steps, res.reason)
        assert n == res.steps + 1
        np.testing.assert_allclose(b.v[i, :n], tr[:, 0], rtol=1e-9, atol=0)
        np.testing.assert_allclose(b.D[i, :n], tr[:, 1], rtol=1e-9, atol=0)
        np.testing.assert_allclose(b.z[i, :n], tr[:, 2], rtol=1e-9, atol=0, equal_nan=True)
        assert np.isnan(b.v[i, n:]).all()
        h = tr[:, 1] - cfg.tau_d * tr[:, 0]
        assert b.min_h[i] == pytest.approx(h.min(), rel=1e-12)
        assert b.violation_steps[i] == (h <= 0).sum()
        z = tr[:, 2]
        if np.isfinite(z).any():
            assert b.max_abs_z[i] == pytest.approx(np.nanmax(np.abs(z)), rel=1e-12)
        else:
            assert np.isnan(b.max_abs_z[i])
        reasons.add(res.reason)
    if controller == "pid":
        assert reasons == {"collision"}  # no barrier: PID drives into the slower lead
    if spec.endswith("hold=0.1)") and controller == "pidb":
        assert reasons == {"barrier_state_diverged"}  # the diverging case


def test_sensor_disturbances_and_recovery_from_an_unsafe_first_observation():
    # a gap sensor reading 120 m short makes the first observed h < 0: PIDB brakes
    # (recovering) until the observed h > 0, then starts its barrier state afresh
    cfg = _cfg("pidb", "K2", "actuator:uniform(amp=1*M*g, hold=0.1)",
               "sensor_D:gauss(sigma=0.5, clip=1.5)+bias(value=-120)",
               "sensor_v:uniform(amp=0.2, hold=0.05)", duration=40.0)  # fmt: skip
    b = simulate_batch(cfg, SEEDS, record=True)
    for i, seed in enumerate(SEEDS):
        res, tr = _loop(cfg, seed)
        n = len(tr)
        assert (int(b.steps[i]), b.reasons()[i]) == (res.steps, res.reason)
        np.testing.assert_allclose(b.v[i, :n], tr[:, 0], rtol=1e-9, atol=0)
        np.testing.assert_allclose(b.z[i, :n], tr[:, 2], rtol=1e-9, atol=0, equal_nan=True)
        assert np.isnan(tr[0, 2]) and np.isfinite(tr[:, 2]).any()  # recovering, then a BaS


def test_python_kernel_equals_compiled_kernel():
    cfg = _cfg("pidb", "K2", "actuator:uniform(amp=10*M*g, hold=0.1)", duration=12.0)
    a = simulate_batch(cfg, SEEDS, record=True, use_numba=False)
    b = simulate_batch(cfg, SEEDS, record=True)
    np.testing.assert_array_equal(a.steps, b.steps)
    # one function, interpreted or compiled by LLVM for this CPU: its libm may differ in the
    # last bit from the one Python calls, so the trajectories agree to rounding
    np.testing.assert_allclose(a.z, b.z, rtol=1e-12, atol=0, equal_nan=True)
    np.testing.assert_allclose(a.min_h, b.min_h, rtol=1e-12, atol=0)


def test_undisturbed_batch_is_the_undisturbed_run_for_every_seed():
    cfg = _cfg("pidb", "K2")
    b = simulate_batch(cfg, (0, 5))
    res, tr = _loop(cfg, 0)
    assert b.reasons() == ["duration", "duration"] and res.reason == "duration"
    assert b.min_h[0] == b.min_h[1] == pytest.approx((tr[:, 1] - 1.8 * tr[:, 0]).min(), rel=1e-12)
    assert b.min_h[0] > 0  # PIDB K2 keeps the headway in the paper scenario


def test_unsupported_configs_are_named():
    assert supports(_cfg("cbf-qp", None)) == "controller cbf-qp (only pidb, pid)"
    assert supports(make_run_config(world="sumo", controller="pidb")) == \
        "world sumo (only analytic)"  # fmt: skip
    assert "lead" in supports(_cfg("pidb", "K2", "lead:brake(at=5, decel=3, hold=2)"))
    with pytest.raises(ConfigError, match=re.escape("simulate_batch cannot run controller cbf-qp")):
        simulate_batch(_cfg("cbf-qp", None), SEEDS)
    with pytest.raises(ConfigError, match="seeds must not be empty"):
        simulate_batch(_cfg("pid", "K2"), ())
    assert REASONS[0] == "duration"


@pytest.mark.slow  # three numba compiles in fresh processes: about 10-20 s
def test_compiled_kernel_cache_follows_an_edit_of_a_callee_module(tmp_path):
    """numba keys its on-disk cache on the kernel's own file (numba issue 1833); the kernel
    calls functions of other modules, so its cache key also covers their source."""
    (tmp_path / "callee.py").write_text("def f():\n    return 1\n")
    (tmp_path / "caller.py").write_text("from callee import f\n\n\ndef g():\n    return f()\n")
    script = (
        f"import sys; sys.path.insert(0, {str(tmp_path)!r})\n"
        "import numba\nfrom numba.extending import register_jitable\nimport callee, caller\n"
        "from bas_acc.cosim.vectorized import _cache_on_disk\n"
        "register_jitable(callee.f)\nk = numba.njit(caller.g)\n_cache_on_disk(k, [callee.f])\n"
        "k.compile('int64()')\nprint(k(), sum(k.stats.cache_hits.values()))\n"
    )

    def run() -> str:
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             check=True, cwd=tmp_path)  # fmt: skip
        return out.stdout.strip()

    assert run() == "1 0"  # compiled and saved
    assert run() == "1 1"  # loaded from the cache
    (tmp_path / "callee.py").write_text("def f():\n    return 2\n")  # caller.py unchanged
    assert run() == "2 0"  # numba alone would load the stale "1"
