"""Propagation: discretisation accuracy, fast path, covariance properties."""
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm

from rinscov import earth
from rinscov import io as modelfiles
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.linear.errormodel import ErrorModel
from rinscov.linear.propagate import PropagationError, Propagator, UpdateEvent, propagate_scenario
from rinscov.scenario import InitialErrors, Scenario

MODELS = "models"


@pytest.fixture(scope="module")
def files():
    return {k: modelfiles.load(f"{MODELS}/{p}.toml") for k, p in (
        ("imu1", "imu/paper_imu1"), ("imu2", "imu/paper_imu2"), ("six", "schemes/six_position"),
        ("four", "schemes/four_position"), ("joint", "schemes/joint_six_position"))}


def noisy(imu, rng):
    """IMU with bias instability and random walks added (exercises the
    sensor-noise discretisation)."""
    g = replace(imu.gyro, bias_instability=np.full(3, 3e-4 * earth.DEG_PER_H), correlation_time=1800.0,
                random_walk=np.full(3, 1e-5 * earth.DEG_PER_H / 60.0))
    a = replace(imu.accel, bias_instability=np.full(3, 2e-6 * earth.G0), correlation_time=3600.0,
                random_walk=np.full(3, 1e-8))
    return replace(imu, gyro=g, accel=a)


