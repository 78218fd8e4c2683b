"""Exact ideal IMU data of the truth simulator against independent references.

References: the closed-form ``Timeline.integral_C_bp`` (Rodrigues split and
Fresnel integrals, rinscov.timeline) for a static vehicle; a finer
Gauss-Legendre rule (more nodes and subdivisions) for a moving one; a
dense-grid quadrature of ``|omega_ip_p|`` for the asymmetric-scale integral.
Requirement: below 1e-12 rad and 1e-10 m/s per sample.
"""
import math

import numpy as np
import pytest
from scipy.integrate import trapezoid

from rinscov import earth
from rinscov.earth import DEG
from rinscov.frames import dcm_from_euler_enu
from rinscov.imu import ImuErrors
from rinscov.schemes import Rotate, Scheme, Stop
from rinscov.timeline import Timeline
from rinscov.truth import Motion, TruthConfig
from rinscov.truth import _kernels as K
from rinscov.truth.imugen import rate_jump_at, sensor_data

LAT = 30.0 * DEG
NONE = (ImuErrors("ideal"),)


def _six():
    r = math.radians(3.0)
    segs = []
    for ang in (90, -180, -180, 90, 90, 90):
        segs += [Rotate("z", math.radians(ang), r), Stop(60.0)]
    return Scheme("six", tuple(segs))


@pytest.mark.parametrize("scheme", ["six", "four-unaligned", "accelerating"])
def test_static_increments_match_closed_form(scheme):
    mo = Motion.rest(heading=0.4, pitch=0.01, roll=-0.02)
    if scheme == "six":
        sch = _six()
    elif scheme == "four-unaligned":
        # a dwell of 98.19718634 s puts segment boundaries inside sample intervals
        r = math.radians(3.0)
        sch = Scheme("four", (Rotate("z", math.pi, r), Stop(60.0), Rotate("z", math.pi / 2, r),
                              Stop(98.19718634205493), Rotate("z", -math.pi, r), Stop(60.0),
                              Rotate("z", -math.pi / 2, r), Stop(98.19718634205493)))
    else:
        # finite angular acceleration: quadratic angle pieces (Fresnel closed form in the reference)
        sch = Scheme("acc", (Rotate("z", math.pi / 2, math.radians(6.0), accel=math.radians(2.0)), Stop(10.0),
                             Rotate("x", -math.pi / 2, math.radians(6.0), accel=math.radians(3.0)), Stop(7.3),
                             Rotate("x", math.pi / 2, math.radians(6.0), accel=math.radians(3.0)),
                             Rotate("z", -math.pi / 2, math.radians(6.0), accel=math.radians(2.0)), Stop(5.0)))
    tl = Timeline(sch)
    T = round(tl.period * 1.3, 0)     # more than a cycle
    cfg = TruthConfig(imus=NONE, scheme=sch, latitude=LAT, duration=T, sample_rate=10.0, output_interval=T, motion=mo)
    d = sensor_data(cfg)
    t = d["time"]
    rng = np.random.default_rng(1)
    idx = np.unique(np.concatenate([rng.integers(0, len(t) - 1, 150),
                                    np.searchsorted(t, tl.boundaries(0.0, t[-1])) - 1]))
    idx = idx[(idx >= 0) & (idx < len(t) - 1)]
    C_nb = dcm_from_euler_enu(mo.heading, mo.pitch, mo.roll)
    w_b = C_nb.T @ earth.omega_ie_n(LAT)
    f_b = C_nb.T @ np.array([0.0, 0.0, earth.gravity(LAT, 0.0)])
    ew, ef = [], []
    for i in idx:
        ta, tb = t[i], t[i + 1]
        I = tl.integral_C_bp(ta, tb)
        # int omega_bp_p dt = u_p times the angle turned, chunk by chunk
        mount = np.zeros(3)
        for _n, k, sa, sb in tl.chunks(ta, tb):
            a = tl._angle_rate(np.array([k]), np.array([sa]))[0][0]
            b = tl._angle_rate(np.array([k]), np.array([sb]))[0][0]
            if sb >= tl.durations[k]:
                s = sch.segments[k]
                b = s.angle if isinstance(s, Rotate) else 0.0
            mount += tl.u_p[k] * (b - a)
        ew.append(np.max(np.abs(d["dtheta"][i] - (I.T @ w_b + mount))))
        ef.append(np.max(np.abs(d["dv"][i] - I.T @ f_b)))
    assert max(ew) < 1e-12
    assert max(ef) < 1e-10
    # the encoder matrix at the sample ends is the Timeline's
    ends = t[1:][idx]
    assert np.max(np.abs(d["C_bp"][idx] - tl.C_bp(ends))) < 1e-12


