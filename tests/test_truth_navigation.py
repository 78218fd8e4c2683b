"""The strapdown navigator of the truth simulator.

Expected values: zero error without sensor errors (the numerical floor);
the Schuler response to an accelerometer bias,
``dE = b / w_s^2 (1 - cos w_s t)``, ``w_s^2 = g / (R_N + h)`` (Titterton &
Weston 2004, sec. 12.3); the unstable vertical channel,
``dh = b / k^2 (cosh k t - 1)``, ``k^2 = -dg/dh``; the meridian arc for the
rhumb-line truth; first-order superposition of the two IMUs of a joint run
and linear interpolation between fusion weights.
"""
import math

import numpy as np
import pytest
from scipy import integrate, optimize

from rinscov import earth
from rinscov.earth import DEG, DEG_PER_H
from rinscov.fusion import Selector, WeightedPolicy
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.schemes import JointSchedule, Rotate, Scheme, Stop
from rinscov.truth import Motion, TruthConfig, TruthConfigError, simulate
from rinscov.truth import _kernels as K

LAT = 30.0 * DEG
ZERO = ImuErrors("zero")


def six():
    r = math.radians(3.0)
    segs = []
    for ang, lab in ((90, "B"), (-180, "D"), (-180, "B"), (90, "C"), (90, "D"), (90, "A")):
        segs += [Rotate("z", math.radians(ang), r, label="to " + lab), Stop(60.0, label=lab)]
    return Scheme("six", tuple(segs))


def joint():
    from rinscov.schemes import FusionTable
    rows = ((1, 0, 60), (0, 60, 90), (1, 90, 150), (0, 150, 210), (1, 210, 270), (0, 270, 330), (1, 330, 360),
            (0, 360, 420), (1, 420, 480), (0, 480, 510), (1, 510, 540), (0, 540, 600))
    return JointSchedule("joint", (six(), six()), (0.0, 60.0),
                         tables=(FusionTable("paper", tuple((k, float(a), float(b)) for k, a, b in rows)),))


def paper_imu(k=1):
    g = SensorErrors(bias=np.array([0.001, 0.001, 0.0006]) * k * DEG_PER_H, scale=2e-6, asym=5e-7,
                     misalignment=3 * earth.ARCSEC)
    a = SensorErrors(bias=10e-6 * earth.G0 * k, scale=20e-6, asym=5e-7, misalignment=2 * earth.ARCSEC)
    return ImuErrors(f"imu{k}", gyro=g, accel=a)


@pytest.mark.parametrize("case", ["strapdown", "six", "joint", "sailing", "oscillating"])
def test_zero_error_floor(case):
    """No sensor errors: the navigation error is the numerical floor."""
    kw = dict(latitude=LAT, duration=7200.0, sample_rate=100.0, output_interval=60.0)
    if case == "strapdown":
        cfg = TruthConfig(imus=(ZERO,), **kw)
    elif case == "six":
        cfg = TruthConfig(imus=(ZERO,), scheme=six(), motion=Motion.rest(0.3, 0.01, -0.02), **kw)
    elif case == "joint":
        cfg = TruthConfig(imus=(ZERO, ZERO), scheme=joint(), **kw)
    elif case == "sailing":
        cfg = TruthConfig(imus=(ZERO,), scheme=six(), motion=Motion.sailing(0.6, 10.0), **kw)
    else:
        mo = Motion.sailing(0.6, 10.0, roll_amplitude=0.1, pitch_amplitude=0.05, yaw_amplitude=0.02,
                            roll_period=8.0, pitch_period=6.0, yaw_period=12.0)
        cfg = TruthConfig(imus=(ZERO,), scheme=six(), motion=mo, algorithm="three-sample",
                          **dict(kw, duration=1800.0))
    r = simulate(cfg)
    assert np.max(np.abs(r.position_error)) < 1e-3
    assert np.max(np.abs(r.attitude_error)) < 1e-9
    assert np.max(np.abs(r.velocity_error)) < 1e-6


def test_three_sample_beats_two_sample_under_oscillation():
    mo = Motion(roll_amplitude=0.1, pitch_amplitude=0.05, roll_period=8.0, pitch_period=6.0)
    cfg = TruthConfig(imus=(ZERO,), latitude=LAT, duration=900.0, sample_rate=100.0, output_interval=30.0, motion=mo)
    two = np.max(np.abs(simulate(cfg).position_error))
    three = np.max(np.abs(simulate(cfg.replace(algorithm="three-sample")).position_error))
    assert three < two / 10


