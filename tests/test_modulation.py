"""Modulation integrals: closed form against quadrature, against hand
derivations (paper eqs. 13-18, 21-22) and the cancellation claims of the
scheme files."""
import glob
import math
import os
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rinscov import modulation as md
from rinscov.earth import DEG, DEG_PER_H, OMEGA_IE, gravity
from rinscov.frames import dcm_from_euler_enu, rodrigues_split, rotation
from rinscov.fusion import Selector
from rinscov.io import load
from rinscov.modulation.closed import _closed
from rinscov.modulation.quadrature import _quadrature
from rinscov.schemes import Rotate, Scheme, Stop, from_psins_rows
from rinscov.timeline import Timeline

from conftest import model

SCHEME_FILES = sorted(glob.glob(model("schemes", "*.toml")))
LAT = 37.0 * DEG                    # not a special angle: cos and sin both "generic"


def _schemes():
    out = []
    for path in SCHEME_FILES:
        obj = load(path)
        if isinstance(obj, Scheme):
            out.append(pytest.param(obj, id=os.path.basename(path)[:-5]))
    return out


def _scale(absin, term):
    """Natural size of a term's integral: its triad's largest integrated
    input magnitude (the interval length for a bias)."""
    t = md.term_info(term)
    if t.kind == "bias":
        return absin[("bias", None)] or 1.0
    return max(absin[(t.sensor, j)] for j in range(3)) or 1.0


def _assert_agree(tl, t_a, t_b, lat, C_nb, mode, terms=md.TERMS, rel=1e-12, floor=1e-14):
    """|closed - quad| <= rel |closed| + floor * scale, component-wise max."""
    cf, ab = _closed(tl, t_a, t_b, lat, C_nb, mode, terms)
    q, qab = _quadrature(tl, t_a, t_b, lat, C_nb, mode, terms)
    for term in terms:
        err = np.max(np.abs(cf[term] - q[term]))
        bound = rel * np.max(np.abs(cf[term])) + floor * _scale(ab, term)
        assert err <= bound, (term, mode, cf[term], q[term])
    for key in ab:
        assert abs(ab[key] - qab[key]) <= rel * abs(qab[key]) + floor * max(abs(qab[key]), 1e-300) + 1e-25
    return cf, ab


# ------------------------------------------------------ closed form vs quad
@pytest.mark.parametrize("scheme", _schemes())
@pytest.mark.parametrize("mode", md.MODES)
def test_closed_form_matches_quadrature_for_every_scheme_file(scheme, mode):
    tl = Timeline(scheme)
    _assert_agree(tl, tl.lag, tl.lag + tl.period, LAT, None, mode)


@pytest.mark.parametrize("mode", md.MODES)
def test_closed_form_matches_quadrature_tilted_vehicle(mode):
    """A pitched, rolled and headed vehicle excites every input channel."""
    six = load(model("schemes", "six_position.toml"))
    dual = load(model("schemes", "dual_axis_16.toml"))
    C_nb = dcm_from_euler_enu(0.7, 0.05, -0.03)
    for s in (six, dual):
        tl = Timeline(s)
        _assert_agree(tl, 0.0, tl.period, -LAT, C_nb, mode)


def _accelerating(scheme, accel):
    return replace(scheme, segments=tuple(replace(s, accel=accel) if isinstance(s, Rotate) else s
                                          for s in scheme.segments))


@pytest.mark.parametrize("accel_deg", [1.0, 0.05], ids=["trapezoid", "triangle"])
@pytest.mark.parametrize("mode", md.MODES)
def test_accelerating_rotations_match_quadrature(accel_deg, mode):
    """Finite angular acceleration (Fresnel moments, brentq sign changes):
    1 deg/s^2 gives accelerate-cruise-decelerate, 0.05 deg/s^2 a triangular
    rate profile that never reaches 3 deg/s."""
    six = _accelerating(load(model("schemes", "six_position.toml")), accel_deg * DEG)
    tl = Timeline(six)
    _assert_agree(tl, 0.0, tl.period, LAT, None, mode)


