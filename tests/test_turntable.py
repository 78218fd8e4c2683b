"""Turntable errors: the encoders and the axes of each IMU's mount.

The orientation error ``eps`` of a stopped IMU (``rinscov.turntable``) is
checked against an independent computation, the exact product of the
gimbal's rotation matrices about the tilted axes by the angles the encoders
leave; its effect on the joint navigation against the closed form of the
hand-over (``f_n x eps`` in the velocity equation, ``-[omega_ib x] eps`` in
the attitude equation, docs/error_model.md); and the linear model against
the truth with turntable, mounting and IMU errors together.
"""
import math
from dataclasses import replace

import numpy as np
import pytest

from rinscov.earth import ARCSEC, OMEGA_IE
from rinscov.frames import rotation
from rinscov.imu import ImuErrors
from rinscov.io.modelfiles import load_scheme
from rinscov.io.scenariofiles import load_scenario
from rinscov.linear.budget import budget_scenario
from rinscov.linear.errormodel import ErrorModel
from rinscov.linear.propagate import propagate_scenario
from rinscov.schemes import Rotate, unit_axis
from rinscov.simulation import truth_of_scenario
from rinscov.timeline import Timeline
from rinscov.turntable import AxisErrors, Turntable, TurntableError, shapes_of

from conftest import model


def _vee(M):
    return 0.5 * np.array([M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1]])


def _reading_error(e, th):
    return e.encoder_bias + e.encoder_scale * th + sum(c * math.cos(h * th) + s * math.sin(h * th)
                                                       for h, c, s in e.encoder_harmonics)


def _tilted(axis, e):
    u = unit_axis(axis)
    i = "xyz".index(axis)
    j, k = [m for m in range(3) if m != i]
    t = e.tilt[0] * np.eye(3)[j] + e.tilt[1] * np.eye(3)[k]
    v = u + np.cross(t, u)
    return v / np.linalg.norm(v)


def _random_axis(rng, amp, scale=True):
    return AxisErrors(encoder_bias=amp * rng.normal(), encoder_scale=0.1 * amp * rng.normal() if scale else 0.0,
                      encoder_harmonics=((1, amp * rng.normal(), amp * rng.normal()), (3, amp * rng.normal(), 0.0)),
                      tilt=(amp * rng.normal(), amp * rng.normal()))


@pytest.mark.parametrize("name, scale, only", [("six_position", True, None), ("four_position", True, None),
                                               ("dual_axis_16", True, None), ("dual_axis_16", True, "x"),
                                               ("dual_axis_16", True, "z"), ("eight_position", False, None)])
def test_eps_is_the_exact_gimbal_orientation_to_first_order(name, scale, only):
    """A single-axis turntable is ``R(z', theta - e(theta))``; the dual-axis
    gimbal (outer z in b, inner x in p) ``R(z', a - e_z(a)) R(x', b - e_x(b))``
    with the tilted axes z', x'.  ``eps`` agrees with ``vee(C_true C_nom^T)``
    to first order: the difference is second order (it falls 10x when the
    errors do).  With errors on one gimbal axis only, the other one still
    turns them (the outer axis carries the inner one's errors)."""
    rng = np.random.default_rng(7)
    sc = load_scheme(model("schemes", f"{name}.toml"))
    tl = Timeline(sc)
    axes = sorted({s.axis for s in sc.segments if isinstance(s, Rotate)}) if only is None else [only]
    worst = []
    for amp in (1e-5, 1e-6):
        tt = Turntable({a: _random_axis(rng, amp, scale) for a in axes})
        eps = shapes_of(sc, tt, tl.C0).epsilon_segments()
        acc = dict.fromkeys("xyz", 0.0)
        rel = 0.0
        for k, s in enumerate(sc.segments):
            C = np.eye(3)
            for a in ("z", "x"):                       # outer, then inner
                if a in tt.axes:
                    e = tt.axes[a]
                    C = C @ rotation(_tilted(a, e), acc[a] - _reading_error(e, acc[a]))
                else:
                    C = C @ rotation(unit_axis(a), acc[a])
            rel = max(rel, float(np.max(np.abs(_vee(C @ tl.C0[k].T) - eps[k])) / np.max(np.abs(eps[k]))))
            if isinstance(s, Rotate):
                acc[s.axis] += s.angle
        worst.append(rel)
    assert worst[0] < 3e-5 and worst[1] < 0.3 * worst[0] + 1e-9, worst


