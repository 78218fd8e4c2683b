"""Dwell and fusion design by convex optimisation: closed forms, certificates
(constraints recomputed independently of the solver), infeasible requests."""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.integrate import cumulative_trapezoid, trapezoid

from rinscov import design
from rinscov.fusion import Selector
from rinscov.io import load
from rinscov.schemes import JointSchedule, Rotate, Scheme, SchemeError, Stop
from rinscov.timeline import Timeline

from conftest import model

OMEGA = math.radians(3.0)          # 3 deg/s
TS2 = 60.0 + 2.0 / OMEGA           # Yuan's dwell, paper sec. 2.2: Ts2 = Ts1 + 2/omega = 98.197 s


@pytest.fixture(scope="module")
def four():
    return load(model("schemes", "four_position.toml"))


@pytest.fixture(scope="module")
def joint():
    return load(model("schemes", "joint_six_position.toml"))


@pytest.fixture(scope="module")
def imus():
    return (load(model("imu", "paper_imu1.toml")), load(model("imu", "paper_imu2.toml")))


def symbolic(scheme, symbol="Ts2"):
    segs = tuple(replace(s, duration=math.nan) if isinstance(s, Stop) and s.symbol == symbol else s
                 for s in scheme.segments)
    return replace(scheme, segments=segs)


# ------------------------------------------------------------------ dwells
@pytest.mark.parametrize("objective", design.DWELL_OBJECTIVES)
def test_four_position_ts2(four, objective):
    """Ts1 = 60 s fixed, Ts2 free: the horizontal gyro-bias integral vanishes
    only for Ts2 = Ts1 + 2/omega (sum of the four stops and four rotations of
    Fig. 1: x component Ts2 - Ts1 - 2/omega)."""
    res = design.design_dwells(symbolic(four), objective=objective)
    assert res.dwells["Ts2"] == pytest.approx(TS2, abs=1e-9)
    assert res.dwells["Ts2"] == pytest.approx(98.197, abs=5e-4)
    assert res.period == pytest.approx(2 * 60 + 2 * TS2 + 3 * math.pi / OMEGA, abs=1e-9)  # 180 s moving


def test_misalignment_claim_gives_the_same_dwell(four):
    """At rest the z input of a z-rotating IMU is Omega sin L + theta_dot, so
    the mis_xz integral is Omega sin L times the x-bias integral plus the
    coupling part, which the Fig. 1 moves cancel by themselves (their
    int (cos, sin) dtheta sum to zero): nulling it gives Ts2 again."""
    res = design.design_dwells(symbolic(four), null=["gyro_mis_xz@horizontal", "gyro_mis_yz@horizontal"])
    assert res.dwells["Ts2"] == pytest.approx(TS2, abs=1e-8)


def test_all_free_four_position_takes_the_shortest_given_dwell(four):
    """All stops free, bounded below by the file's 60 s: the cycle is
    shortest with Ts1 at its bound and Ts2 = Ts1 + 2/omega."""
    res = design.design_dwells(four, free="all", objective="cycle")
    assert res.dwells["Ts1"] == pytest.approx(60.0, abs=1e-9)
    assert res.dwells["Ts2"] == pytest.approx(TS2, abs=1e-9)


def test_dwell_certificate_by_quadrature(four):
    """Residual and ripple recomputed on a dense grid from C_bp(t) alone."""
    res = design.design_dwells(four, free="all", objective="ripple", min_dwell=20.0)
    assert all(v >= 20.0 - 1e-12 for v in res.dwells.values())
    tl = Timeline(res.scheme)
    t = np.linspace(0.0, tl.period, 400001)
    C = tl.C_bp(t)
    peak = 0.0
    for i in (0, 1):
        run = cumulative_trapezoid(C[:, :2, i], t, axis=0, initial=0.0)
        assert np.max(np.abs(run[-1])) < 1e-6           # the bias integral is nulled
        peak = max(peak, float(np.max(np.ptp(run, axis=0))))
    assert res.ripple == pytest.approx(peak, rel=1e-4)
    assert max(res.residuals.values()) < 1e-9 * tl.period


def test_infeasible_dwell_requests_name_the_claim(four):
    with pytest.raises(SchemeError, match=r"cannot be nulled: gyro_bias_x@horizontal .*98\.19"):
        design.design_dwells(symbolic(four), min_dwell=120.0)
    with pytest.raises(SchemeError, match=r"cannot be nulled: gyro_bias_z"):
        design.design_dwells(symbolic(four), null=["gyro_bias_x@horizontal", "gyro_bias_z"])
    # z scale factor at rest: Earth rate sin L and the mount rate only add up
    with pytest.raises(SchemeError, match=r"cannot be nulled: gyro_scale_z"):
        design.design_dwells(symbolic(four), null=["gyro_scale_z"])
    with pytest.raises(SchemeError, match="unknown error term"):
        design.design_dwells(symbolic(four), null=["gyro_drift_x"])
    with pytest.raises(SchemeError, match="no dwells left"):
        design.design_dwells(four)


# ------------------------------------------------------------------ fusion
def _independent_residual(schedule, policy):
    """Per IMU: largest |horizontal int w_k C_bp_k e_i dt| over one cycle,
    from the selector's pieces and closed-form Timeline integrals."""
    sel = Selector(schedule, policy)
    out = []
    for k, tl in enumerate(sel.timelines):
        tot = np.zeros((3, 3))
        for a, b, w in sel.pieces:
            if w[k] > 0:
                tot += w[k] * tl.integral_C_bp(a, b)
        out.append(float(np.max(np.abs(tot[:2, :2]))))
    return max(out)