@pytest.mark.parametrize("rate", [100.0, 1.0])
def test_moving_increments_converge(rate):
    """Sailing with attitude oscillation and a rotating mount: 4 nodes per
    piece against 8 nodes on 8 sub-intervals (the integrand is smooth inside
    each piece, so both are far below the requirement)."""
    mo = Motion.sailing(0.7, 12.0, roll_amplitude=0.15, pitch_amplitude=0.05, yaw_amplitude=0.03,
                        roll_period=7.0, pitch_period=5.0, yaw_period=11.0, roll_phase=0.3)
    cfg = TruthConfig(imus=NONE, scheme=_six(), latitude=LAT, duration=120.0, sample_rate=rate,
                      output_interval=120.0, motion=mo)
    a = sensor_data(cfg)
    b = sensor_data(cfg.replace(quadrature_nodes=8, quadrature_subdivisions=8))
    assert np.max(np.abs(a["dtheta"] - b["dtheta"])) < 1e-12
    assert np.max(np.abs(a["dv"] - b["dv"])) < 1e-10
    # and the rule matters: 1 node (midpoint rule) is visibly worse at 1 Hz
    if rate == 1.0:
        c = sensor_data(cfg.replace(quadrature_nodes=1))
        assert np.max(np.abs(c["dtheta"] - b["dtheta"])) > 1e-9


def test_parts_follow_the_fastest_phase():
    from rinscov.truth.imugen import subdivisions, timelines_of
    mo = Motion(roll_amplitude=0.1, roll_period=7.0)
    cfg = TruthConfig(imus=NONE, latitude=LAT, duration=70.0, sample_rate=1.0, output_interval=70.0, motion=mo)
    assert subdivisions(cfg, timelines_of(cfg)) == math.ceil(2 * math.pi / 7.0 / 0.2)
    assert subdivisions(cfg.replace(sample_rate=100.0), timelines_of(cfg)) == 1


def test_abs_rate_integral_across_sign_changes():
    """int |omega_ip_p| per axis (asymmetric scale factor) against a dense
    grid: the horizontal components change sign during every rotation."""
    sch = _six()
    tl = Timeline(sch)
    mo = Motion.rest(heading=0.4)      # puts the zero crossings between grid points
    cfg = TruthConfig(imus=NONE, scheme=sch, latitude=LAT, duration=600.0, sample_rate=10.0, output_interval=600.0,
                      motion=mo)
    d = sensor_data(cfg)
    w_b = dcm_from_euler_enu(0.4, 0.0, 0.0).T @ earth.omega_ie_n(LAT)
    t = d["time"]
    ends = np.einsum("nji,j->ni", tl.C_bp(t), w_b)
    # intervals whose ends have clearly opposite signs (not a component that is ~0 at a stop)
    crossing = (ends[:-1] * ends[1:] < 0) & (np.minimum(np.abs(ends[:-1]), np.abs(ends[1:])) > 1e-9)
    rows = np.flatnonzero(np.any(crossing, axis=1))
    assert len(rows) > 5
    for i in rows[:12]:
        tt = np.linspace(t[i], t[i + 1], 20001)
        w = np.einsum("nji,j->ni", tl.C_bp(tt), w_b) + tl.omega_bp_p(tt)
        ref = trapezoid(np.abs(w), tt, axis=0)
        assert np.max(np.abs(d["abs_dtheta"][i] - ref)) < 1e-14
        # and it differs from |int omega| on the crossing axis
        ax = np.flatnonzero(crossing[i])
        assert np.all(d["abs_dtheta"][i, ax] - np.abs(d["dtheta"][i, ax]) > 1e-12)


def test_abs_integral_of_a_quadratic():
    # y = (s - 0.2)(s - 0.7) on [0, 1] * d, d = 2: roots inside; exact by antiderivative
    d = 2.0
    ya, yb = 0.14, 0.24
    I = d * (1 / 3 - 0.45 + 0.14)
    s = np.linspace(0, 1, 200001)
    ref = d * trapezoid(np.abs((s - 0.2) * (s - 0.7)), s)
    assert abs(K.abs_integral(ya, yb, I, d) - ref) < 1e-9
    assert K.abs_integral(1.0, 2.0, 3.0, 2.0) == 3.0          # no sign change
    assert K.abs_integral(-1.0, 1.0, 0.0, 1.0) == pytest.approx(0.5)


def test_rate_jump_detection():
    tl = Timeline(_six())
    j = rate_jump_at(tl, 30.0)          # the first rotation stops at 30 s
    assert j[2] == pytest.approx(-math.radians(3.0), rel=1e-9) and j[0] == j[1] == 0.0
    assert not np.any(rate_jump_at(tl, 45.0))
    assert not np.any(rate_jump_at(None, 0.0))
    # a finite acceleration is no jump
    acc = Timeline(Scheme("a", (Rotate("z", math.pi / 2, math.radians(6.0), accel=1.0), Stop(10.0)), closed=False))
    assert not np.any(rate_jump_at(acc, 0.0)) and not np.any(rate_jump_at(acc, acc.durations[0]))