def test_the_motion_inside_a_rotation_is_the_sum_of_the_shapes():
    """The gate's true motion (the axis' total error function) against the
    per-parameter shapes summed, at 300 times of three cycles with a lag: the
    same numbers summed in another order (round-off, 1e-11 of eps)."""
    from rinscov.frames import skew
    rng = np.random.default_rng(3)
    for name, axes in (("six_position", "z"), ("dual_axis_16", "xz"), ("dual_axis_16", "x")):
        sc = load_scheme(model("schemes", f"{name}.toml"))
        tl = Timeline(sc, lag=17.0)
        tt = Turntable({a: AxisErrors(encoder_bias=1e-5, encoder_harmonics=((1, 2e-5, -1e-5), (2, 1e-5, 0.0)),
                                      tilt=(3e-5, -2e-5)) for a in axes})
        sh = shapes_of(sc, tt, tl.C0)
        mot = sh.motion(tl)
        for t in rng.uniform(0.0, 3 * tl.period, 300):
            C, _ = mot(t)
            eps = sh.shapes(tl.segment_index(t), tl.theta(t))[0] @ sh.values
            Cn = tl.C_bp(t)
            assert np.max(np.abs(C - Cn - skew(eps) @ Cn)) < 1e-11 * np.max(np.abs(eps))


def test_a_single_axis_stop_in_closed_form():
    """At the 6-position scheme's stops (0, 90, -90, 90, 180, ... deg) the
    z encoder leaves ``-e(theta) z`` and a tilt t about x leaves ``(I -
    R(z, theta)) t = t (1 - cos theta, -sin theta, 0)``."""
    sc = load_scheme(model("schemes", "six_position.toml"))
    b, c1, s1, t1 = 5 * ARCSEC, 3 * ARCSEC, -1 * ARCSEC, 4 * ARCSEC
    tt = Turntable({"z": AxisErrors(encoder_bias=b, encoder_harmonics=((1, c1, s1),), tilt=(t1, 0.0))})
    eps = shapes_of(sc, tt, Timeline(sc).C0).epsilon_segments()
    th = 0.0
    for k, s in enumerate(sc.segments):
        want = np.array([t1 * (1 - math.cos(th)), -t1 * math.sin(th), -(b + c1 * math.cos(th) + s1 * math.sin(th))])
        assert eps[k] == pytest.approx(want, abs=1e-15)
        if isinstance(s, Rotate):
            th += s.angle


def _joint(hours, tt, errors=False):
    sc = load_scenario(model("scenarios", "paper_joint.toml"))
    imus = sc.imus if errors else (ImuErrors("zero 1"), ImuErrors("zero 2"))
    return replace(sc, imus=imus, turntable=(Turntable(), tt), duration=hours * 3600.0)


def _slope_step(t, v, ts, h=5.0):
    """Slope of v (n,) just after ts minus just before (least squares over h s each side)."""
    def slope(a, b):
        m = (t >= a) & (t <= b)
        return np.polyfit(t[m], v[m], 1)[0]
    return slope(ts + 0.1 * h, ts + h) - slope(ts - h, ts - 0.1 * h)


TT2 = Turntable({"z": AxisErrors(encoder_bias=5 * ARCSEC, encoder_harmonics=((1, 3 * ARCSEC, -ARCSEC),),
                                 tilt=(5 * ARCSEC, 0.0))})


def test_the_hand_over_at_each_switch_is_the_closed_form_in_both_models():
    """IMU 2 (paper policy) is used at A (0 deg) over [0, 60) s, at B (90
    deg) from 90 s, at D (-90 deg) from 210 s.  At rest, level, heading north
    (b = n), the rate of the velocity error steps at each switch by ``g
    (-eps_N, eps_E)`` with eps of that stop in closed form (previous test):
    at B ``(5, -5, -4)`` arcsec, at D ``(5, 5, -6)`` arcsec."""
    sc = _joint(0.1, TT2)
    g = float(np.linalg.norm(ErrorModel(sc).trajectory.rates(np.zeros(1))[2][0]))
    T = truth_of_scenario(sc, sample_rate=100.0, noise=False, output_interval=1.0)
    t = T["t"]
    lin = propagate_scenario(sc, times=t, covariance=False, method="steps").y
    for ts, sign, eps in ((90.0, 1.0, (5.0, -5.0)), (150.0, -1.0, (5.0, -5.0)), (210.0, 1.0, (5.0, 5.0)),
                          (270.0, -1.0, (5.0, 5.0))):
        want = sign * g * ARCSEC * np.array([-eps[1], eps[0]])
        for y in (T["y"], lin):
            step = np.array([_slope_step(t, y[:, 3], ts), _slope_step(t, y[:, 4], ts)])
            assert step == pytest.approx(want, rel=2e-3), (ts, step, want)


