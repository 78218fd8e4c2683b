"""The third-order damped vertical (baro/depth) loop, in both models.

Mechanisation on a perfect height reference, ``dh = h - h_ref``::

    dh/dt = v_U - k1 dh,   dv_U/dt = ... - k2 dh - a_c,   da_c/dt = k3 dh

with ``k1 = (1 + 2 zeta) w0``, ``k2 = (1 + 2 zeta) w0**2 + 2 g / R``, ``k3 =
w0**3`` (:class:`rinscov.scenario.VerticalChannel`), so that with the
gravity gradient ``2 g / R`` cancelled the closed loop is ``D(s) = (s + w0)
(s**2 + 2 zeta w0 s + w0**2)``.  To a constant vertical accelerometer bias
``b`` (input ``b / s`` into ``dv_U``)::

    dh(s) = b / D(s),   dv_U(s) = (s + k1) b / D(s),   a_c(s) = k3 b / (s D(s))

Partial fractions of ``b / D(s)`` (``wd = w0 sqrt(1 - zeta**2)``, zeta < 1)::

    dh(t) = b / (2 w0**2 (1 - zeta)) [exp(-w0 t)
            - exp(-zeta w0 t) (cos wd t - (1 - zeta) w0 / wd sin wd t)]

and by the final-value theorem ``dh -> 0``, ``dv_U -> 0``, ``a_c -> k3 b /
D(0) = b``, where the second-order loop leaves ``dh = b / w0**2`` (Titterton
& Weston 2004, the vertical channel; Widnall & Sinha 1980).
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from rinscov import earth
from rinscov.damping import DampingPhase, Navigation
from rinscov.earth import ARCSEC, DEG
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.io import load
from rinscov.linear.errormodel import LOOP_STATES, N_NAV, VERTICAL_LOOP_STATE, ErrorModel
from rinscov.linear.propagate import propagate_scenario
from rinscov.scenario import InitialErrors, Scenario, ScenarioError, VerticalChannel
from rinscov.simulation import config_from_scenario
from rinscov.truth import TruthConfig, TruthConfigError
from rinscov.truth import _kernels as K
from rinscov.truth.crosscheck import cross_check
from rinscov.truth.simulate import _Run

from conftest import model

LAT = 30.0 * DEG
B = 1e-4                                   # vertical accelerometer bias, m/s^2
BIAS_UP = ImuErrors("az", accel=SensorErrors(bias=[0.0, 0.0, B]))
DESIGNS = [(100.0, 1.0 / math.sqrt(2.0)), (60.0, 0.3)]


def designed(w0, zeta):
    """Coefficients of D(s) = (s + w0)(s^2 + 2 zeta w0 s + w0^2)."""
    return np.polymul([1.0, w0], [1.0, 2.0 * zeta * w0, w0 * w0])


def gradient(lat, h=0.0):
    """-dg/dh of the normal-gravity model (the models' gravity gradient), 1/s^2."""
    return -(earth.gravity(lat, h + 1.0) - earth.gravity(lat, h - 1.0)) / 2.0


def truth_with_ac(cfg):
    """Truth run sampled at its output times, with the loop's a_c there."""
    run = _Run(cfg)
    every = cfg.output_every
    ac = [run.nav[K.NAV_VACC]]
    for i0 in range(0, cfg.n_samples, every):
        run.step(i0, every)
        ac.append(run.nav[K.NAV_VACC])
    out = run.out
    return out[:, 0], out[:, 1:4], out[:, 4:7], np.array(ac)


def closed_form(t, w0, zeta):
    """(dh, dv_U, a_c) of the designed third-order loop to the bias B."""
    wd = w0 * math.sqrt(1.0 - zeta**2)
    dh = B / (2.0 * w0**2 * (1.0 - zeta)) * (
        np.exp(-w0 * t) - np.exp(-zeta * w0 * t) * (np.cos(wd * t) - (1.0 - zeta) * w0 / wd * np.sin(wd * t)))
    D = designed(w0, zeta)
    k1, k3 = (1.0 + 2.0 * zeta) * w0, w0**3
    _, dv = signal.impulse(([B, B * k1], D), T=t)
    _, ac = signal.step(([k3 * B], D), T=t)        # k3 b / (s D(s))
    return dh, dv, ac


def scenario(tau, zeta, order=3, duration=3000.0):
    return Scenario("bias-up", (BIAS_UP,), latitude=LAT, duration=duration, step=1.0,
                    vertical=VerticalChannel("damped", tau, zeta, order=order))


# ------------------------------------------------------------ design, validation
@pytest.mark.parametrize("tau, zeta", DESIGNS + [(200.0, 1.0)])
def test_gains_place_the_designed_poles(tau, zeta):
    """k1, k2 - 2 g / R, k3 are the coefficients of D(s); order 2 keeps the
    second-order gains."""
    vc = VerticalChannel("damped", tau, zeta, order=3)
    g, R = 9.79, 6.37e6
    k1, k2 = vc.gains(g, R)
    w0 = 1.0 / tau
    np.testing.assert_allclose([1.0, k1, k2 - 2.0 * g / R, vc.k3], designed(w0, zeta), rtol=1e-12)
    two = VerticalChannel("damped", tau, zeta)
    assert two.order == 2 and two.k3 == 0.0
    assert two.gains(g, R) == (2.0 * zeta * w0, w0 * w0 + 2.0 * g / R)


@pytest.mark.parametrize("kw, match", [
    (dict(mode="fixed", order=3), "damped channel only"),
    (dict(mode="free", order=3), "damped channel only"),
    (dict(mode="damped", order=4), "order must be one of 2, 3"),
    (dict(mode="damped", order=1), "order must be one of 2, 3"),
    (dict(mode="damped", order=3.0), "order must be one of 2, 3"),
    (dict(mode="damped", order=True), "order must be one of 2, 3"),
    (dict(mode="damped", order="3"), "order must be one of 2, 3"),
])
def test_order_is_validated(kw, match):
    with pytest.raises(ScenarioError, match=match) as exc:
        VerticalChannel(**kw)
    assert exc.value.key == "order"


def test_truth_config_validates_the_order():
    kw = dict(imus=(BIAS_UP,), duration=10.0, sample_rate=10.0)
    assert TruthConfig(vertical="damped", vertical_order=3, **kw).vertical_order == 3
    with pytest.raises(TruthConfigError, match="needs vertical = 'damped'"):
        TruthConfig(vertical="free", vertical_order=3, **kw)
    with pytest.raises(TruthConfigError, match="vertical_order must be one of"):
        TruthConfig(vertical="damped", vertical_order=4, **kw)


def test_state_layout_after_the_lag_states():
    """loop.vertical_accel follows the 9 core states and loop.lag_E/N; the
    lag states keep their places; both forms; a_c starts at 0 and nothing
    but dh drives it."""
    base = replace(load(model("scenarios", "paper_6pos_imu1.toml")), duration=7200.0)
    for nav, loop in ((Navigation(), ()), (Navigation((DampingPhase(0.0, "internal"),)), LOOP_STATES)):
        for form in ("psi", "phi"):
            m = ErrorModel(replace(base, navigation=nav, vertical=VerticalChannel("damped", order=3)), form)
            assert m.states[N_NAV:m.n_nav] == loop + (VERTICAL_LOOP_STATE,)
            a = m.index[VERTICAL_LOOP_STATE]
            assert a == m.vertical_loop == m.n_nav - 1
            F = m.F_nav(0.0)
            assert np.count_nonzero(F[a]) == 1 and F[a, 8] == pytest.approx(1e-6, rel=1e-12)
            assert np.count_nonzero(F[:, a]) == 1 and F[5, a] == -1.0
            assert np.all(m.B(np.array([0.0, 30.0]))[:, a] == 0.0)
            assert m.initial_state()[a] == 0.0 and m.initial_sigma()[a] == 0.0
            for src in m.noise_sources:
                if src.kind == "nav":
                    W = m.nav_noise(src, np.array([0.0]))
                    assert W.shape[1:] == (m.n_nav, m.n_nav) and np.all(W[:, a] == 0.0)
            two = ErrorModel(replace(base, navigation=nav, vertical=VerticalChannel("damped")), form)
            assert two.n_nav == m.n_nav - 1 and VERTICAL_LOOP_STATE not in two.states


# ------------------------------------------------------------ linear model
@pytest.mark.parametrize("form", ["psi", "phi"])
@pytest.mark.parametrize("tau, zeta", DESIGNS + [(200.0, 1.0)])
def test_vertical_block_has_the_designed_poles(form, tau, zeta):
    """Eigenvalues of F's vertical block (dv_U, dh, a_c).  The gains cancel
    the spherical gradient 2 g / R; the model's gravity gradient G = -dg/dh
    of normal gravity differs by delta = G - 2 g / R (0.34 % of G at 30 deg), so the
    characteristic polynomial is D(s) - delta s exactly, and the poles are
    the designed p moved by the first-order shift delta p / D'(p) when they
    are distinct (zeta < 1).  The triple pole of zeta = 1 splits instead by
    about (delta w0)**(1/3) (8 % of w0 at 200 s)."""
    sc = scenario(tau, zeta)
    m = ErrorModel(sc, form)
    idx = [5, 8, m.vertical_loop]
    Fv = m.F_nav(0.0)[np.ix_(idx, idx)]
    w0 = 1.0 / tau
    D = designed(w0, zeta)
    R_M, R_N = earth.radii(LAT, 0.0)
    delta = gradient(LAT) - 2.0 * earth.gravity(LAT) / math.sqrt(R_M * R_N)
    assert 0 < delta < 0.01 * gradient(LAT)
    np.testing.assert_allclose(np.poly(Fv), D - np.array([0.0, 0.0, delta, 0.0]), rtol=1e-9, atol=1e-12 * w0**3)
    ev = np.sort_complex(np.linalg.eigvals(Fv))
    p = np.sort_complex(np.roots(D))
    if zeta == 1.0:
        split = (delta * w0) ** (1.0 / 3.0)
        assert 0.5 * split < np.max(np.abs(ev - p)) < 2.0 * split
        return
    shift = delta * p / np.polyval(np.polyder(D), p)
    assert np.max(np.abs(ev - p)) > 1e-6 * w0                       # the gradient mismatch is visible ...
    assert np.max(np.abs(ev - (p + shift))) < 0.01 * np.max(np.abs(shift))   # ... and is all there is
    assert np.max(np.abs(ev - p)) < 1e-3 * w0


@pytest.mark.parametrize("form", ["psi", "phi"])
@pytest.mark.parametrize("tau, zeta", DESIGNS)
def test_linear_step_response_and_steady_state(form, tau, zeta):
    """dh, dv_U, a_c against the closed form (1e-3 of their largest values;
    3e-4 measured: the Coriolis coupling 2 Omega cos L dv with the undamped
    Schuler loop is what differs); after 3000 s dh -> 0, dv_U -> 0, a_c -> b,
    where the second-order loop settles at dh = b / w0**2."""
    t = np.arange(0.0, 3000.0 + 1e-9, 10.0)
    r = propagate_scenario(scenario(tau, zeta), times=t, covariance=False, formulation=form)
    m = ErrorModel(scenario(tau, zeta), form)
    dh, dv, ac = r.y[:, 2], r.y[:, 5], r.x[:, m.vertical_loop]
    w0 = 1.0 / tau
    ref = closed_form(t, w0, zeta)
    for got, want in zip((dh, dv, ac), ref):
        assert np.max(np.abs(got - want)) < 1e-3 * np.max(np.abs(want))
    assert abs(ac[-1] / B - 1.0) < 1e-3
    assert abs(dh[-1]) < 1e-4 * B / w0**2 and abs(dv[-1]) < 1e-4 * B / w0
    two = propagate_scenario(scenario(tau, zeta, order=2), times=t[-1:], covariance=False, formulation=form)
    assert two.y[-1, 2] == pytest.approx(B / w0**2, rel=0.01)


# ------------------------------------------------------------ truth
@pytest.mark.parametrize("tau, zeta", DESIGNS)
def test_truth_step_response_and_steady_state(tau, zeta):
    """The nonlinear navigator's loop (its own gains from w0, zeta, k3 =
    w0**3): the closed form within 1 % of the largest value (as the
    second-order test; < 0.1 % measured at 10 Hz), and the steady state
    dh -> 0, dv_U -> 0, a_c -> b."""
    cfg = TruthConfig(imus=(BIAS_UP,), latitude=LAT, duration=3000.0, sample_rate=10.0, output_interval=10.0,
                      vertical="damped", vertical_time_constant=tau, vertical_damping=zeta, vertical_order=3)
    t, pos, vel, ac = truth_with_ac(cfg)
    w0 = 1.0 / tau
    for got, want in zip((pos[:, 2], vel[:, 2], ac), closed_form(t, w0, zeta)):
        assert np.max(np.abs(got - want)) < 0.01 * np.max(np.abs(want))
    assert abs(ac[-1] / B - 1.0) < 1e-3
    assert abs(pos[-1, 2]) < 1e-4 * B / w0**2 and abs(vel[-1, 2]) < 1e-4 * B / w0
    two = TruthConfig(imus=(BIAS_UP,), latitude=LAT, duration=3000.0, sample_rate=10.0, output_interval=3000.0,
                      vertical="damped", vertical_time_constant=tau, vertical_damping=zeta)
    _, pos2, _, ac2 = truth_with_ac(two)
    assert pos2[-1, 2] == pytest.approx(B / w0**2, rel=0.01) and np.all(ac2 == 0.0)


# ------------------------------------------------------------ linear vs truth
def _vertical_rule(t_truth, truth, t_lin, linear, atol):
    """1 % of the largest linear value or ``atol``; the error must be there."""
    idx = np.searchsorted(t_truth, t_lin)
    assert np.allclose(t_truth[idx], t_lin)
    assert np.max(np.abs(linear)) > 10 * atol
    return np.max(np.abs(truth[idx] - linear)) < max(0.01 * np.max(np.abs(linear)), atol)


@pytest.mark.parametrize("name, phases", [
    ("paper_6pos_imu1", ()),
    ("paper_joint", ()),
    ("paper_joint", (DampingPhase(0.0, "undamped"), DampingPhase(3600.0, "internal"))),
])
def test_third_order_vertical_channel_matches_truth(name, phases):
    """6 h at 10 Hz, deterministic errors, the third-order loop (100 s,
    zeta 0.707): horizontal within 1 % or 10 m / 0.05 arcsec, vertical
    position and velocity within 1 % or 1 cm / 1 mm/s, and a_c within 1 %.
    The loop holds these scenarios' vertical errors to 3 cm and 0.6 mm/s, below
    ten times those floors, so the runs start with 2 m and 0.05 m/s of
    vertical error for the rule to compare the loop's response; a_c is the
    vertical accelerometer error (bias plus scale factor times g, ~3e-4
    m/s^2).  The last case puts the vertical state after the lag states of
    internal horizontal damping."""
    base = load(model("scenarios", name + ".toml"))
    ini = base.initial
    sc = replace(base, vertical=VerticalChannel("damped", 100.0, order=3),
                 initial=InitialErrors(ini.attitude, [*ini.velocity[:2], 0.05], [*ini.position[:2], 2.0]))
    if phases:
        sc = replace(sc, navigation=Navigation(phases))
    cfg = config_from_scenario(sc, sample_rate=10.0, noise=False, duration=6 * 3600.0, output_interval=60.0)
    assert cfg.vertical == "damped" and cfg.vertical_order == 3
    t = np.arange(0.0, cfg.duration + 1e-9, 60.0)
    lin = propagate_scenario(sc, times=t, covariance=False)
    cc = cross_check(cfg, t[::10], lin.y[::10, :2], lin.y[::10, 6:9], rtol=0.01, position_atol=10.0,
                     attitude_atol=0.05 * ARCSEC)
    assert cc.ok, cc.table()
    tt, pos, vel, ac = truth_with_ac(cfg)
    a = ErrorModel(sc).vertical_loop
    assert _vertical_rule(tt, pos[:, 2], t, lin.y[:, 2], 0.01)
    assert _vertical_rule(tt, vel[:, 2], t, lin.y[:, 5], 0.001)
    assert np.max(np.abs(lin.x[:, a])) > 1e-4
    assert np.max(np.abs(ac - lin.x[:, a])) < 0.01 * np.max(np.abs(lin.x[:, a]))
    # the third-order loop removes the second order's standing error (3 m here)
    two = propagate_scenario(replace(sc, vertical=VerticalChannel("damped", 100.0)), times=t[-1:], covariance=False)
    assert abs(two.y[-1, 2]) > 50 * abs(lin.y[-1, 2])


def test_psi_and_phi_agree_with_the_third_order_loop_under_way():
    """Sailing with attitude oscillation and a damping timeline: the two
    forms give the same vertical errors and the same a_c (1e-8 relative)."""
    from rinscov.aids import VelocityLog
    log = VelocityLog("l", scale=0.005, bias=[0.02, 0.01, 0.0])
    timeline = (DampingPhase(0.0, "undamped"), DampingPhase(1800.0, "internal"), DampingPhase(3600.0, "external"))
    sc = replace(load(model("scenarios", "sailing_6pos_imu1.toml")), navigation=Navigation(timeline), log=log,
                 duration=2 * 3600.0, vertical=VerticalChannel("damped", 100.0, order=3),
                 initial=InitialErrors(velocity=[0.0, 0.0, 0.05], position=[0.0, 0.0, 2.0]))
    t = np.arange(0.0, sc.duration + 1.0, 600.0)
    a, b = (propagate_scenario(sc, times=t, covariance=False, formulation=f) for f in ("psi", "phi"))
    i = ErrorModel(sc).vertical_loop
    assert ErrorModel(sc, "phi").vertical_loop == i
    for x, y in ((a.y[:, 2], b.y[:, 2]), (a.y[:, 5], b.y[:, 5]), (a.x[:, i], b.x[:, i])):
        assert np.max(np.abs(x - y)) < 1e-8 * np.max(np.abs(x))