def relerr(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("case", ["four", "joint"])
def test_fast_path_equals_step_by_step(files, case):
    """Monodromy + repeated squaring vs stepping every second over 3 h, with
    outputs inside cycles (the ripple); the 4-position cycle (496.39 s) is
    not a multiple of the step, so the two grids differ there."""
    rng = np.random.default_rng(7)
    if case == "four":
        sc = Scenario("f", (noisy(files["imu1"], rng),), scheme=files["four"], latitude=0.6,
                      duration=10800.0, initial=InitialErrors(attitude=1e-5, position=5.0))
    else:
        sc = Scenario("j", (noisy(files["imu1"], rng), files["imu2"]), schedule=files["joint"],
                      policy="paper", latitude=0.6, duration=10800.0)
    times = np.array([0.0, 137.0, 3600.0, 7777.5, 10800.0])
    rs = propagate_scenario(sc, times=times, method="steps")
    rf = propagate_scenario(sc, times=times, method="fast")
    assert rs.method == "steps" and rf.method == "fast"
    assert relerr(rf.x, rs.x) < 1e-9
    for i in range(1, len(times)):
        assert relerr(rf.P[i], rs.P[i]) < 1e-9


def test_step_halving(files):
    """Rotating 6-position IMU, 2 h: with 4-point Gauss-Legendre (order 8 in
    h w, w = 3 deg/s: (0.05)^8 ~ 4e-11) halving the 1 s step changes the
    errors by < 1e-9 relative; with the 1-point midpoint rule the change is
    second order (ratio of successive changes ~ 4)."""
    sc = Scenario("s", (files["imu1"],), scheme=files["six"], latitude=0.5, duration=7200.0,
                  initial=InitialErrors(attitude=1e-5))
    t = np.array([0.0, 3600.0, 7200.0])

    def x(step, m):
        return propagate_scenario(sc, times=t, covariance=False, method="steps", step=step,
                                  quad_nodes=m).x
    assert relerr(x(0.5, 4), x(1.0, 4)) < 1e-9
    x4, x2, x1 = x(4.0, 1), x(2.0, 1), x(1.0, 1)
    ratio = np.max(np.abs(x4 - x2)) / np.max(np.abs(x2 - x1))
    assert 3.0 < ratio < 5.0
    assert relerr(x1, x(1.0, 4)) < 1e-4


def test_van_loan_noise_matches_quadrature(files):
    """Discrete ARW/VRW noise of one constant step: Van Loan against direct
    adaptive quadrature of int_0^h e^{F s} W e^{F^T s} ds."""
    sc = Scenario("s", (files["imu1"],), latitude=0.5)
    m = ErrorModel(sc)
    p = Propagator(m)
    F = m.F_nav(0.0)
    W = sum(m.nav_noise(s, np.array([0.0]))[0] for s in m.noise_sources)
    h = 60.0
    Q = p._vanloan(F, np.array([h]), W[None])[0]
    ref, _ = quad_vec(lambda s: expm(F * s) @ W @ expm(F * s).T, 0.0, h, epsabs=0, epsrel=1e-13)
    np.testing.assert_allclose(Q, ref, rtol=1e-10, atol=1e-14 * np.max(np.abs(ref)))


def test_sensor_noise_matches_full_van_loan(files):
    """Random-walk and Gauss-Markov noise over one constant step (strapdown at
    rest): the nested quadrature against Van Loan on the full augmented
    system [[F_nav, B], [0, -diag(1/tau)]]."""
    rng = np.random.default_rng(1)
    sc = Scenario("s", (noisy(files["imu1"], rng),), latitude=0.5)
    m = ErrorModel(sc)
    groups = [[s] for s in m.noise_sources if s.kind == "sensor"]
    p = Propagator(m, groups=groups)
    h = 10.0
    tr = p.transitions(np.array([0.0]), np.array([h]), np.array([True]))
    Fa = np.zeros((m.n, m.n))
    Fa[:9, :9] = m.F_nav(0.0)
    Fa[:9, 9:] = m.B(np.array([0.0]))[0]
    Fa[9:, 9:] = -np.diag(m.decay)
    for g, (Qnn, Qns, Qss) in zip(groups, tr["Q"]):
        src = g[0]
        Wa = np.zeros((m.n, m.n))
        Wa[list(src.states), list(src.states)] = src.intensity
        M = np.zeros((2 * m.n, 2 * m.n))
        M[:m.n, :m.n] = -Fa
        M[:m.n, m.n:] = Wa
        M[m.n:, m.n:] = Fa.T
        E = expm(M * h)
        Qref = E[m.n:, m.n:].T @ E[:m.n, m.n:]
        got = np.zeros((m.n, m.n))
        got[:9, :9], got[:9, 9:], got[9:, :9] = Qnn[0], Qns[0], Qns[0].T
        got[9:, 9:] = np.diag(Qss[0])
        np.testing.assert_allclose(got, Qref, rtol=1e-8, atol=1e-12 * np.max(np.abs(Qref)))
    # the transition itself: Phi = expm(F_aug h)
    Phi = expm(Fa * h)
    np.testing.assert_allclose(tr["A"][0], Phi[:9, :9], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(tr["N"][0], Phi[:9, 9:], rtol=1e-10, atol=1e-12 * np.max(np.abs(Phi[:9, 9:])))
    np.testing.assert_allclose(tr["D"][0], np.diag(Phi[9:, 9:]), rtol=1e-14)


def test_covariance_symmetric_psd_over_30_days(files):
    """Joint scheme, all 60 sensor states of both IMUs plus Gauss-Markov
    states and random walks, 30 days on the fast path."""
    rng = np.random.default_rng(5)
    sc = Scenario("j", (noisy(files["imu1"], rng), noisy(files["imu2"], rng)), schedule=files["joint"],
                  latitude=0.7, duration=30 * 86400.0, initial=InitialErrors(attitude=1e-5, velocity=1e-3))
    r = propagate_scenario(sc, times=np.array([0.0, 86400.0, 10 * 86400.0, 30 * 86400.0]))
    for P in r.P:
        assert np.array_equal(P, P.T)
        ev = np.linalg.eigvalsh(P)
        assert ev.min() >= -1e-12 * ev.max()
    assert r.sigma[-1, 6] > r.sigma[1, 6] > 0


def test_single_constant_source_covariance_is_outer_product(files):
    """One random constant source with sigma = its stated value: the
    covariance equals the outer product of the deterministic response
    (P = Phi s s^T Phi^T), on both paths."""
    imu = ImuErrors("one", gyro=SensorErrors(asym=[0, 0, 0.5e-6]))
    sc = Scenario("s", (imu,), scheme=files["six"], latitude=0.5, duration=7200.0)
    t = np.array([0.0, 1234.0, 7200.0])
    for method in ("fast", "steps"):
        r = propagate_scenario(sc, times=t, method=method)
        for x, P in zip(r.x, r.P):
            np.testing.assert_allclose(P, np.outer(x, x), rtol=1e-10, atol=1e-12 * np.max(np.abs(P)) + 1e-300)


def test_update_events_on_both_paths(files):
    """An update hook (here a perfect position fix) runs at its time on both
    paths; the two agree afterwards and the fix takes effect."""
    calls = []

    def fix(t, x, P):
        calls.append(t)
        x = x.copy()
        x[6:9] = 0.0
        P = P.copy()
        P[6:9, :] = 0.0
        P[:, 6:9] = 0.0
        return x, P
    sc = Scenario("s", (files["imu1"],), scheme=files["six"], latitude=0.5, duration=7200.0)
    ev = [UpdateEvent(1234.5, fix, "fix")]
    t = np.array([0.0, 1234.5, 3600.0])
    rs = propagate_scenario(sc, times=t, method="steps", updates=ev)
    rf = propagate_scenario(sc, times=t, method="fast", updates=ev)
    assert calls == [1234.5, 1234.5]
    assert np.all(rs.x[1, 6:9] == 0.0) and np.all(rf.P[1, 6:9, 6:9] == 0.0)
    assert relerr(rf.x, rs.x) < 1e-9 and relerr(rf.P[2], rs.P[2]) < 1e-9
    plain = propagate_scenario(sc, times=t, method="fast")
    assert abs(plain.x[2, 6] - rf.x[2, 6]) > 0


def test_bad_requests(files):
    sc = Scenario("s", (files["imu1"],), scheme=files["six"], duration=600.0)
    with pytest.raises(PropagationError, match="increasing"):
        propagate_scenario(sc, times=np.array([10.0, 5.0]))
    moving = replace(sc, vehicle=replace(sc.vehicle, speed=5.0))
    with pytest.raises(PropagationError, match="does not apply"):      # not one whole cycle
        propagate_scenario(moving, times=np.array([0.0, 10.0]), method="fast")
    with pytest.raises(PropagationError, match="quad_nodes"):
        Propagator(ErrorModel(sc), quad_nodes=0)


def test_result_exports(files):
    sc = Scenario("s", (files["imu1"],), scheme=files["six"], latitude=0.5, duration=1200.0, output_step=600.0)
    r = propagate_scenario(sc)
    csv = r.to_csv().splitlines()
    assert len(csv) == 4 and csv[0].startswith("time_s,pos_E_m")
    assert "pos_H_sigma_m" in csv[0]
    import json
    doc = json.loads(r.to_json())
    assert doc["states"][:3] == ["psi_E", "psi_N", "psi_U"]
    np.testing.assert_allclose(doc["columns"]["pos_H_m"], r.horizontal)


@pytest.mark.parametrize("method", ["fast", "steps"])
def test_kept_outputs_equal_the_full_covariance(files, method, monkeypatch):
    """keep_covariance=False keeps the output variances only, an array of
    times the full covariance there: the same numbers as the full result
    (y_var = diag(H P H^T), y_cov_EN its east-north element), and the step
    path cut into chunks of 3 output times equals the one in a single block
    (outputs are grid points)."""
    import rinscov.linear.propagate as propagate
    sc = Scenario("j", (files["imu1"], files["imu2"]), schedule=files["joint"], latitude=0.53, duration=3 * 3600.0,
                  initial=InitialErrors(position=[10.0, 10.0, 0.0]))
    t = np.arange(0.0, sc.duration + 1, 600.0)
    full = propagate_scenario(sc, times=t, method=method)
    H = ErrorModel(sc).output_map(0.0)
    HPH = np.einsum("ij,njk,lk->nil", H, full.P, H)
    assert relerr(full.y_var, np.einsum("nii->ni", HPH)) < 1e-13
    assert relerr(full.y_cov_EN, HPH[:, 0, 1]) < 1e-13 and np.max(np.abs(full.y_cov_EN)) > 0
    monkeypatch.setattr(propagate, "CHUNK", 3)
    lean = propagate_scenario(sc, times=t, method=method, keep_covariance=[t[4], t[-1]])
    assert lean.P is None and list(lean.P_times) == [t[4], t[-1]]
    assert relerr(lean.P_kept, full.P[[4, -1]]) < 1e-13
    nn = ErrorModel(sc).n_nav
    assert lean.x_states == full.states[:nn] and np.array_equal(lean.state("dr_E"), lean.x[:, 6])
    with pytest.raises(PropagationError):
        lean.state("imu1.gyro_bias_x")
    for a, b in ((lean.x, full.x[:, :nn]), (lean.y, full.y), (lean.y_var, full.y_var),
                 (lean.y_cov_EN, full.y_cov_EN)):
        assert relerr(a, b) < 1e-13
    with pytest.raises(PropagationError):
        propagate_scenario(sc, times=t, keep_covariance=[123.0])


@pytest.mark.parametrize("full_sensor_block", [False, True])
def test_block_covariance_transition_equals_dense(full_sensor_block):
    """The fast paths' covariance transition (block form, with a shortcut for
    a diagonal sensor block) against the dense ``Phi P Phi^T + Q``."""
    from rinscov.linear.propagate import Transition, _apply_cov_q
    rng = np.random.default_rng(11)
    nn, m = 9, 20
    A, N, D = rng.normal(size=(nn, nn)), rng.normal(size=(nn, m)), rng.uniform(0.5, 1.0, m)
    M = rng.normal(size=(nn + m, nn + m))
    P = M @ M.T
    if not full_sensor_block:
        P[nn:, nn:] = np.diag(rng.uniform(1.0, 2.0, m))
    Mq = rng.normal(size=(nn + m, nn + m))
    Q = Mq @ Mq.T
    Phi = Transition(A, N, D, [Q]).Phi
    out = _apply_cov_q(A, N, D, P, Q)
    assert relerr(out, Phi @ P @ Phi.T + Q) < 1e-14
    assert np.array_equal(out, out.T)