def test_an_encoder_bias_is_a_heading_hand_over_the_earth_rate_turns_into_a_tilt_drift():
    """An encoder bias b of IMU 2's z axis is a constant heading error -b
    of IMU 2 at every stop of a single-axis scheme, so while IMU 2 is used
    the attitude equation sees ``-[omega_ie x] eps``: the east tilt drifts by
    ``b Omega cos L`` more (heading north, b = n).  The step of that rate at
    each switch, in the linear model (phi_E, output 6).  The slopes come
    from 2 s on either side: the coupling ``-omega_in x phi`` bends phi by
    ~1e-4 of the step over that window."""
    b = 20 * ARCSEC
    sc = _joint(0.1, Turntable({"z": AxisErrors(encoder_bias=b)}))
    t = np.arange(0.0, 361.0, 0.1)
    y = propagate_scenario(sc, times=t, covariance=False, method="steps").y
    want = b * OMEGA_IE * math.cos(sc.latitude)
    for ts, sign in ((60.0, -1.0), (90.0, 1.0), (150.0, -1.0)):
        assert _slope_step(t, y[:, 6], ts, h=2.0) == pytest.approx(sign * want, rel=1e-3)


def test_short_linear_model_against_truth_with_turntable_mounting_and_imu_errors():
    sc = replace(_joint(1.0, TT2, errors=True), mounting=((0.0, 0.0, 0.0), (4 * ARCSEC, -3 * ARCSEC, 6 * ARCSEC)))
    T = truth_of_scenario(sc, sample_rate=10.0, noise=False, output_interval=60.0)
    lin = propagate_scenario(sc, times=T["t"], covariance=False, method="steps").y
    free = propagate_scenario(replace(sc, turntable=(), mounting=()), times=T["t"], covariance=False,
                              method="steps").y
    moved = np.max(np.hypot(lin[:, 0] - free[:, 0], lin[:, 1] - free[:, 1]))
    assert moved > 20.0                                  # the turntable errors matter here ...
    assert np.max(np.abs(T["y"][:, :2] - lin[:, :2])) < 0.01 * moved   # ... and both models carry them


@pytest.mark.slow
def test_linear_model_against_truth_6h_at_100_hz():
    """6 h at 100 Hz with the paper's IMU errors, turntable errors on IMU 2's
    axis and a mounting error: within the rule of the paper scenarios (1 % of
    the largest error or 10 m / 0.05 arcsec)."""
    sc = replace(_joint(6.0, TT2, errors=True), mounting=((0.0, 0.0, 0.0), (4 * ARCSEC, -3 * ARCSEC, 6 * ARCSEC)))
    T = truth_of_scenario(sc, sample_rate=100.0, noise=False, output_interval=60.0)
    lin = propagate_scenario(sc, times=T["t"], covariance=False, method="steps").y
    for i, atol in ((0, 10.0), (1, 10.0), (6, 0.05 * ARCSEC), (7, 0.05 * ARCSEC), (8, 0.05 * ARCSEC)):
        big = np.max(np.abs(T["y"][:, i]))
        assert np.max(np.abs(T["y"][:, i] - lin[:, i])) <= max(0.01 * big, atol), i


def test_budget_lists_the_encoder_and_the_tilt_and_the_states_are_named():
    sc = _joint(24.0, TT2, errors=True)
    csv = budget_scenario(sc, times=(86400.0,)).to_csv()
    assert "imu2.encoder_z" in csv and "imu2.axis_tilt_z" in csv
    names = [n for n in ErrorModel(sc).states if ".tt_" in n]
    assert names == [f"imu2.tt_z_{p}" for p in ("bias", "c1", "s1", "tilt1")]     # the non-zero ones
    s0 = propagate_scenario(replace(sc, turntable=()), times=[86400.0]).horizontal_sigma[-1]
    assert propagate_scenario(sc, times=[86400.0]).horizontal_sigma[-1] > s0