@pytest.mark.parametrize("mode", md.MODES)
def test_accelerating_dual_axis_with_lag_and_partial_cycles(mode):
    """Lag that is not a binary fraction, start inside a segment, 1.5 cycles."""
    dual = _accelerating(load(model("schemes", "dual_axis_16.toml")), 2.0 * DEG)
    tl = Timeline(dual, lag=17.3)
    _assert_agree(tl, 5.0, 5.0 + 1.5 * tl.period, LAT, None, mode)


@pytest.mark.parametrize("frame", ["p", "b"])
def test_open_scheme_over_several_cycles(frame):
    """A cycle that does not close repeats with the cycle factor C_end^n on
    the left (axes in p) or the right (axes in b)."""
    s = Scheme("open", (Rotate("y", 100 * DEG, 5 * DEG, label="r"), Stop(13.0),
                        Rotate("y", -35 * DEG, 2 * DEG, accel=1 * DEG)),
               axes_frame=frame, closed=False)
    tl = Timeline(s, lag=-4.0)
    for mode in md.MODES:
        _assert_agree(tl, 3.0, 3.0 + 2.6 * tl.period, LAT, dcm_from_euler_enu(0.3, 0.1, 0.2), mode)


_axis = st.sampled_from(["x", "y", "z"])


@st.composite
def _single_axis_scheme(draw):
    axis = draw(_axis)
    segs = []
    for _ in range(draw(st.integers(1, 4))):
        ang = draw(st.floats(10.0, 400.0)) * draw(st.sampled_from([-1.0, 1.0]))
        segs.append(Rotate(axis, ang * DEG, draw(st.floats(1.0, 20.0)) * DEG))
        if draw(st.booleans()):
            segs.append(Stop(draw(st.floats(1.0, 100.0))))
    return Scheme("random", tuple(segs), axes_frame=draw(st.sampled_from(["p", "b"])), closed=False)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scheme=_single_axis_scheme(), lat=st.floats(-89.0, 89.0),
       euler=st.tuples(st.floats(-3.0, 3.0), st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)),
       mode=st.sampled_from(md.MODES))
def test_property_random_single_axis_schemes(scheme, lat, euler, mode):
    tl = Timeline(scheme)
    _assert_agree(tl, 0.0, tl.period, lat * DEG, dcm_from_euler_enu(*euler), mode)


def test_rxr_identity(rng):
    """R X R^T = PXP + (QXQ - SXS)/2 + cos(PXQ + QXP) + sin(SXP - PXS)
    + cos2 (QXQ + SXS)/2 + sin2 (SXQ - QXS)/2 for any X (module doc)."""
    for _ in range(5):
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        P, Q, S = rodrigues_split(u)
        X = rng.normal(size=(3, 3))
        th = rng.uniform(-7, 7)
        R = rotation(u, th)
        rhs = (P @ X @ P + 0.5 * (Q @ X @ Q - S @ X @ S) + np.cos(th) * (P @ X @ Q + Q @ X @ P)
               + np.sin(th) * (S @ X @ P - P @ X @ S) + np.cos(2 * th) * 0.5 * (Q @ X @ Q + S @ X @ S)
               + np.sin(2 * th) * 0.5 * (S @ X @ Q - Q @ X @ S))
        np.testing.assert_allclose(R @ X @ R.T, rhs, atol=1e-13)


# --------------------------------------------------------- hand derivations
def test_eq18_six_position_coupling():
    """Paper eq. 18: int C_bp (dK + dA) omega_bp_p dt = [0, 0, 4 pi k33^-]:
    the asymmetry sees |omega| over 720 deg of rotation, the symmetric part
    the net angle (zero), the misalignments k13, k23 the closed-path
    integral of [cos, sin] d(theta) (zero)."""
    six = load(model("schemes", "six_position.toml"))
    I = md.term_integrals(six, mode="coupling")
    np.testing.assert_allclose(I["gyro_asym_z"], [0, 0, 4 * np.pi], atol=1e-13)
    for term in md.TERMS:
        if term != "gyro_asym_z":
            np.testing.assert_allclose(I[term], 0.0, atol=1e-13, err_msg=term)


