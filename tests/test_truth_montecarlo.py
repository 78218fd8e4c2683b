"""Monte Carlo: reproducible seeds across executors, NEES consistency.

The sample covariance of drawn constant errors is checked against the
covariance of the linearised response built from single-parameter truth
runs (finite differences, ``P = J diag(sigma^2) J^T``): a second,
independent formulation of the same covariance.
"""
import numpy as np
import pytest

from rinscov.earth import DEG, DEG_PER_H
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.truth import TruthConfig, monte_carlo, montecarlo, nees, simulate
from rinscov.truth.inject import parameter_vector

SIG = ImuErrors("sig", gyro=SensorErrors(bias=[0.01 * DEG_PER_H, 0.01 * DEG_PER_H, 0.0]),
                accel=SensorErrors(bias=[5e-5, 5e-5, 0.0]))


def _cfg(**kw):
    base = dict(imus=(SIG,), latitude=30 * DEG, duration=1800.0, sample_rate=5.0, output_interval=300.0, noise=False)
    base.update(kw)
    return TruthConfig(**base)


def force_processes(monkeypatch):
    """Processes whatever the work size (the rule is tested on its own)."""
    monkeypatch.setattr(montecarlo, "choose_workers", lambda n_runs, run_s, workers=None, **kw: workers or 2)


def _pool_pids():
    pool = montecarlo._pool
    return sorted(getattr(pool, "_processes", None) or {}) if pool is not None else []


def test_processes_match_serial_bit_for_bit(monkeypatch):
    force_processes(monkeypatch)
    noisy = ImuErrors("n", gyro=SensorErrors(bias=1e-8, white=1e-7), accel=SensorErrors(white=1e-4))
    cfg = _cfg(imus=(noisy,), noise=True)
    seen = []
    a = monte_carlo(cfg, 5, workers=1, seed=9)
    montecarlo.shutdown_pool()
    b = monte_carlo(cfg, 5, workers=2, seed=9, progress=lambda d, n: seen.append((d, n)))
    assert np.array_equal(a.errors, b.errors) and np.array_equal(a.parameters, b.parameters)
    assert seen[-1] == (5, 5) and len(seen) == 5
    assert a.metadata["seed_entropy"] == "9" and b.metadata["executed_on"] == "processes:2"
    # the next Monte Carlo reuses the started workers (and another configuration is fine)
    pids = _pool_pids()
    assert len(pids) == 2 and montecarlo._pool_ready(2)
    d = monte_carlo(cfg.replace(duration=900.0), 4, workers=2, seed=9)
    assert _pool_pids() == pids and d.metadata["executed_on"] == "processes:2"
    assert np.array_equal(d.errors, monte_carlo(cfg.replace(duration=900.0), 4, workers=1, seed=9).errors)
    c = monte_carlo(cfg, 5, workers=1, seed=10)
    assert not np.array_equal(a.errors, c.errors)
    montecarlo.shutdown_pool()
    assert montecarlo._pool is None and not montecarlo._pool_ready(2)


def test_worker_rule():
    six_hours = _cfg(duration=6 * 3600.0, sample_rate=200.0)       # as two IMUs at 100 Hz
    tiny = _cfg(duration=600.0, sample_rate=100.0)
    big, small = montecarlo.run_seconds(six_hours), montecarlo.run_seconds(tiny)
    assert 0.3 < big < 0.5 and small < 0.02           # 4.3e6 and 6e4 IMU samples
    choose = montecarlo.choose_workers
    start = montecarlo.START_SECONDS
    # a tiny Monte Carlo: serial, even when processes are asked for
    for w in (None, 1, 2, 8):
        assert choose(4, small, w, cpus=2, start_s=start) == 1
    # 8 x 6 h on two free cores: both, automatically or when asked for; never more than asked
    assert choose(8, big, None, cpus=2, start_s=start) == 2
    assert choose(8, big, 2, cpus=2, start_s=start) == 2
    assert choose(8, big, 1, cpus=2, start_s=start) == 1
    assert choose(8, big, 3, cpus=8, start_s=start) == 3
    assert 2 <= choose(8, big, None, cpus=8, start_s=start) <= 8
    # no free core beside this one (a busy machine), or one run: serial
    assert choose(8, big, 2, cpus=1, start_s=start) == 1
    assert choose(1, big, None, cpus=8, start_s=start) == 1
    # started workers cost nothing to start: less work pays
    assert choose(4, 0.1, 2, cpus=2, start_s=start) == 1
    assert choose(4, 0.1, 2, cpus=2, start_s=0.0) == 2
    # this process only waits while its workers start: the start-up is never hidden
    assert montecarlo.parallel_seconds(2, big, 2, 2.0, start) >= start + big
    # the estimate never beats serial by less than the margin
    for n, k, c in ((8, 2, 2.0), (3, 2, 2.0), (8, 4, 1.5)):
        t = montecarlo.parallel_seconds(n, big, k, c, start)
        assert (choose(n, big, k, cpus=c, start_s=start) > 1) == (t < montecarlo.PAYOFF * n * big)