def test_errors_that_do_not_repeat_or_axes_the_scheme_lacks_are_refused():
    sc = load_scheme(model("schemes", "six_position.toml"))
    C0 = Timeline(sc).C0
    with pytest.raises(TurntableError, match="never turns about x"):
        shapes_of(sc, Turntable({"x": AxisErrors(encoder_bias=1e-5)}), C0)
    empty = shapes_of(sc, Turntable({"z": AxisErrors()}), C0)           # no error source: no shape
    assert empty.start.shape == (len(sc.segments), 3, 0) and not np.any(empty.epsilon_segments())
    cont = load_scheme(model("schemes", "continuous.toml"))
    net = sum(s.angle for s in cont.segments if isinstance(s, Rotate))
    if abs(net) > 1.0:                       # a one-way rotation: a scale error accumulates
        with pytest.raises(TurntableError, match="does not repeat"):
            shapes_of(cont, Turntable({"z": AxisErrors(encoder_scale=1e-6)}), Timeline(cont).C0)
        shapes_of(cont, Turntable({"z": AxisErrors(tilt=(1e-5, 0.0))}), Timeline(cont).C0)   # a tilt repeats
    for kw in (dict(encoder_bias=0.1), dict(encoder_scale=0.01), dict(tilt=(0.0, 0.1)),
               dict(encoder_harmonics=((0, 1e-5, 0.0),)), dict(encoder_harmonics=((1, 1e-5, 0.0), (1, 0.0, 0.0))),
               dict(encoder_bias=float("nan"))):
        with pytest.raises(TurntableError):
            AxisErrors(**kw)


def test_turntable_files_and_their_errors(tmp_path, capsys):
    from rinscov.cli.main import main
    base = open(model("scenarios", "paper_joint.toml")).read().replace('"../', '"' + model("") + '/')
    ok = tmp_path / "ok.toml"
    ok.write_text(base + '\n[turntable.imu2.z]\nencoder_bias = "5 arcsec"\nencoder_scale = "2 ppm"\n'
                  'encoder_harmonics = [[1, "3 arcsec", "-1 arcsec"]]\ntilt = ["5 arcsec", "0 arcsec"]\n')
    sc = load_scenario(ok)
    e = sc.turntable[1].axes["z"]
    assert (e.encoder_bias, e.encoder_scale, *e.encoder_harmonics[0], *e.tilt) == pytest.approx(
        (5 * ARCSEC, 2e-6, 1, 3 * ARCSEC, -ARCSEC, 5 * ARCSEC, 0.0))
    cases = {
        '[turntable.imu3.z]\nencoder_bias = "1 arcsec"\n': "turntable.imu3: the scenario has 2 IMUs",
        '[turntable.imu2.w]\nencoder_bias = "1 arcsec"\n': "turntable.imu2",
        '[turntable.imu2.x]\nencoder_bias = "1 arcsec"\n': "turntable.imu2.x: scenario",
        '[turntable.imu2.z]\nencoder_bias = "1 ppm"\n': "turntable.imu2.z.encoder_bias",
        '[turntable.imu2.z]\nencoder_scale = "1 arcsec"\n': "turntable.imu2.z.encoder_scale",
        '[turntable.imu2.z]\ntilt = ["1 arcsec"]\n': "turntable.imu2.z.tilt: expected 2 angles",
        '[turntable.imu2.z]\nencoder_harmonics = [["1", "1 arcsec", "0 arcsec"]]\n': "the order must be an integer",
        '[turntable.imu2.z]\nencoder_harmonics = [[1, "1 arcsec"]]\n': "encoder_harmonics: expected a list",
        '[turntable.imu2.z]\nencoder_bias = "2 deg"\n': "turntable.imu2.z.encoder_bias: the encoder bias exceeds",
        '[turntable.imu2.z]\nwobble = "2 arcsec"\n': "turntable.imu2.z",
    }
    for extra, want in cases.items():
        p = tmp_path / "bad.toml"
        p.write_text(base + "\n" + extra)
        assert main(["validate", str(p)]) == 2, extra
        err = capsys.readouterr().err
        assert want in err and str(p) in err, (extra, err)
    single = open(model("scenarios", "paper_6pos_imu1.toml")).read().replace('"../', '"' + model("") + '/')
    p = tmp_path / "single.toml"
    p.write_text(single + '\n[turntable.imu1.z]\nencoder_bias = "1 arcsec"\n')
    assert main(["validate", str(p)]) == 2
    assert "turntable errors need a joint schedule" in capsys.readouterr().err


