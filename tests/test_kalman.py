"""Kalman analysis: closed forms, Joseph form, consider analysis (second
formulation and Monte Carlo), fast path vs step by step, aiding files."""
import math
import os
from dataclasses import replace

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.linalg import expm, solve_discrete_are
from scipy.stats import chi2

from rinscov import earth
from rinscov import io as modelfiles
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.io.modelfiles import ModelFileError
from rinscov.io.scenariofiles import load_scenario
from rinscov.linear import kalman
from rinscov.linear.errormodel import ErrorModel, _dgravity
from rinscov.linear.kalman import (
    JointStep,
    KalmanError,
    consider_joint,
    embedding_matrix,
    filter_scenario,
    fix_interval_table,
    joseph,
    kalman_gain,
    kalman_scenario,
    optimal_update,
)
from rinscov.linear.propagate import Propagator
from rinscov.scenario import Aiding, FilterModel, InitialErrors, Measurement, Scenario, ScenarioError, VerticalChannel

MODELS = "models"
H1 = 3600.0


@pytest.fixture(scope="module")
def files():
    return {k: modelfiles.load(f"{MODELS}/{p}.toml") for k, p in (
        ("imu1", "imu/paper_imu1"), ("imu2", "imu/paper_imu2"), ("six", "schemes/six_position"),
        ("four", "schemes/four_position"))}


def noisy(imu):
    """IMU 1 with Gauss-Markov biases and a rate random walk (process noise
    on sensor states, so the truth has states a filter may leave out)."""
    g = replace(imu.gyro, bias_instability=np.full(3, 3e-3 * earth.DEG_PER_H), correlation_time=1800.0,
                random_walk=np.full(3, 1e-4 * earth.DEG_PER_H / 60.0))
    a = replace(imu.accel, bias_instability=np.full(3, 2e-5 * earth.G0), correlation_time=3600.0)
    return replace(imu, gyro=g, accel=a)


