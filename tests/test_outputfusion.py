"""Output-level fusion of two independent RINS (the paper's refs. 14-17):
averaging and a Kalman filter on INS1 - INS2, checked against exact
identities and a batch Gaussian conditioning."""
import math

import numpy as np
import pytest

from rinscov.io import load
from rinscov.linear import outputfusion as of
from rinscov.linear.errormodel import ErrorModel
from rinscov.linear.propagate import run
from rinscov.scenario import Scenario
from rinscov.schemes import JointSchedule
from rinscov.timeline import Timeline

from conftest import model

LAT = math.radians(45.0)


@pytest.fixture(scope="module")
def six():
    return load(model("schemes", "six_position.toml"))


@pytest.fixture(scope="module")
def joint():
    return load(model("schemes", "joint_six_position.toml"))


@pytest.fixture(scope="module")
def imus():
    return (load(model("imu", "paper_imu1.toml")), load(model("imu", "paper_imu2.toml")))


def test_lagged_scheme_is_the_lagged_timeline(six):
    sh = of.lagged_scheme(six, 60.0)
    t = np.linspace(0.0, 1200.0, 2401)
    np.testing.assert_allclose(Timeline(sh).C_bp(t), Timeline(six, 60.0).C_bp(t), atol=1e-12)
    with pytest.raises(ValueError, match="not at a segment boundary"):
        of.lagged_scheme(six, 45.0)


def test_identical_systems_filter_is_the_average(six, imus):
    """Two copies of one INS (same scheme, same lag, same error statistics):
    sum and difference of their errors are independent and the difference
    measurement sees only the difference, so the fused position error is the
    average's, whose variance is half a single INS's."""
    sched = JointSchedule("twins", (six, six), (0.0, 0.0))
    r = of.output_fusion(sched, (imus[0], imus[0]), LAT, times=(7200.0, 21600.0), joint_policies=())
    single_d, single_s = r.single[0]
    np.testing.assert_allclose(r.single[1][1], single_s, rtol=1e-12)
    np.testing.assert_allclose(r.average[1], single_s / math.sqrt(2.0), rtol=1e-9)
    np.testing.assert_allclose(r.average[0], single_d, rtol=1e-12)      # identical stated errors
    np.testing.assert_allclose(r.kalman[0], single_d, rtol=1e-9)        # z = 0: nothing to correct
    np.testing.assert_allclose(r.kalman[1], r.average[1], rtol=1e-3)
    assert np.all(r.kalman[1] >= r.average[1] * (1 - 1e-9))
    assert r.ratios["sum.gyro_bias_z"] == pytest.approx(1.0, abs=1e-6)   # common mode: not observed


def test_filter_is_no_worse_than_the_average(joint, imus):
    """The average is the linear estimate e_1 - z/2 of the same data, so the
    filter's variance cannot exceed it by more than the measurement noise R/4
    per position row (1 m^2 / 4 on each of two rows)."""
    r = of.output_fusion(joint, imus, LAT, times=(3600.0, 43200.0), joint_policies=())
    assert np.all(r.kalman[1] ** 2 <= r.average[1] ** 2 + 0.5 + 1e-6 * r.average[1] ** 2)


def test_filter_against_batch_conditioning(joint, imus):
    """Noise-free IMUs, three position-difference measurements every 600 s:
    the filter's posterior variance of INS 1's position equals the Gaussian
    conditioning of the batch of measurements on the initial constants, with
    the transitions taken from rinscov.linear.propagate."""
    quiet = tuple(i.without_noise() for i in imus)
    times = (1800.0,)
    r = of.output_fusion(joint, quiet, LAT, times=times, interval=600.0, joint_policies=())
    Phis, H, P0s = [], [], []
    for s, lag, imu in zip(joint.schemes, joint.lags, quiet):
        sc = Scenario("one", (imu,), scheme=of.lagged_scheme(s, lag), latitude=LAT, duration=1800.0)
        m = ErrorModel(sc)
        X, _, _ = run(m, np.array([600.0, 1200.0, 1800.0]), np.eye(m.n), [], groups=[])
        Phis.append(X)
        H.append(m.output_map(0.0)[[0, 1]])
        P0s.append(np.diag(m.initial_sigma() ** 2))
    n1 = P0s[0].shape[0]
    P0 = np.zeros((2 * n1, 2 * n1))
    P0[:n1, :n1], P0[n1:, n1:] = P0s
    Mrows = [np.hstack([H[0] @ Phis[0][j], -H[1] @ Phis[1][j]]) for j in range(3)]
    M = np.vstack(Mrows)
    S = M @ P0 @ M.T + np.eye(6) * 1.0
    A = np.hstack([H[0] @ Phis[0][2], np.zeros((2, n1))])
    post = A @ P0 @ A.T - (A @ P0 @ M.T) @ np.linalg.solve(S, M @ P0 @ A.T)
    assert r.kalman[1][0] == pytest.approx(math.sqrt(np.trace(post)), rel=1e-6)
    prior = A @ P0 @ A.T
    assert r.single[0][1][0] == pytest.approx(math.sqrt(np.trace(prior)), rel=1e-9)


def test_bad_requests(joint, imus):
    with pytest.raises(ValueError, match="divide the cycle"):
        of.output_fusion(joint, imus, LAT, times=(3500.0,), interval=35.0, joint_policies=())
    with pytest.raises(ValueError, match="multiples of the interval"):
        of.output_fusion(joint, imus, LAT, times=(3630.0,), joint_policies=())
    with pytest.raises(ValueError, match="measure must be"):
        of.output_fusion(joint, imus, LAT, measure="heading", joint_policies=())


def test_kalman_budget_adds_up(joint, imus):
    """Noise-free IMUs: the filter's fused-position variance is the sum of
    the constants' and the measurement noise's contributions, built
    backwards through the gains (eps+ = (I - KH) Phi eps - K v)."""
    quiet = tuple(i.without_noise() for i in imus)
    r = of.output_fusion(joint, quiet, LAT, times=(7200.0,), joint_policies=(), sigma={0: 1e-3, 1: 1e-3})
    parts = sum(v for k, v in r.kalman_budget.items() if k != "noise")
    assert parts == pytest.approx(r.kalman[1][-1] ** 2, rel=1e-7)
    assert r.kalman_budget["noise"] < 1e-6 * r.kalman[1][-1] ** 2
    assert {k.split(".")[0] for k in r.kalman_budget} == {"imu1", "imu2", "measurement", "noise"}


def test_budget_comparison_columns_add_up(joint, imus):
    """Every column's source-type variances add up to its total (linearity,
    independent sources); the average's are the singles' over four."""
    b = of.budget_comparison(joint, imus, LAT, at=21600.0, joint_policies=("paper",))
    assert b.columns == ("INS 1 alone", "INS 2 alone", "output average", "output Kalman", "joint paper")
    np.testing.assert_allclose(b.var.sum(axis=0), b.total, rtol=1e-6)
    np.testing.assert_allclose(b.var[:, 2], 0.25 * (b.var[:, 0] + b.var[:, 1]), rtol=1e-12)
    # the k33- coupling of the moving IMU (paper eq. 18) is gone from the joint column (eq. 15, w_bp = 0)
    i = b.types.index("gyro_asym")
    assert b.var[i, 4] < 1e-4 * b.var[i, 0]