def test_eq13_continuous_bias_and_net_angle_coupling():
    """Eq. 13: one turn about z cancels horizontal biases and leaves
    eps_z 2 pi / omega; a one-way turn couples k33^+ with the net angle
    2 pi (and k33^- with the same |angle|)."""
    cont = load(model("schemes", "continuous.toml"))
    w = 6 * DEG
    I = md.term_integrals(cont, lat=LAT)
    np.testing.assert_allclose(I["gyro_bias_z"], [0, 0, 2 * np.pi / w], rtol=1e-14)
    np.testing.assert_allclose(I["gyro_bias_x"], 0.0, atol=1e-13)
    Ic = md.term_integrals(cont, mode="coupling")
    np.testing.assert_allclose(Ic["gyro_scale_z"], [0, 0, 2 * np.pi], rtol=1e-14)
    np.testing.assert_allclose(Ic["gyro_asym_z"], [0, 0, 2 * np.pi], rtol=1e-14)


def test_earth_rate_couplings_of_a_turn_about_z():
    """Earth rate a_b = Omega [0, cos L, sin L], C_bp = R(z, theta):
    x_y = Omega cos L cos theta, so int R e_x x_y dt = [pi, 0, 0] Omega cos L / w
    (mis_xy over a turn); x_z = Omega sin L gives scale_z = [0, 0, Omega sin L T];
    over the half-turn 0..pi, int R e_y |x_y| dt = [-1, 0, 0] Omega cos L / w
    (asym_y, one sign change at theta = pi/2); int |x_x| dt = 4 Omega cos L / w."""
    cont = load(model("schemes", "continuous.toml"))
    w, T = 6 * DEG, 60.0
    a = OMEGA_IE * np.cos(LAT)
    I = md.term_integrals(cont, lat=LAT, mode="earth")
    np.testing.assert_allclose(I["gyro_mis_xy"], [np.pi * a / w, 0, 0], rtol=1e-13, atol=1e-18)
    np.testing.assert_allclose(I["gyro_scale_z"], [0, 0, OMEGA_IE * np.sin(LAT) * T], rtol=1e-13, atol=1e-18)
    half = md.term_integrals(cont, 0.0, 30.0, lat=LAT, mode="earth", terms=("gyro_asym_y",))
    np.testing.assert_allclose(half["gyro_asym_y"], [-a / w, 0, 0], rtol=1e-13, atol=1e-18)
    ab = md.input_magnitude_integrals(cont, lat=LAT, mode="earth")
    assert ab[("gyro", 0)] == pytest.approx(4 * a / w, rel=1e-13)
    assert ab[("gyro", 2)] == pytest.approx(OMEGA_IE * np.sin(LAT) * T, rel=1e-13)


def test_gravity_scale_factor_on_a_level_vehicle():
    """f_b = [0, 0, g] and rotations about z: accel_scale_z = [0, 0, g T]."""
    six = load(model("schemes", "six_position.toml"))
    I = md.term_integrals(six, lat=LAT, terms=("accel_scale_z", "accel_scale_x"))
    np.testing.assert_allclose(I["accel_scale_z"], [0, 0, gravity(LAT) * 600.0], rtol=1e-14)
    np.testing.assert_allclose(I["accel_scale_x"], 0.0, atol=1e-12)


def test_modes_decompose_linear_terms():
    """rest = earth + coupling for every term linear in the input."""
    dual = load(model("schemes", "dual_axis_16.toml"))
    C = dcm_from_euler_enu(0.4, 0.02, 0.01)
    r, e, c = (md.term_integrals(dual, lat=LAT, C_nb=C, mode=m) for m in md.MODES)
    for term in md.TERMS:
        if "_scale_" in term or "_mis_" in term:
            np.testing.assert_allclose(r[term], e[term] + c[term], atol=1e-12, err_msg=term)
        if "_bias_" in term:
            np.testing.assert_array_equal(e[term], 0.0)


