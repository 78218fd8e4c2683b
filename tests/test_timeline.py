"""Exact timelines: closed forms against independent numerical checks."""
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from rinscov.frames import skew
from rinscov.io import load
from rinscov.schemes import Rotate, Scheme, SchemeError, Stop
from rinscov.timeline import Timeline

from conftest import model

D = math.radians
SCHEMES = ["four_position", "six_position", "continuous", "continuous_reversing", "eight_position"]


def test_four_position_durations_and_angles():
    """Paper Fig. 1: 180 deg at 3 deg/s lasts exactly 60 s, 90 deg 30 s; the
    mount visits C, D, B, A (180, 270, 90, 0 deg) at the stops."""
    tl = Timeline(load(model("schemes", "four_position.toml")))
    assert list(tl.durations[[0, 2, 4, 6]]) == [60.0, 30.0, 60.0, 30.0]
    stops = tl.starts[[1, 3, 5, 7]] + 1.0
    ang = np.degrees(tl.mount_angle(stops)) % 360
    np.testing.assert_allclose(ang, [180, 270, 90, 0], atol=1e-12)
    C = tl.C_bp(stops)
    expect = np.array([[math.cos(math.radians(a)), math.sin(math.radians(a))] for a in [180, 270, 90, 0]])
    np.testing.assert_allclose(C[:, :2, 0], expect, atol=1e-15)


@pytest.mark.parametrize("name", SCHEMES)
def test_poisson_equation(name):
    """d/dt C_bp = C_bp [omega_bp_p x] (finite differences, away from boundaries)."""
    tl = Timeline(load(model("schemes", name + ".toml")))
    t = np.linspace(0.3, tl.period - 0.3, 97)
    t = t[np.min(np.abs(t[:, None] - tl.boundaries(0, tl.period)[None, :]), axis=1) > 1e-3]
    h = 1e-4
    dC = (tl.C_bp(t + h) - tl.C_bp(t - h)) / (2 * h)
    rhs = tl.C_bp(t) @ skew(tl.omega_bp_p(t))
    np.testing.assert_allclose(dC, rhs, atol=1e-9)


@pytest.mark.parametrize("name", SCHEMES)
def test_continuity_and_periodicity(name):
    tl = Timeline(load(model("schemes", name + ".toml")))
    b = tl.boundaries(-tl.period, 2 * tl.period)
    eps = 1e-9   # a jump would be O(1); the rate moves C_bp by at most 2 eps * rate
    np.testing.assert_allclose(tl.C_bp(b - eps), tl.C_bp(b + eps), atol=4e-10)
    t = np.linspace(-1000.0, 1000.0, 301)
    np.testing.assert_allclose(tl.C_bp(t + tl.period), tl.C_bp(t), atol=1e-12)
    np.testing.assert_allclose(tl.C_bp(t + 3 * tl.period), tl.C_bp(t), atol=1e-12)


def test_trapezoid_profile_angle_by_quadrature():
    """With a finite angular acceleration the rate is a trapezoid (or a
    triangle); its time integral is the commanded angle."""
    for angle, accel in [(D(90), D(1)), (D(10), D(1)), (D(-180), D(0.5))]:
        s = Scheme("t", (Rotate("z", angle, D(3), accel), Stop(10.0)), closed=False)
        tl = Timeline(s)
        ang, _ = quad(lambda t: tl.omega_bp_p(t)[2], 0.0, tl.durations[0], limit=200,
                      points=[tl.p_start[0, 1], tl.p_start[0, 2]], epsabs=1e-14)
        assert ang == pytest.approx(angle, rel=1e-12)
        np.testing.assert_allclose(tl.C_bp(tl.period - 1.0), tl.C_bp(tl.durations[0] + 1e-9) , atol=1e-12)