def test_schuler_response_to_an_accelerometer_bias():
    b = 1e-4
    imu = ImuErrors("ab", accel=SensorErrors(bias=[b, 0.0, 0.0]))
    cfg = TruthConfig(imus=(imu,), latitude=LAT, duration=1500.0, sample_rate=10.0, output_interval=10.0)
    r = simulate(cfg)
    _, RN = earth.radii(LAT, 0.0)
    ws = math.sqrt(earth.gravity(LAT) / RN)
    ref = b / ws**2 * (1 - np.cos(ws * r.time))
    assert np.max(np.abs(r.position_error[:, 0] - ref)) < 0.02 * np.max(ref)
    assert np.all(r.position_error[:, 2] == 0.0) and np.all(r.velocity_error[:, 2] == 0.0)


def test_free_vertical_channel_diverges_as_cosh():
    b = 1e-4
    imu = ImuErrors("az", accel=SensorErrors(bias=[0.0, 0.0, b]))
    cfg = TruthConfig(imus=(imu,), latitude=LAT, duration=1200.0, sample_rate=10.0, output_interval=10.0,
                      vertical="free")
    r = simulate(cfg)
    k2 = -(earth.gravity(LAT, 1.0) - earth.gravity(LAT, -1.0)) / 2.0
    ref = b / k2 * (np.cosh(math.sqrt(k2) * r.time) - 1)
    assert np.max(np.abs(r.position_error[:, 2] - ref)) < 0.01 * np.max(ref)


@pytest.mark.parametrize("tau,zeta", [(100.0, 1.0 / math.sqrt(2.0)), (60.0, 0.3)])
def test_damped_vertical_channel_is_the_designed_second_order_loop(tau, zeta):
    """A constant vertical accelerometer bias b drives the damped channel
    (perfect height reference, k1 = 2 zeta w0, k2 = w0**2 + 2 g / R): with
    the gravity gradient cancelled, dh'' + 2 zeta w0 dh' + w0**2 dh = b, whose
    step response is dh = b / w0**2 [1 - exp(-zeta w0 t) (cos wd t +
    zeta / sqrt(1 - zeta**2) sin wd t)], wd = w0 sqrt(1 - zeta**2) (the
    textbook second-order step response), and dv_U = dh' + k1 dh."""
    b = 1e-4
    imu = ImuErrors("az", accel=SensorErrors(bias=[0.0, 0.0, b]))
    cfg = TruthConfig(imus=(imu,), latitude=LAT, duration=1500.0, sample_rate=10.0, output_interval=10.0,
                      vertical="damped", vertical_time_constant=tau, vertical_damping=zeta)
    r = simulate(cfg)
    w0 = 1.0 / tau
    wd = w0 * math.sqrt(1.0 - zeta**2)
    t = r.time
    e = np.exp(-zeta * w0 * t)
    h = b / w0**2 * (1.0 - e * (np.cos(wd * t) + zeta / math.sqrt(1.0 - zeta**2) * np.sin(wd * t)))
    hdot = b / w0**2 * e * (w0**2 / wd) * np.sin(wd * t)
    v = hdot + 2.0 * zeta * w0 * h
    assert np.max(np.abs(r.position_error[:, 2] - h)) < 0.01 * np.max(np.abs(h))
    assert np.max(np.abs(r.velocity_error[:, 2] - v)) < 0.01 * np.max(np.abs(v))
    # and it settles: b / w0**2 in height, 2 zeta b / w0 in vertical velocity
    assert r.position_error[-1, 2] == pytest.approx(b / w0**2, rel=0.01)


def test_initial_errors_are_reported_at_t0():
    cfg = TruthConfig(imus=(ZERO,), scheme=six(), latitude=LAT, duration=10.0, sample_rate=10.0, output_interval=1.0,
                      initial_attitude_error=(1e-5, -2e-5, 3e-4), initial_velocity_error=(0.1, -0.2, 0.0),
                      initial_position_error=(10.0, -20.0, 0.0))
    r = simulate(cfg)
    assert np.allclose(r.attitude_error[0], (1e-5, -2e-5, 3e-4), rtol=1e-9, atol=1e-15)
    assert np.allclose(r.velocity_error[0], (0.1, -0.2, 0.0), atol=1e-12)
    assert np.allclose(r.position_error[0], (10.0, -20.0, 0.0), atol=1e-6)


def test_rhumb_line_truth_follows_the_meridian_arc():
    """A day northward at 20 m/s: the RK4 + compensated truth latitude against
    the meridian arc length int R_M dL = v t (scipy quadrature and root)."""
    v, T, fs = 20.0, 86400.0, 10.0
    truth = np.array([LAT, 0.0, 0.0, 0.0])
    for _ in range(int(T * fs)):
        K.truth_step(truth, 0.0, 0.0, v, 1.0 / fs)

    def arc(L):
        return integrate.quad(lambda x: earth.radii(x, 0.0)[0], LAT, L, epsabs=1e-6, epsrel=1e-14)[0]
    L_ref = optimize.brentq(lambda L: arc(L) - v * T, LAT, LAT + 0.5, xtol=1e-15)
    assert abs((truth[0] - truth[1]) - L_ref) * earth.radii(L_ref)[0] < 1e-3       # metres