# ------------------------------------------------------------ joint scheme
def test_eqs_21_22_joint_scheme_per_imu():
    """Paper eqs. 21-22: with the paper's split each IMU is used Ts at A and
    C and 3Ts/2 at B and D, so the bias leaves [0, 0, 5 Ts eps_z]
    (Ts = 60 s) and no horizontal part; the fused data come from stopped
    IMUs, so every rotation coupling vanishes (section 3.3, 2))."""
    sel = Selector(load(model("schemes", "joint_six_position.toml")), "paper")
    for imu in (0, 1):
        I = md.weighted_term_integrals(sel, imu, lat=LAT)
        np.testing.assert_allclose(I["gyro_bias_z"], [0, 0, 300.0], rtol=1e-14)
        np.testing.assert_allclose(I["gyro_bias_x"], 0.0, atol=1e-12)
        np.testing.assert_allclose(I["accel_bias_y"], 0.0, atol=1e-12)
        Ic = md.weighted_term_integrals(sel, imu, mode="coupling")
        for term in md.TERMS:
            np.testing.assert_array_equal(Ic[term], 0.0)
        three = md.weighted_term_integrals(sel, imu, lat=LAT, n_cycles=3)
        for term in md.TERMS:
            np.testing.assert_allclose(three[term], 3 * I[term], rtol=1e-12, atol=1e-9)


def test_weighted_integrals_match_quadrature_over_pieces():
    """Independent sum: quadrature over each piece of the 'hold' policy."""
    sel = Selector(load(model("schemes", "joint_six_position.toml")), "hold")
    terms = ("gyro_bias_x", "gyro_bias_y", "gyro_scale_z", "gyro_mis_zy", "accel_asym_x")
    for imu in (0, 1):
        I = md.weighted_term_integrals(sel, imu, lat=LAT, terms=terms)
        q = {t: np.zeros(3) for t in terms}
        for a, b, w in sel.pieces:
            if w[imu] > 0:
                part = md.quadrature_integrals(sel.timelines[imu], a, b, lat=LAT, terms=terms)
                for t in terms:
                    q[t] += w[imu] * part[t]
        for t in terms:
            np.testing.assert_allclose(I[t], q[t], rtol=1e-12, atol=1e-12)


# ------------------------------------------------------------------ claims
def test_declared_claims_hold_at_check_latitude():
    for param in _schemes():
        scheme = param.values[0]
        results = md.check_claims(scheme)
        assert results, scheme.name
        for r in results:
            assert r.passed, (scheme.name, r)
            assert r.residual < 1e-12


def test_naive_eight_position_rows_leave_a_horizontal_bias():
    """Negative test: the classic 4-position moves followed by their
    direction-reversed mirror run the mount 0, 180, 270, 90, 0, -180, -270,
    -90, 0 deg with equal stops.  The stops cancel; a rotation
    from a to b contributes sign * (F(b) - F(a)) / w with F = [sin, -cos], and
    the forward moves add up to F-differences [-2, 0], so int C_bp e_x dt =
    2 [-2, 0] / w = [-4/w, 0]: residual (4/w) / 840 s = 0.0909 with w = 3 deg/s."""
    rows = [[3, 180, 60, 60], [3, 90, 30, 60], [3, -180, 60, 60], [3, -90, 30, 60],
            [3, -180, 60, 60], [3, -90, 30, 60], [3, 180, 60, 60], [3, 90, 30, 60]]
    s = from_psins_rows(rows)
    w = 3 * DEG
    I = md.term_integrals(s, terms=("gyro_bias_x",))
    np.testing.assert_allclose(I["gyro_bias_x"], [-4 / w, 0, 0], atol=1e-12)
    s = replace(s, cancels=replace(s.cancels, rest=("gyro_bias_x",)))
    (r,) = md.check_claims(s)
    assert not r.passed and r.residual == pytest.approx(4 / w / 840.0, rel=1e-12)


def test_eight_position_file_claims():
    """4 x +90 then 4 x -90 sweeps every quarter arc twice and holds every
    position twice: the horizontal biases cancel in stops and moves."""
    for r in md.check_claims(load(model("schemes", "eight_position.toml"))):
        assert r.passed, r