@pytest.mark.parametrize("objective", design.FUSION_OBJECTIVES)
def test_fusion_certificate(joint, imus, objective):
    """Constraints hold to tolerance (recomputed without the solver), the
    weights are a valid policy that is zero on rotating IMUs (fine grid), and
    the criterion is no worse than the paper's or the hold policy's."""
    res = design.design_fusion(joint, objective, imus=imus)
    T = joint.period
    assert _independent_residual(joint, res.policy) < 1e-9 * T
    sel = Selector(joint, res.policy)
    t = np.arange(0.0, T, 0.05) + 0.025
    W = sel.weights(t)
    stopped = np.stack([tl.is_stopped(t) for tl in sel.timelines], axis=1)
    assert np.all(W >= 0) and np.allclose(W.sum(axis=1), 1.0, atol=1e-12)
    assert np.all(W[~stopped] == 0.0)
    for other in ("paper", "hold"):
        assert res.value <= res.comparison[other][objective] * (1 + 1e-7)
    assert _independent_residual(joint, "paper") < 1e-9 * T   # the paper's split is feasible (eqs. 21-22)


def test_unit_noise_optimum_is_the_half_split(joint):
    """With equal unit ARW the variance per cycle is sum len (w1^2 + w2^2):
    600 s for any selection; the four 30 s intervals where both IMUs are
    stopped give at best 30 (1/4 + 1/4) = 15 s each, and the half split keeps
    every IMU's A/C and B/D balance: optimum 600 - 4 * 15 = 540 s."""
    res = design.design_fusion(joint, "noise")
    assert res.value == pytest.approx(540.0, rel=1e-9)
    assert res.comparison["paper"]["noise"] == pytest.approx(600.0, rel=1e-12)
    both = res.weights.min(axis=1) > 0
    np.testing.assert_allclose(res.weights[both], 0.5, atol=1e-7)
    np.testing.assert_allclose(np.diff(res.edges)[both], 30.0)
    assert both.sum() == 4


def test_fusion_ripple_criteria_against_dense_quadrature(joint, imus):
    """Peak and RMS of the running fused-bias integral about its cycle mean,
    recomputed on a dense grid from Selector weights and C_bp(t)."""
    res = design.design_fusion(joint, "ripple_rms", imus=imus)
    sel = Selector(joint, res.policy)
    T = joint.period
    t = np.linspace(0.0, T, 120001)
    W = sel.weights(t)
    peak, ms = 0.0, 0.0
    for k, tl in enumerate(sel.timelines):
        C = tl.C_bp(t)
        for i in (0, 1):
            b = abs(imus[k].gyro.bias[i])
            run = cumulative_trapezoid(W[:, k, None] * C[:, :2, i], t, axis=0, initial=0.0) * b
            dev = run - trapezoid(run, t, axis=0) / T
            peak = max(peak, float(np.max(np.linalg.norm(dev, axis=1))))
            ms += float(trapezoid(np.sum(dev**2, axis=1), t)) / T
    assert res.criteria["ripple"] == pytest.approx(peak, rel=1e-3)
    assert res.criteria["ripple_rms"] == pytest.approx(math.sqrt(ms), rel=1e-3)


def test_vertical_optimum_uses_the_lower_z_bias(joint, imus):
    """IMU 2's z gyro bias (0.0005 deg/h) is below IMU 1's (0.0006 deg/h): the
    azimuth drift per cycle is least when IMU 2 is used as long as the
    horizontal balance allows; the hold policy (IMU 2 for 360 s of 600 s)
    reaches that bound, the paper's even split (300 s each) does not."""
    res = design.design_fusion(joint, "vertical", imus=imus)
    e1, e2 = imus[0].gyro.bias[2], imus[1].gyro.bias[2]
    assert res.value == pytest.approx(240.0 * e1 + 360.0 * e2, rel=1e-7)
    assert res.comparison["paper"]["vertical"] == pytest.approx(300.0 * (e1 + e2), rel=1e-12)


def _ab_scheme():
    """Visits only A and B: no non-negative weights null its bias integral."""
    return Scheme("ab", (Rotate("z", math.pi / 2, OMEGA, label="A-B"), Stop(60.0, "B"),
                         Rotate("z", -math.pi / 2, OMEGA, label="B-A"), Stop(60.0, "A")))


def test_infeasible_fusion_requests():
    s = _ab_scheme()
    with pytest.raises(SchemeError, match=r"horizontal bias integral of IMU\(s\) 1, 2"):
        design.design_fusion(JointSchedule("ab-ab", (s, s), (0.0, 60.0)))
    six = load(model("schemes", "six_position.toml"))
    with pytest.raises(SchemeError, match=r"no IMU is stopped during \[0, 30\)"):
        design.design_fusion(JointSchedule("in-step", (six, six), (0.0, 0.0)))
    with pytest.raises(SchemeError, match="needs the IMUs' biases"):
        design.design_fusion(load(model("schemes", "joint_six_position.toml")), "vertical")


def test_position_design_certificate(joint, imus):
    """The 72 h position criterion: the affine / quadratic model identified
    from propagations predicts the propagated error of the design, which is
    no worse than the paper's or the hold policy's (both admissible)."""
    res = design.design_fusion_position(joint, imus, "sigma")
    assert res.predicted == pytest.approx(res.value, rel=1e-6)
    for other in ("paper", "hold"):
        assert res.value <= res.errors[other][1] * (1 + 1e-9)
    assert _independent_residual(joint, res.policy) < 1e-9 * joint.period