def test_moments_against_quadrature():
    """Closed-form moments (Fresnel in the accelerating pieces) against quad."""
    s = Scheme("t", (Rotate("z", D(120), D(4), D(1.5)), Rotate("x", D(-60), D(3)), Stop(5.0)), closed=False)
    tl = Timeline(s)
    for k in range(3):
        a, b = 0.1 * tl.durations[k], 0.95 * tl.durations[k]
        m = tl.moments(k, a, b)
        def th(tau):
            return tl.theta(tl.starts[k] + tau)
        for val, f in [(m.c1, lambda x: math.cos(th(x))), (m.s1, lambda x: math.sin(th(x))),
                       (m.c2, lambda x: math.cos(2 * th(x))), (m.s2, lambda x: math.sin(2 * th(x)))]:
            ref, _ = quad(f, a, b, epsabs=1e-15, epsrel=1e-14, limit=200,
                          points=[p for p in tl.p_start[k] if a < p < b])
            assert val == pytest.approx(ref, rel=1e-11, abs=1e-13)


def test_open_cycle_repeats_as_power_of_end_matrix():
    s = Scheme("open", (Rotate("x", D(30), D(3)), Stop(5.0), Rotate("z", D(45), D(3))), closed=False)
    tl = Timeline(s)
    assert not tl.closes
    t = np.array([3.0, 12.0, 17.0])
    np.testing.assert_allclose(tl.C_bp(t + 2 * tl.period), tl.C_end @ tl.C_end @ tl.C_bp(t), atol=1e-14)
    with pytest.raises(SchemeError, match="must return the mount to its start"):
        Timeline(Scheme("bad", s.segments, closed=True))


def test_dual_frame_axes_outer_is_body_fixed():
    """An outer-gimbal (b-frame) z rotation after an inner x flip turns the
    mount about the body z axis, i.e. about -z of the flipped IMU."""
    s = Scheme("dual", (Rotate("x", D(180), D(6), frame="p"), Rotate("z", D(90), D(6), frame="b"),
                        Rotate("z", D(-90), D(6), frame="b"), Rotate("x", D(-180), D(6), frame="p")))
    tl = Timeline(s)
    t = tl.starts[1] + 1.0
    np.testing.assert_allclose(tl.omega_bp_p(t), [0, 0, -D(6)], atol=1e-15)
    np.testing.assert_allclose(tl.C_bp(tl.starts[2])[:, 0], [0, 1, 0], atol=1e-14)


segment = st.one_of(
    st.builds(lambda ax, a, r: Rotate(ax, D(a), D(r)), st.sampled_from("xyz"),
              st.floats(-400, 400).filter(lambda a: abs(a) > 1), st.floats(0.5, 20)),
    st.builds(lambda d: Stop(d), st.floats(0.5, 100)))


@settings(max_examples=40, deadline=None)
@given(st.lists(segment, min_size=1, max_size=8))
def test_random_schemes_exact_durations_and_composition(segs):
    s = Scheme("random", tuple(segs), closed=False)
    tl = Timeline(s)
    assert tl.period == pytest.approx(math.fsum(x.duration for x in segs), rel=1e-15)
    # the DCM at each segment's end is the product of the rotations so far
    C = np.eye(3)
    from rinscov.frames import AXES, rotation
    for k, x in enumerate(segs):
        if isinstance(x, Rotate):
            C = C @ rotation(AXES[x.axis], x.angle)
        end = tl.starts[k] + tl.durations[k]
        np.testing.assert_allclose(tl.C_bp(np.nextafter(end, -np.inf) if k < len(segs) - 1 else end - 1e-9),
                                   C, atol=1e-8)
    t = np.linspace(0, tl.period, 50)
    _, k, tau = tl.locate(t + 0.0)
    assert np.all((tau >= 0) & (tau <= tl.durations[k] + 1e-9))


def test_chunks_cover_the_interval_with_an_awkward_lag():
    """A lag that is no binary fraction must not lose a segment: the chunks
    of one cycle add up to the period and match the segment durations."""
    six = load(model("schemes", "six_position.toml"))
    for lag in (17.3, 0.1, 1e-7, 599.9):
        tl = Timeline(six, lag=lag)
        ch = tl.chunks(lag, lag + tl.period)
        assert sum(b - a for _, _, a, b in ch) == pytest.approx(tl.period, rel=1e-13)
        # (round-off of t - lag may add a sliver of the next cycle)
        assert [k for _, k, a, b in ch if b - a > 1e-9] == list(range(tl.n_segments))
        I = tl.integral_C_bp(lag + 3.0, lag + 3.0 + tl.period)
        np.testing.assert_allclose(I, Timeline(six).integral_C_bp(0.0, tl.period), atol=1e-10)