def test_dask_cluster_matches_serial():
    distributed = pytest.importorskip("distributed")
    cfg = _cfg(duration=600.0)
    ref = monte_carlo(cfg, 2, workers=1, seed=4)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        got = monte_carlo(cfg, 2, scheduler=cl.scheduler_address, seed=4)
    assert np.array_equal(ref.errors, got.errors)
    assert got.metadata["executed_on"].startswith("dask:")


def test_sample_covariance_is_consistent_with_the_linear_response():
    cfg = _cfg()
    n_runs = 24
    mc = monte_carlo(cfg, n_runs, workers=1, seed=2024)
    # the drawn parameters are the IMU values times N(0, 1)
    sig = parameter_vector(SIG)
    on = np.flatnonzero(sig)
    z = mc.parameters[:, 0, on] / sig[on]
    assert np.all(np.abs(z) < 5)
    # linear response from one truth run per parameter
    base = simulate(cfg.replace(imus=(ImuErrors("0"),))).states[-1]
    J = []
    names = [("gyro", 0), ("gyro", 1), ("accel", 0), ("accel", 1)]
    for sensor, axis in names:
        b = np.zeros(3)
        b[axis] = getattr(SIG, sensor).bias[axis]
        imu = ImuErrors("1", **{sensor: SensorErrors(bias=b)})
        J.append(simulate(cfg.replace(imus=(imu,))).states[-1] - base)
    J = np.array(J).T                                  # (9, 4), per one sigma
    states = [0, 1, 3, 4]                              # horizontal position and velocity
    P = J[states] @ J[states].T
    res = mc.nees(P, states=states)
    assert res.consistent, (res.mean, res.lower, res.upper)
    # a covariance four times too small is caught
    assert not mc.nees(P / 4, states=states).consistent


def test_nees_bounds():
    rng = np.random.default_rng(5)
    P = np.array([[4.0, 1.0], [1.0, 2.0]])
    x = rng.multivariate_normal([0, 0], P, size=500)
    r = nees(x, P)
    assert r.dof == 2 and r.n_runs == 500 and r.consistent
    assert r.lower < 2.0 < r.upper
    assert not nees(3 * x, P).consistent
    xt = rng.multivariate_normal([0, 0], P, size=(300, 4))
    rt = nees(xt, np.stack([P] * 4))
    assert rt.mean.shape == (4,) and np.all(rt.consistent)
    with pytest.raises(ValueError, match="positive definite"):
        nees(x, -P)
    with pytest.raises(ValueError, match="does not fit"):
        nees(x, np.eye(3))


def test_bad_arguments():
    with pytest.raises(ValueError, match="n_runs"):
        monte_carlo(_cfg(), 0)
    with pytest.raises(ValueError, match="workers"):
        monte_carlo(_cfg(), 2, workers=0)
    with pytest.raises(ValueError, match="workers"):
        monte_carlo(_cfg(), 2, workers=2.0)
    with pytest.raises(ValueError, match="draw"):
        monte_carlo(_cfg(), 2, workers=1, draw="uniform")