def test_eq18_asymmetry_claim_fails_for_six_position():
    """Negative test: claiming gyro_asym_z coupling for the 6-position scheme
    is wrong (eq. 18): the integral 4 pi equals int |omega_z| dt = 4 pi, so
    the residual is exactly 1."""
    six = load(model("schemes", "six_position.toml"))
    bad = replace(six, cancels=replace(six.cancels, rest=("gyro_bias_z",), coupling=("gyro_asym_z",)))
    res = {r.term: r for r in md.check_claims(bad)}
    assert not res["gyro_asym_z"].passed
    assert res["gyro_asym_z"].residual == pytest.approx(1.0, rel=1e-13)
    # bias: the whole cycle survives on z (eqs. 16 + 17: 6 Ts + 4 pi / w = T)
    assert not res["gyro_bias_z"].passed
    assert res["gyro_bias_z"].residual == pytest.approx(1.0, rel=1e-13)


def test_dual_axis_claims_and_what_it_does_not_cancel():
    dual = load(model("schemes", "dual_axis_16.toml"))
    claims = md.check_claims(dual)
    assert len(claims) == 24 + 12 and all(r.passed for r in claims)
    # the symmetric scale factors with Earth rate do not cancel
    I, ab = _closed(Timeline(dual), 0.0, dual.period, md.CHECK_LAT, None, "rest", ("gyro_scale_y",))
    assert md.residual(I["gyro_scale_y"], (0, 1, 2), ab, "gyro_scale_y") > 0.5


def test_dual_axis_claims_hold_at_other_latitudes_and_attitudes():
    """The dual-axis file claims only what cancels for any site and constant
    attitude (its rest claims include gyro asymmetry and misalignment, whose
    residuals could depend on latitude)."""
    dual = load(model("schemes", "dual_axis_16.toml"))
    cases = [(-80.0, None), (0.0, None), (90.0, None), (60.0, dcm_from_euler_enu(-2.5, 0.0, 0.0)),
             (-20.0, dcm_from_euler_enu(1.0, 0.2, -0.25))]
    for lat, C_nb in cases:
        for r in md.check_claims(dual, lat=lat * DEG, C_nb=C_nb):
            assert r.residual < 1e-12, (lat, r)


@pytest.mark.parametrize("lat_deg", [0.0, 30.0, 60.0, 89.0])
def test_bias_and_coupling_residuals_do_not_depend_on_latitude(lat_deg):
    for name in ("six_position", "dual_axis_16"):
        s = load(model("schemes", f"{name}.toml"))
        at45 = {(r.mode, r.claim): r.residual for r in md.check_claims(s)}
        for r in md.check_claims(s, lat=lat_deg * DEG):
            if "_bias_" in r.term or r.mode == "coupling":
                assert r.residual == pytest.approx(at45[(r.mode, r.claim)], abs=1e-15)


def test_rest_scale_residual_depends_on_latitude():
    """Rest-mode gyro scale factor on z of a z-rotating scheme: the z gyro
    sees Omega sin L all the time, so its residual grows with latitude."""
    six = load(model("schemes", "six_position.toml"))
    s = replace(six, cancels=replace(six.cancels, rest=("gyro_scale_z",), coupling=()))
    r10, r60 = (md.check_claims(s, lat=x * DEG)[0].residual for x in (10.0, 60.0))
    assert r60 > 4 * r10 > 0


def test_residual_is_zero_when_never_excited():
    """A z-rotating scheme never drives the x gyro by the mount rate."""
    six = load(model("schemes", "six_position.toml"))
    s = replace(six, cancels=replace(six.cancels, rest=(), coupling=("gyro_scale_x", "accel_mis_xy")))
    assert [r.residual for r in md.check_claims(s)] == [0.0, 0.0]


# ------------------------------------------------------- drift and tables
def test_equivalent_drift_units():
    """Earth mode, z-rotating scheme: gyro scale_z drift Omega sin L per unit
    scale, 15.041 sin L deg/h."""
    six = load(model("schemes", "six_position.toml"))
    I = md.term_integrals(six, lat=LAT, mode="earth", terms=("gyro_scale_z", "accel_scale_z"))
    d = md.equivalent_drift(I, six.period)
    assert d["gyro_scale_z"][2] == pytest.approx(OMEGA_IE * np.sin(LAT), rel=1e-13)
    dh = md.equivalent_drift_deg_h(I, six.period)
    assert dh["gyro_scale_z"][2] == pytest.approx(OMEGA_IE * np.sin(LAT) / DEG_PER_H, rel=1e-13)
    assert "accel_scale_z" not in dh
    with pytest.raises(ValueError, match="period"):
        md.equivalent_drift(I, 0.0)