def relerr(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


# ====================================================== scalar closed forms
def test_constant_observed_n_times():
    """A constant x ~ N(0, p0) measured N times with noise sigma r: the
    posterior variance is 1/(1/p0 + N/r^2) (information form of the update:
    1/p_k = 1/p_{k-1} + 1/r^2).  Checked on the update routine and on the joint
    (state, estimate) formulation, whose true variance equals the filter's."""
    p0, r, N = 4.0, 0.5, 7
    expected = 1.0 / (1.0 / p0 + N / r**2)
    P = np.array([[p0]])
    one, R = np.array([[1.0]]), np.array([[r * r]])
    for _ in range(N):
        _, P, _ = optimal_update(P, one, R)
    assert P[0, 0] == pytest.approx(expected, rel=1e-13)
    steps = [JointStep("update", one, R, one, R)] * N
    Pe, Pf = consider_joint(steps, [[p0]], [[p0]])[-1]
    assert Pe[0, 0] == pytest.approx(expected, rel=1e-12)
    assert Pf[0, 0] == pytest.approx(expected, rel=1e-12)
    # the filter thinks r is 0.25: its own variance follows the formula with
    # 0.25, the true one is sum_k K_k^2 r^2 + (prod (1 - K_k))^2 p0
    rf = 0.25
    Pe, Pf = consider_joint([JointStep("update", one, R, one, np.array([[rf * rf]]))] * N, [[p0]], [[p0]])[-1]
    assert Pf[0, 0] == pytest.approx(1.0 / (1.0 / p0 + N / rf**2), rel=1e-12)
    # K_k = p_{k-1}/(p_{k-1} + rf^2) with the filter's p; then the error recursion by hand
    pf, pe = p0, p0
    for _ in range(N):
        K = pf / (pf + rf**2)
        pe = (1 - K) ** 2 * pe + K**2 * r**2
        pf = (1 - K) * pf
    assert Pe[0, 0] == pytest.approx(pe, rel=1e-12)
    assert Pe[0, 0] > expected            # a mismatched filter is worse than the optimal one


def test_random_walk_steady_state_riccati():
    """Random walk x_{k+1} = x_k + w (var q) measured every step (var r^2):
    the prior variance tends to the root of P^2 - q P - q r^2 = 0, i.e.
    P = (q + sqrt(q^2 + 4 q r^2)) / 2 (scalar discrete Riccati equation,
    P = P r^2/(P + r^2) + q); the same from scipy's DARE solver.  A
    constant-velocity model observed in position is checked against the DARE."""
    q, r = 0.3, 1.2
    one = np.array([[1.0]])
    steps = []
    for _ in range(200):
        steps += [JointStep("propagate", one, [[q]], one, [[q]]), JointStep("update", one, [[r * r]], one, [[r * r]])]
    out = consider_joint(steps, [[50.0]], [[50.0]])
    prior = out[-2][0][0, 0]
    formula = 0.5 * (q + math.sqrt(q * q + 4 * q * r * r))
    assert prior == pytest.approx(formula, rel=1e-12)
    assert prior == pytest.approx(solve_discrete_are(one, one, [[q]], [[r * r]])[0, 0], rel=1e-10)
    # constant velocity, white acceleration density s2, steps of dt (Bar-Shalom et al. 2001, sec. 6.2)
    dt, s2, rr = 2.0, 0.05, 0.7**2
    F = np.array([[1.0, dt], [0.0, 1.0]])
    Q = s2 * np.array([[dt**3 / 3, dt**2 / 2], [dt**2 / 2, dt]])
    H = np.array([[1.0, 0.0]])
    P = np.diag([100.0, 10.0])
    for _ in range(300):
        P = F @ P @ F.T + Q
        prior = P
        _, P, _ = optimal_update(P, H, np.array([[rr]]))
    dare = solve_discrete_are(F.T, H.T, Q, np.array([[rr]]))
    assert relerr(prior, dare) < 1e-10


# =============================================================== Joseph form
def test_joseph_form(rng):
    """For the optimal gain the Joseph form equals the standard forms
    (I - K H) P and P - K S K^T, and filterpy's own update; for a suboptimal
    gain it is the true covariance of e+ = (I - K H) e - K v and stays
    PSD, where (I - K H) P is neither symmetric nor PSD (scalar: P = H = R = 1,
    K = 2.5: (1 - K) P = -1.5 but (1 - K)^2 + K^2 = 8.5)."""
    from filterpy.kalman import update as filterpy_update
    n, m = 12, 3
    A = rng.normal(size=(n, n))
    P = A @ A.T + 0.1 * np.eye(n)
    H = rng.normal(size=(m, n))
    R = np.diag(rng.uniform(0.5, 2.0, m))
    K = kalman_gain(P, H, R)
    S = H @ P @ H.T + R
    Pj = joseph(P, K, H, R)
    assert relerr(Pj, (np.eye(n) - K @ H) @ P) < 1e-12
    assert relerr(Pj, P - K @ S @ K.T) < 1e-12
    _, Pf, _, Kf, _, _ = filterpy_update(np.zeros(n), P, np.zeros(m), R, H, return_all=True)
    assert relerr(K, Kf) < 1e-12 and relerr(Pj, Pf) < 1e-12
    _, Pu, Ku = optimal_update(P, H, R)
    assert relerr(Pu, Pj) < 1e-12 and relerr(Ku, K) < 1e-12
    for scale in (0.3, 2.5, 10.0):
        Ks = scale * K + rng.normal(size=K.shape)
        Pjs = joseph(P, Ks, H, R)
        assert np.min(np.linalg.eigvalsh(Pjs)) > -1e-12 * np.max(np.abs(Pjs))
        assert np.all(np.diag(Pjs) >= np.diag(Pj) * (1 - 1e-12))        # no gain beats the optimal one
    one = np.array([[1.0]])
    assert joseph(one, np.array([[2.5]]), one, one)[0, 0] == pytest.approx(8.5, rel=1e-15)
    assert ((1 - 2.5) * one)[0, 0] == -1.5


# ============================================================ scenario level
def small(files, **kw):
    base = dict(latitude=0.5, duration=4 * H1,
                initial=InitialErrors(attitude=2e-5, velocity=0.05, position=20.0))
    base.update(kw)
    imu = base.pop("imu", files["imu1"])
    return Scenario("small", (imu,), scheme=base.pop("scheme", files["six"]), **base)


MEAS = (Measurement("position", 10.0, 1800.0, filter_sigma=3.0),
        Measurement("zero_velocity", 0.02, 600.0, filter_sigma=0.01))
MISMATCH = FilterModel(sigma_scale=0.5, ignores=("gm", "asym", "gyro_mis"))


def test_first_update_and_posterior(files):
    """Before the first update the aided and free-inertial variances are the
    same; a fix of sigma r much smaller than the prior leaves var ~ r^2
    (C+ = R - R (C + R)^-1 R, relative deviation ~ r^2 / C ~ 1e-10); the
    output at an update time is the posterior, the prior is kept."""
    sc = small(files)
    r = kalman_scenario(sc, Aiding((Measurement("position", 1e-3, H1),)), times=np.arange(0.0, 4 * H1 + 1, 600.0))
    first = r.updates[0]
    assert first.time == H1 and first.kinds == ("position",)
    assert relerr(first.prior_var, r.variance_at(H1, "unaided")) < 1e-12
    assert first.post_var[0] == pytest.approx(1e-6, rel=1e-6)
    assert first.post_var[1] == pytest.approx(1e-6, rel=1e-6)
    j = int(np.flatnonzero(r.time == H1)[0])
    assert relerr(r.var[j], first.post_var) < 1e-12
    assert relerr(r.variance_at(H1), first.prior_var) < 1e-12
    assert r.horizontal_at(H1, side="post") < 2e-3 < r.horizontal_at(H1)
    assert r.peak_horizontal(4 * H1) >= r.horizontal_at(H1)


def test_more_fixes_never_hurt(files):
    """With an optimal filter, adding measurements never increases the
    covariance (the posterior information only grows): fixes every 4 h,
    2 h, 1 h are nested sets, so the 1-sigma just before each time is
    non-increasing down the table."""
    sc = small(files, duration=8 * H1)
    tab = fix_interval_table(sc, intervals=(None, 4 * H1, 2 * H1, H1), sigma=10.0,
                             times=(H1, 4 * H1, 8 * H1), grid=1800.0)
    vals = np.array([r["sigma_m"] for r in tab.rows])
    assert np.all(np.diff(vals, axis=0) <= 1e-9 * vals[:-1])
    assert vals[-1, -1] < 0.5 * vals[0, -1]
    assert vals[1, 0] == pytest.approx(vals[0, 0], rel=1e-12)        # no fix before 1 h yet
    assert [r["n_fixes"] for r in tab.rows] == [0, 2, 4, 8]
    md, txt = tab.to_markdown(), tab.to_text()
    assert "| every 2 h |" in md and "none (free inertial)" in txt


def test_consider_with_true_model_is_the_filter(files):
    """A filter whose model is the truth (given explicitly, so the consider
    recursion runs): the true covariance equals the filter's own and the
    optimal filter's, to rounding."""
    sc = small(files, imu=noisy(files["imu1"]))
    ms = tuple(replace(m, filter_sigma=None) for m in MEAS)
    t = np.arange(0.0, 4 * H1 + 1, 600.0)
    rc = kalman_scenario(sc, Aiding(ms, FilterModel(imus=sc.imus)), times=t, unaided=False)
    ro = kalman_scenario(sc, Aiding(ms), times=t, unaided=False)
    assert rc.consider and not ro.consider
    assert relerr(rc.var, rc.var_filter) < 1e-10
    assert relerr(rc.var, ro.var) < 1e-10


@pytest.fixture(scope="module")
def mismatched(files):
    """Truth with Gauss-Markov states; a filter with half the sigmas, no
    Gauss-Markov states, no asymmetry, no gyro misalignment, and smaller
    measurement sigmas.  Discrete matrices over each 600 s interval from the
    step-by-step propagator of both models."""
    sc = small(files, imu=noisy(files["imu1"]))
    aid = Aiding(MEAS, MISMATCH)
    t = np.arange(0.0, 4 * H1 + 1, 600.0)
    res = kalman_scenario(sc, aid, times=t, unaided=False)
    truth = ErrorModel(sc)
    fmodel = ErrorModel(filter_scenario(sc, MISMATCH))
    pt, pf = Propagator(truth), Propagator(fmodel)
    segs = []
    for a, b in zip(t[:-1], t[1:]):
        st, sf = pt.segment(a, b), pf.segment(a, b)
        segs.append((b, st.Phi, st.Q[0], sf.Phi, sf.Q[0]))
    M = embedding_matrix(truth, fmodel)
    Ho = truth.output_map(0.0)
    return dict(sc=sc, res=res, truth=truth, fmodel=fmodel, segs=segs, M=M, Ho=Ho)


def _meas(Ho, t):
    """H, R_true, R_filter of the updates due at t (position every 1800 s,
    zero velocity every 600 s)."""
    Hs, rt, rf = [Ho[[3, 4]]], [0.02**2] * 2, [0.01**2] * 2
    if abs(t / 1800.0 - round(t / 1800.0)) < 1e-9:
        Hs.insert(0, Ho[[0, 1]])
        rt, rf = [10.0**2] * 2 + rt, [3.0**2] * 2 + rf
    return np.vstack(Hs), np.diag(rt), np.diag(rf)


def test_consider_equals_joint_system(mismatched):
    """The consider recursion of rinscov.linear.kalman (true propagation, Joseph
    update with the filter's gain embedded by state name) against the
    joint (true state, filter estimate) system on the discrete matrices,
    which needs no assumption on the two models: same true and believed
    covariances at every update, to 1e-8 relative."""
    d = mismatched
    M, Ho = d["M"], d["Ho"]
    steps, at = [], []
    for b, Pt, Qt, Pf, Qf in d["segs"]:
        H, Rt, Rf = _meas(Ho, b)
        steps += [JointStep("propagate", Pt, Qt, Pf, Qf), JointStep("update", H, Rt, H @ M, Rf)]
        at.append(b)
    P0t = np.diag(d["truth"].initial_sigma() ** 2)
    P0f = np.diag(d["fmodel"].initial_sigma() ** 2)
    out = consider_joint(steps, P0t, P0f, M)
    res = d["res"]
    Hf = Ho[:, :9] @ M[:9, :9]
    for k, b in enumerate(at):
        Pe, Pf = out[2 * k + 1]
        j = int(np.flatnonzero(res.time == b)[0])
        assert relerr(np.diag(Ho @ Pe @ Ho.T), res.var[j]) < 1e-8
        Hfo = np.zeros((9, Pf.shape[0]))
        Hfo[:, :9] = Hf
        assert relerr(np.diag(Hfo @ Pf @ Hfo.T), res.var_filter[j]) < 1e-8
    # and the joint system with the filter = the truth reduces to the filter
    same = [JointStep(s.kind, s.a, s.b, s.a, s.b) for s in steps]
    Pe, Pf = consider_joint(same, P0t, P0t)[-1]
    assert relerr(Pe, Pf) < 1e-9


def _psd_sqrt(Q):
    w, V = np.linalg.eigh(0.5 * (Q + Q.T))
    return V * np.sqrt(np.clip(w, 0.0, None))


def test_consider_monte_carlo(mismatched):
    """Monte Carlo of the linear system: 2000 runs (seeded Generator) of the
    true errors and of the mismatched filter (its gains from an independent
    filterpy KalmanFilter on the filter's own discrete model) against the
    consider covariance, for six outputs just before the update at 2 h and
    just after the one at 4 h.

    Bounds: e is Gaussian, so (N-1) s^2 / sigma^2 ~ chi2(N-1); the
    two-sided 99.9 % interval for N = 2000 is about +-10.4 % of the
    variance.  Twelve checks at 0.1 % each: a correct implementation fails
    with probability < 1.2 % for a random seed (none for this one).  The
    means must lie within 4 sigma / sqrt(N).  The filter's own (optimistic)
    variances must fall outside the interval, so the test can tell."""
    d = mismatched
    rng = np.random.default_rng(20261215)
    N = 2000
    M, Ho = d["M"], d["Ho"]
    nt, nf = M.shape
    x = d["truth"].initial_sigma()[:, None] * rng.standard_normal((nt, N))
    xh = np.zeros((nf, N))
    kf = KalmanFilter(dim_x=nf, dim_z=2)
    kf.x = np.zeros((nf, 1))
    kf.P = np.diag(d["fmodel"].initial_sigma() ** 2)
    rows = [0, 1, 3, 4, 6, 8]
    samples = {}
    for b, Pt, Qt, Pf, Qf in d["segs"]:
        x = Pt @ x + _psd_sqrt(Qt) @ rng.standard_normal((nt, N))
        xh = Pf @ xh
        kf.predict(F=Pf, Q=Qf)
        if b == 2 * H1:
            samples[("prior", b)] = Ho @ (x - M @ xh)
        H, Rt, Rf = _meas(Ho, b)
        Hf = H @ M
        kf.dim_z = H.shape[0]          # filterpy < 2 checks z against dim_z even when H is given
        kf.update(np.zeros((H.shape[0], 1)), R=Rf, H=Hf)
        z = H @ x + np.sqrt(np.diag(Rt))[:, None] * rng.standard_normal((H.shape[0], N))
        xh = xh + kf.K @ (z - Hf @ xh)
        if b == 4 * H1:
            samples[("post", b)] = Ho @ (x - M @ xh)
    lo, hi = chi2.ppf(0.0005, N - 1) / (N - 1), chi2.ppf(0.9995, N - 1) / (N - 1)
    assert 0.89 < lo < 0.91 and 1.09 < hi < 1.11
    res = d["res"]
    outside = 0
    for (side, b), e in samples.items():
        var = res.variance_at(b, "true", side)
        belief = res.variance_at(b, "filter", side)
        for i in rows:
            ratio = np.var(e[i], ddof=1) / var[i]
            assert lo < ratio < hi, (side, b, i, ratio)
            assert abs(np.mean(e[i])) < 4.0 * math.sqrt(var[i] / N)
            outside += not (lo < np.var(e[i], ddof=1) / belief[i] < hi)
    assert outside == 2 * len(rows)


def test_fast_path_equals_steps_with_aiding(files):
    """Position fixes, zero-velocity updates every 700 s (at six in-cycle
    offsets of the 600 s six-position cycle), an update at 1234.5 s (inside
    a 1 s step) and a mismatched filter: the fast path and 1 s steps agree
    to 1e-9."""
    sc = small(files, duration=3 * H1)
    aid = Aiding((Measurement("position", 10.0, H1), Measurement("zero_velocity", 0.02, 700.0, end=2 * H1),
                  Measurement("position", 5.0, 4000.0, start=1234.5, end=1234.5)),
                 FilterModel(sigma_scale=0.5))
    t = np.array([0.0, 1000.0, H1, 7777.5, 3 * H1])
    rf = kalman_scenario(sc, aid, times=t, method="fast", unaided=False)
    rs = kalman_scenario(sc, aid, times=t, method="steps", unaided=False)
    assert rf.method == "fast" and rs.method == "steps"
    assert len(rf.updates) == len(rs.updates) == 3 + 10 + 1
    for a, b in zip(rf.updates, rs.updates):
        assert a.time == b.time and a.kinds == b.kinds
        assert relerr(a.prior_var, b.prior_var) < 1e-9 and relerr(a.post_var, b.post_var) < 1e-9
    assert relerr(rf.var, rs.var) < 1e-9 and relerr(rf.var_filter, rs.var_filter) < 1e-9
    assert relerr(rf.y, rs.y) < 1e-9


def test_depth_on_free_vertical_channel():
    """Free vertical channel, only a vertical VRW q, depth every h = 10 s
    (sigma r): the prior depth variance settles at the 2-state DARE of
    [dv_U, dr_U] with d dv_U/dt = -(dg/dh) dr_U + w.  The 2-state model
    drops the Coriolis coupling 2 Omega cos L of dv_U with dv_E; its
    relative effect is ~ 4 Omega^2 cos^2 L / w_c^2 with the filter's
    bandwidth w_c = (q / (r^2 h))^(1/4) = 8e-3 rad/s, i.e. 3e-4: bound 1e-3."""
    vrw, r, h = 1e-4, 0.5, 10.0
    imu = ImuErrors("vertical", accel=SensorErrors(white=[0.0, 0.0, vrw]))
    sc = Scenario("v", (imu,), latitude=0.0, duration=H1, vertical=VerticalChannel("free"))
    res = kalman_scenario(sc, Aiding((Measurement("depth", r, h),)), times=np.array([0.0, H1]))
    assert res.updates[-1].kinds == ("depth",)
    _, gh = _dgravity(0.0, 0.0)
    F = np.array([[0.0, -gh], [1.0, 0.0]])
    Mv = np.zeros((4, 4))
    Mv[:2, :2], Mv[:2, 2:], Mv[2:, 2:] = -F, np.diag([vrw**2, 0.0]), F.T
    E = expm(Mv * h)
    Phi = E[2:, 2:].T
    Q = Phi @ E[:2, 2:]
    dare = solve_discrete_are(Phi.T, np.array([[0.0], [1.0]]), Q, np.array([[r * r]]))
    assert res.updates[-1].prior_var[2] == pytest.approx(dare[1, 1], rel=1e-3)
    assert res.var_unaided[-1, 2] > 1e3 * dare[1, 1]          # the free channel diverges unaided


def test_results_render(files):
    sc = small(files, imu=noisy(files["imu1"]))
    r = kalman_scenario(sc, Aiding(MEAS, MISMATCH), times=np.arange(0.0, 4 * H1 + 1, 1800.0))
    rows = r.summary([H1, 4 * H1])
    assert rows[1]["aided_m"] < rows[1]["unaided_m"] and rows[1]["filter_m"] < rows[1]["aided_m"]
    txt, md, csv = r.to_text([H1, 4 * H1]), r.to_markdown([H1, 4 * H1]), r.to_csv()
    assert "believes [m]" in txt and "ignores gm, asym, gyro_mis" in txt
    assert md.count("\n|") == 4 and "filter believes" in md
    lines = csv.splitlines()
    assert lines[0].startswith("time_s,pos_E_sigma_m") and "pos_H_sigma_filter_m" in lines[0]
    assert len(lines) == 1 + len(r.time)
    with pytest.raises(KalmanError, match="not an output time"):
        r.variance_at(1234.0)


# ======================================================= errors and files
def test_bad_requests(files):
    sc = small(files)
    with pytest.raises(KalmanError, match="no aiding"):
        kalman_scenario(sc)
    with pytest.raises(ScenarioError, match="vertical"):
        kalman_scenario(sc, Aiding((Measurement("depth", 1.0, 10.0),)))
    with pytest.raises(ScenarioError, match="at rest"):
        kalman_scenario(replace(sc, vehicle=replace(sc.vehicle, speed=5.0)),
                        Aiding((Measurement("zero_velocity", 0.01, 10.0),)))
    with pytest.raises(ScenarioError, match="kind"):
        Measurement("gnss", 1.0, 10.0)
    with pytest.raises(ScenarioError, match="interval"):
        Measurement("position", 1.0, 0.0)
    with pytest.raises(ScenarioError, match="ignores"):
        FilterModel(ignores=("asymmetry",))
    # a filter that models Gauss-Markov states the truth does not have
    gm = FilterModel(imus=(noisy(files["imu1"]),))
    with pytest.raises(KalmanError, match="lacks"):
        kalman_scenario(sc, Aiding((Measurement("position", 10.0, H1),), gm))
    # other correlation times: not the same dynamics
    tr = noisy(files["imu1"])
    other = replace(tr, gyro=replace(tr.gyro, correlation_time=900.0))
    with pytest.raises(KalmanError, match="correlation times"):
        kalman_scenario(small(files, imu=tr), Aiding((Measurement("position", 10.0, H1),), FilterModel(imus=(other,))))


def _write(tmp_path, body, name="s.toml"):
    m = os.path.abspath(MODELS)
    text = (f'[scenario]\nname = "t"\nimu = "{m}/imu/paper_imu1.toml"\n'
            f'scheme = "{m}/schemes/six_position.toml"\nduration = "4 h"\n' + body)
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def test_aiding_table(tmp_path):
    m = os.path.abspath(MODELS)
    p = _write(tmp_path, f"""
[vertical]
mode = "damped"

[[aiding.position]]
sigma = "10 m"
interval = "1 h"

[[aiding.position]]
sigma = "3 m"
interval = "4 h"
filter_sigma = "1 m"

[aiding.zero_velocity]
sigma = "2 cm/s"
interval = "10 s"
start = "1 min"
end = "2 h"

[aiding.depth]
sigma = "50 cm"
interval = "1 s"

[aiding.filter]
imu = "{m}/imu/paper_imu2.toml"
sigma_scale = 0.5
ignores = ["asym", "gyro_mis"]

[aiding.filter.initial]
attitude = "20 arcsec"
""")
    sc = load_scenario(p)
    a = sc.aiding
    assert [x.kind for x in a.measurements] == ["position", "position", "zero_velocity", "depth"]
    pos2, zv, dp = a.measurements[1], a.measurements[2], a.measurements[3]
    assert pos2.sigma == 3.0 and pos2.filter_sigma == 1.0 and pos2.interval == 4 * H1
    assert zv.sigma == pytest.approx(0.02) and zv.start == 60.0 and zv.end == 7200.0
    assert dp.sigma == pytest.approx(0.5)
    assert a.filter.imus[0].name == modelfiles.load(f"{MODELS}/imu/paper_imu2.toml").name
    assert a.filter.sigma_scale == 0.5 and a.filter.ignores == ("asym", "gyro_mis")
    assert a.filter.initial.attitude[0] == pytest.approx(20 * earth.ARCSEC)
    sched = kalman.update_schedule(a, 7200.0)
    assert sched[0] == (1.0, (3,)) and sched[59] == (60.0, (2, 3))        # depth every 1 s, zero velocity from 1 min
    paper = load_scenario(f"{MODELS}/scenarios/paper_joint_fixes.toml")
    assert paper.aiding.measurements == (Measurement("position", 10.0, 43200.0),)
    assert paper.aiding.filter.is_truth


@pytest.mark.parametrize("body, match", [
    ('[aiding.position]\nsigma = "10 m"\ninterval = "1 h"\nspacing = "2 h"\n', r"aiding\.position: unknown key"),
    ('[aiding.position]\ninterval = "1 h"\n', r"aiding\.position: missing key\(s\) sigma"),
    ('[aiding.position]\nsigma = "10 s"\ninterval = "1 h"\n', r"aiding\.position\.sigma"),
    ('[aiding.zero_velocity]\nsigma = "1 m"\ninterval = "1 h"\n', r"aiding\.zero_velocity\.sigma"),
    ('[aiding.depth]\nsigma = "1 m"\ninterval = "1 s"\n', r"aiding\.depth: depth aiding needs"),
    ('[aiding.position]\nsigma = "10 m"\ninterval = "1 h"\nstart = "0 s"\n',
     r"aiding\.position\.start: .*start must be positive"),
    ('[aiding.gnss]\nsigma = "10 m"\n', r"aiding: unknown key\(s\) gnss"),
    ('[aiding.filter]\nsigma_scale = 0.5\n', r"aiding: no measurement table"),
    ('[aiding.position]\nsigma = "10 m"\ninterval = "1 h"\n[aiding.filter]\nignores = ["asymmetry"]\n',
     r"aiding\.filter\.ignores: .*asymmetry"),
    ('[aiding.position]\nsigma = "10 m"\ninterval = "1 h"\n[aiding.filter]\nimus = ["nope.toml"]\n',
     r"aiding\.filter\.imus: no such file"),
])
def test_aiding_table_errors(tmp_path, body, match):
    p = _write(tmp_path, body)
    with pytest.raises(ModelFileError, match=match) as exc:
        load_scenario(p)
    assert p in str(exc.value)


def test_psi_and_phi_forms_agree(files):
    """The measurements are rows of the output map (the same physical
    position and velocity errors in both forms), so the aided covariances of
    the psi and phi formulations agree (to 1e-9 relative).  No initial
    position error: the phi form maps the initial sigmas state by state,
    which is exact only then (rinscov.linear.errormodel.ErrorModel.initial_sigma)."""
    sc = small(files, initial=InitialErrors(attitude=2e-5, velocity=0.05))
    aid = Aiding((Measurement("position", 10.0, H1), Measurement("zero_velocity", 0.02, 600.0)))
    t = np.arange(0.0, 4 * H1 + 1, 600.0)
    a = kalman_scenario(sc, aid, times=t, unaided=False)
    b = kalman_scenario(sc, aid, times=t, unaided=False, formulation="phi")
    assert relerr(b.var, a.var) < 1e-9