def test_a_tilted_continuous_rotation_leaves_the_closed_form_bias_residual_by_quadrature():
    """One full turn about z at constant rate with the axis tilted by t = (t1,
    t2): ``eps = (I - R(theta)) t`` and the mean of the true-resolved x bias is
    ``<(I + [eps x]) R e_x> = t x <R e_x> - <R (t x e_x)> = t2 z`` (the x
    sensor turns in the tilted plane); the y bias gives ``-t1 z``.  The
    adaptive quadrature of the gate, on the true motion, against that."""
    from rinscov.modulation.quadrature import quadrature_integrals
    from rinscov.schemes import Scheme
    sc = Scheme("one turn", (Rotate("z", 2 * math.pi, math.radians(10.0)),))
    tl = Timeline(sc)
    t1, t2 = 7 * ARCSEC, -4 * ARCSEC
    sh = shapes_of(sc, Turntable({"z": AxisErrors(tilt=(t1, t2))}), tl.C0)
    ints = quadrature_integrals(tl, lat=0.5, mode="rest", terms=("gyro_bias_x", "gyro_bias_y"),
                                motion=sh.motion(tl))
    assert ints["gyro_bias_x"] / tl.period == pytest.approx([0.0, 0.0, t2], abs=1e-13)
    assert ints["gyro_bias_y"] / tl.period == pytest.approx([0.0, 0.0, -t1], abs=1e-13)
    # the true mount rate is about the tilted axis, u + t x u, constant in p (first order)
    C, w = sh.motion(tl)(0.3 * tl.period)
    assert w == pytest.approx(math.radians(10.0) * np.array([t2, -t1, 1.0]), rel=1e-9, abs=1e-18)


def test_check_of_a_scenario_gives_the_closed_form_residuals_on_the_true_motion(tmp_path):
    """``rinscov check SCENARIO`` with turntable errors on IMU 2.  Under the
    paper policy IMU 2 is used for Ts at A (0 deg) and C (180 deg) and 3Ts/2
    at B (90 deg) and D (-90 deg), 5 Ts per cycle.  Its z encoder error
    ``e`` turns the stopped IMU by ``-e(theta) z``: the fused x-bias integral
    gains ``sum w (-e z) x (C e_x) = Ts (1.5 (e(90) - e(-90)), e(180) - e(0),
    0) = Ts (3 s1, -2 c1, 0)`` (the encoder bias cancels), the y bias ``Ts (2
    c1, 3 s1, 0)``.  The tilt t turns it by ``(I - R(theta)) t``, which adds
    ``(0, 0, 5 t2) Ts`` to the x bias and ``(0, 0, -5 t1) Ts`` to the y bias
    (as for one full turn, previous test).  Residual: the norm over the 5 Ts
    of data.  A drift tolerance below what they leave fails exactly the gyro
    claims on the true motion."""
    from rinscov import gate
    sched = open(model("schemes", "joint_six_position.toml")).read().replace(
        '"six_position.toml"', '"' + model("schemes", "six_position.toml") + '"')
    (tmp_path / "sched.toml").write_text(sched.replace("tolerance = 1e-9", 'tolerance = 1e-9\n'
                                                       'drift_tolerance = "1e-9 deg/h"'))
    raw = open(model("scenarios", "paper_joint.toml")).read().replace(
        '"../schemes/joint_six_position.toml"', '"' + str(tmp_path / "sched.toml") + '"')
    c1, s1, t1, t2 = 6.0, -4.0, 10.0, 5.0
    p = tmp_path / "tt.toml"
    p.write_text(raw.replace('"../', '"' + model("") + '/')
                 + f'\n[turntable.imu2.z]\nencoder_bias = "20 arcsec"\ntilt = ["{t1} arcsec", "{t2} arcsec"]\n'
                 f'encoder_harmonics = [[1, "{c1} arcsec", "{s1} arcsec"]]\n')
    rep = gate.check_files([str(p)], position=False)
    mine = [r for r in rep.rows if r.turntable_residual is not None]
    assert mine and all(" / IMU 1 / " not in r.subject for r in mine)
    want = {"x": math.sqrt((3 * s1) ** 2 + (2 * c1) ** 2 + (5 * t2) ** 2) * ARCSEC / 5.0,
            "y": math.sqrt((2 * c1) ** 2 + (3 * s1) ** 2 + (5 * t1) ** 2) * ARCSEC / 5.0}
    for claim in ("gyro_bias_x", "gyro_bias_y", "accel_bias_x", "accel_bias_y"):
        r = next(r for r in mine if r.subject.endswith("IMU 2 / paper") and r.claim == claim)
        assert r.turntable_residual == pytest.approx(want[claim[-1]], rel=1e-9), claim
        # the drift tolerance (1e-9 deg/h) is below what the true motion leaves of a gyro bias
        assert r.passed == claim.startswith("accel"), claim
    assert all(r.passed for r in rep.rows if r.turntable_residual is None)