def test_joint_run_superposes_the_two_imus():
    """Errors of IMU 1 alone plus IMU 2 alone equal both together to first
    order; only the stopped IMU's data are used, so each IMU's errors act
    only through its own time slots."""
    kw = dict(scheme=joint(), latitude=LAT, duration=3600.0, sample_rate=10.0, output_interval=60.0, noise=False)
    both = simulate(TruthConfig(imus=(paper_imu(1), paper_imu(2)), **kw)).states
    one = simulate(TruthConfig(imus=(paper_imu(1), ZERO), **kw)).states
    two = simulate(TruthConfig(imus=(ZERO, paper_imu(2)), **kw)).states
    scale = np.max(np.abs(both), axis=0)
    assert np.all(scale[[0, 1, 3, 4, 6, 7, 8]] > 0)
    assert np.max(np.abs(both - one - two)[:, [0, 1]]) < 1e-4 * np.max(scale[:2])
    assert not np.allclose(one, two)


def test_explicit_tables_weights_and_blends():
    sch = joint()
    sel = Selector(sch, "paper")
    wp = WeightedPolicy("same", tuple((a, b, w) for a, b, w in sel.pieces))
    kw = dict(latitude=LAT, duration=1200.0, sample_rate=10.0, output_interval=60.0, noise=False)
    imus = (paper_imu(1), paper_imu(2))
    paper = simulate(TruthConfig(imus=imus, scheme=sch, policy="paper", **kw)).states
    same = simulate(TruthConfig(imus=imus, scheme=sch, policy=wp, **kw)).states
    assert np.array_equal(paper, same)
    # in [30, 60) s of each cycle both IMUs are stopped: blend them there
    def policy(w):
        pieces = [(0.0, 30.0, np.array([0.0, 1.0])), (30.0, 60.0, np.array([1.0 - w, w]))]
        pieces += [(a, b, x) for a, b, x in sel.pieces if a >= 60.0]
        return WeightedPolicy(f"blend{w}", tuple(pieces))
    runs = {w: simulate(TruthConfig(imus=imus, scheme=sch, policy=policy(w), **kw)).states for w in (0.0, 0.5, 1.0)}
    mid = 0.5 * (runs[0.0] + runs[1.0])
    assert not np.allclose(runs[0.0], runs[1.0])
    assert np.max(np.abs(runs[0.5] - mid)[:, :2]) < 1e-4 * np.max(np.abs(runs[0.5][:, :2]))


def test_unaligned_switches_are_refused():
    with pytest.raises(TruthConfigError, match="falls inside a sample interval"):
        simulate(TruthConfig(imus=(ZERO, ZERO), scheme=joint(), latitude=LAT, duration=1400.0, sample_rate=1 / 7,
                             output_interval=1400.0))


def test_history_remap_at_a_rate_jump_is_exact_for_a_still_body():
    """Mount at rest before t = 0, turning at w about u after: the stored
    increments of the two previous samples, remapped, equal the integrals the
    new regime would have produced (direct quadrature of R(u, -w tau))."""
    from rinscov.frames import rotation
    h, w = 0.5, math.radians(6.0)
    u = np.array([0.3, -0.2, 0.9])
    u /= np.linalg.norm(u)
    om = np.array([2e-5, -5e-5, 3e-5])           # body rate in p (still mount)
    f = np.array([0.3, -0.1, 9.8])
    nav = np.zeros(K.NAV_SIZE)
    nav[12:15], nav[15:18] = om * h, f * h        # previous sample [-h, 0]
    nav[24:27], nav[27:30] = om * h, f * h        # the one before [-2h, -h]
    K.remap_history(nav, *(u * w), 0.0, 0.0, 0.0, h)
    for o, lo, hi in ((12, -h, 0.0), (24, -2 * h, -h)):
        tau = np.linspace(lo, hi, 4001)
        R = rotation(u, -w * tau)
        ref_v = integrate.trapezoid(R @ f, tau, axis=0)
        ref_t = integrate.trapezoid(R @ om, tau, axis=0) + u * w * h
        assert np.max(np.abs(nav[o + 3:o + 6] - ref_v)) < 1e-9
        assert np.max(np.abs(nav[o:o + 3] - ref_t)) < 1e-12