def test_integral_table_with_imu():
    six = load(model("schemes", "six_position.toml"))
    imu = load(model("imu", "paper_imu1.toml"))
    rows = md.integral_table(six, LAT, imu=imu)
    by = {(r.term, r.mode): r for r in rows}
    assert ("gyro_bias_z", "coupling") not in by and ("accel_scale_z", "coupling") not in by
    r = by[("gyro_bias_z", "rest")]
    np.testing.assert_allclose(r.integral, [0, 0, 600.0], rtol=1e-14)
    assert r.drift_up == pytest.approx(1.0) and r.drift_up_deg_h == pytest.approx(1.0)
    assert r.error_drift_up_deg_h == pytest.approx(0.0006, rel=1e-9)      # eps_z of IMU 1
    r = by[("gyro_asym_z", "coupling")]
    k = imu.gyro.asym[2]
    np.testing.assert_allclose(r.error, [0, 0, 4 * np.pi * k], rtol=1e-12)
    assert r.error_drift_up_deg_h == pytest.approx(4 * np.pi * k / 600.0 / DEG_PER_H, rel=1e-12)
    assert by[("accel_bias_x", "rest")].drift_up_deg_h is None


# -------------------------------------------------------------- bad input
def test_bad_input_raises_clear_errors():
    six = load(model("schemes", "six_position.toml"))
    with pytest.raises(ValueError, match="unknown mode"):
        md.term_integrals(six, mode="moving")
    with pytest.raises(ValueError, match="unknown error term"):
        md.term_integrals(six, terms=("gyro_bias_w",))
    with pytest.raises(ValueError, match="t_a <= t_b"):
        md.term_integrals(six, 10.0, 5.0)
    with pytest.raises(ValueError, match="rotation matrix"):
        md.term_integrals(six, C_nb=2 * np.eye(3))
    with pytest.raises(ValueError, match="latitude"):
        md.quadrature_integrals(six, lat=2.0)
    with pytest.raises(TypeError, match="Timeline or a Scheme"):
        md.term_integrals("six")
    sel = Selector(load(model("schemes", "joint_six_position.toml")), "paper")
    with pytest.raises(ValueError, match="count from 0"):
        md.weighted_term_integrals(sel, 2)
    with pytest.raises(ValueError, match="unknown component"):
        md.parse_claim("gyro_bias_x@up")


def test_lag_does_not_lose_segments():
    """One full cycle from the lag integrates the same as from zero, for a
    lag that is not a binary fraction (17.3 s)."""
    six = load(model("schemes", "six_position.toml"))
    a = md.term_integrals(Timeline(six), lat=LAT)
    b = md.term_integrals(Timeline(six, lag=17.3), lat=LAT)
    for term in md.TERMS:
        np.testing.assert_allclose(a[term], b[term], rtol=1e-12, atol=1e-11, err_msg=term)
    assert math.isclose(md.input_magnitude_integrals(Timeline(six, lag=17.3))[("bias", None)], 600.0)


def test_weighted_magnitudes_are_the_used_time():
    """The unit bias input integrates to the time each IMU is used: 300 s of
    the 600 s cycle for either IMU under the paper's split."""
    sel = Selector(load(model("schemes", "joint_six_position.toml")), "paper")
    for imu in (0, 1):
        ints, ab = md.weighted_integrals_and_magnitudes(sel, imu, lat=LAT, terms=("gyro_bias_z",))
        assert ab[("bias", None)] == pytest.approx(300.0, rel=1e-14)
        assert md.residual(ints["gyro_bias_z"], (2,), ab, "gyro_bias_z") == pytest.approx(1.0, rel=1e-14)
        assert md.residual(ints["gyro_bias_z"], (0, 1), ab, "gyro_bias_z") < 1e-15
        _, abc = md.weighted_integrals_and_magnitudes(sel, imu, mode="coupling")
        assert all(v == 0.0 for v in abc.values())
