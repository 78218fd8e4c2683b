"""Damped horizontal loops (rinscov.damping) in the linear model and the truth.

Closed forms: the designs place the roots of the single-channel
characteristic polynomials of rinscov.damping (``tau2 s^3 + s^2 + w_s^2
tau1 s + w_s^2`` internal, ``s^2 + k1 s + (1 - k2) w_s^2`` external); at
the equator, with the vehicle at rest, the east channel of the full error
model (tilt phi_N, velocity error dv_E) is *exactly* that single channel (no
Earth-rate or Coriolis coupling: omega_ie = [0, W, 0] has no east or up
component and the vertical is fixed), so its responses are the textbook
ones:

    s dv_E = -g phi_N + b - k1 (dv_E - r)          (b: east accel bias, r: reference error)
    s phi_N = ((1 - k2) dv_E + k2 r) / R_N - eps   (eps: north gyro drift; internal: H(s) dv_E)

Steady states: b -> phi_N = b / g, dv_E = 0; eps -> dv_E = R_N eps / (1 - k2),
phi_N = -k1 R_N eps / (g (1 - k2)); r -> dv_E = -k2 r / (1 - k2), phi_N =
k1 r / (g (1 - k2)); and the step response of dv_E to r is that of
``(k1 s - k2 w^2) / (s^2 + k1 s + (1 - k2) w^2)`` (w^2 = g / R_N).
"""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from rinscov import earth
from rinscov.aids import VelocityLog
from rinscov.damping import (
    DampingError,
    DampingPhase,
    ExternalDamping,
    InternalNetwork,
    Navigation,
    schuler_frequency,
)
from rinscov.earth import ARCSEC, DEG
from rinscov.errors import RinscovError
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.io import load
from rinscov.linear.errormodel import ErrorModel
from rinscov.linear.propagate import propagate_scenario, run
from rinscov.scenario import Scenario, VehicleMotion, with_duration
from rinscov.simulation import config_from_scenario
from rinscov.truth.crosscheck import cross_check
from rinscov.truth.simulate import simulate

from conftest import model

B_ACC = 1e-4                                 # m/s^2
EPS = 0.01 * earth.DEG_PER_H                 # rad/s
LOG_BIAS = 0.1                               # m/s
R_N0 = float(earth.radii(0.0)[1])
G0 = float(earth.gravity(0.0))


def nav(mode, period=None, zeta=0.5, lag=100.0):
    return Navigation((DampingPhase(0.0, mode),), internal=InternalNetwork(zeta, lag),
                      external=ExternalDamping(zeta, period))


# ------------------------------------------------------------------ designs
@pytest.mark.parametrize("zeta, lag", [(0.5, 100.0), (0.7, 50.0), (0.3, 200.0)])
def test_internal_design_places_the_roots(zeta, lag):
    ws = schuler_frequency(math.radians(30.5))
    net = InternalNetwork(zeta, lag)
    d = net.design(ws)
    roots = np.roots(net.polynomial(ws))
    want = np.roots(np.polymul([1.0, d["real_pole"]], [1.0, 2 * zeta * d["natural_frequency"],
                                                       d["natural_frequency"] ** 2]))
    assert np.allclose(np.sort_complex(roots), np.sort_complex(want), rtol=1e-9)
    pair = roots[roots.imag > 0][0]
    assert -pair.real / abs(pair) == pytest.approx(zeta, rel=1e-9)
    assert d["lead_time"] > d["lag_time"] and d["real_pole"] > 0


def test_internal_design_refuses_a_lag_without_a_network():
    ws = schuler_frequency(0.5)
    limit = 1.0 / (3.0 * math.sqrt(3.0) * 0.5 * ws)
    InternalNetwork(0.5, 0.99 * limit).design(ws)
    with pytest.raises(DampingError) as e:
        InternalNetwork(0.5, 1.01 * limit).design(ws)
    assert e.value.key == "lag_time" and "largest lag time" in str(e.value)


@pytest.mark.parametrize("period", [None, 3600.0, 6000.0])
def test_external_gains_give_the_designed_loop(period):
    ws = schuler_frequency(0.3)
    ext = ExternalDamping(0.6, period)
    r = np.roots(ext.polynomial(ws))
    wn = ws if period is None else 2 * math.pi / period
    assert abs(r[0]) == pytest.approx(wn, rel=1e-12)
    assert -r[0].real / abs(r[0]) == pytest.approx(0.6, rel=1e-12)
    assert (ext.gains(ws)[1] == 0.0) == (period is None)


def test_timeline_rules():
    with pytest.raises(DampingError):
        Navigation((DampingPhase(10.0, "external"),))
    with pytest.raises(DampingError):
        Navigation((DampingPhase(0.0), DampingPhase(5.0, "internal"), DampingPhase(5.0)))
    with pytest.raises(DampingError) as e:
        DampingPhase(0.0, "critical")
    assert e.value.key == "horizontal"
    n = Navigation((DampingPhase(0.0), DampingPhase(100.0, "internal"), DampingPhase(200.0, "external")))
    assert list(n.mode_at([0.0, 99.9, 100.0, 150.0, 200.0, 1e6])) == [0, 0, 1, 1, 2, 2]
    assert list(n.switches(50.0, 200.0)) == [100.0, 200.0]


def test_scenario_refuses_impossible_damping():
    imu = ImuErrors("z")
    with pytest.raises(RinscovError) as e:
        Scenario("x", imus=(imu,), duration=3600.0, navigation=nav("external"))
    assert e.value.key == "log"
    with pytest.raises(RinscovError) as e:
        Scenario("x", imus=(imu,), duration=3600.0,
                 navigation=Navigation((DampingPhase(0.0), DampingPhase(3600.0, "internal"))))
    assert e.value.key == "navigation"
    with pytest.raises(RinscovError) as e:
        Scenario("x", imus=(imu,), duration=3600.0, navigation=nav("internal", lag=5000.0))
    assert e.value.key == "lag_time"


# ------------------------------------------------------ eigenvalues, 30.5 N
@pytest.mark.parametrize("lat_deg", [0.0, 30.5, 60.0])
@pytest.mark.parametrize("mode", ["internal", "external"])
def test_full_model_modes_are_the_designed_ones(mode, lat_deg):
    """The Foucault coupling (and R_M != R_N) splits the damped Schuler pair
    of the full model into two modes that exchange damping (each real part
    is off the design by up to 9 % at 60 deg); the *mean* of the pair, real
    and imaginary parts, is the designed root to second order in ``W / w_s``
    (0.06; bound 2 (W / w_s)^2 = 0.7 %, largest measured 0.43 %).  For
    external damping the split is ``2 W sin L`` as for the undamped loop
    (within 0.1 %, the radii difference); the lead network widens it
    (1.24x measured), so it is not asserted there."""
    lat = math.radians(lat_deg)
    sc = Scenario("x", imus=(ImuErrors("z"),), latitude=lat, navigation=nav(mode), log=VelocityLog("l"))
    ws = sc.omega_s
    ev = np.linalg.eigvals(ErrorModel(sc).F_nav(0.0))
    pair = ev[(ev.imag > 5e-4)]
    poly = InternalNetwork().polynomial(ws) if mode == "internal" else ExternalDamping().polynomial(ws)
    want = [r for r in np.roots(poly) if r.imag > 0][0]
    bound = 2.0 * (earth.OMEGA_IE / ws) ** 2
    assert len(pair) == 2
    assert abs(pair.imag.mean() - want.imag) < bound * want.imag
    assert abs(pair.real.mean() - want.real) < bound * abs(want.real)
    if mode == "external" and lat_deg > 0:
        assert np.ptp(pair.imag) == pytest.approx(2 * earth.OMEGA_IE * math.sin(lat), rel=1e-3)


# ------------------------------------------- the equator's east channel
def _east_channel(mode, imu, log, period=None, formulation="phi", hours=10.0):
    t = np.arange(0.0, hours * 3600.0 + 1.0, 60.0)
    sc = Scenario("x", imus=(imu,), latitude=0.0, duration=t[-1], navigation=nav(mode, period), log=log)
    return sc, t, propagate_scenario(sc, times=t, covariance=False, formulation=formulation)


@pytest.mark.parametrize("formulation", ["psi", "phi"])
@pytest.mark.parametrize("mode, period", [("external", None), ("external", 3600.0), ("internal", None)])
def test_steady_state_to_accel_bias_and_gyro_drift(mode, period, formulation):
    accel = ImuErrors("a", accel=SensorErrors(bias=[B_ACC, 0.0, 0.0]))
    gyro = ImuErrors("g", gyro=SensorErrors(bias=[0.0, EPS, 0.0]))
    sc, _, ra = _east_channel(mode, accel, VelocityLog("l"), period, formulation)
    _, _, rg = _east_channel(mode, gyro, VelocityLog("l"), period, formulation)
    k1, k2 = sc.navigation.external.gains(sc.omega_s) if mode == "external" else (0.0, 0.0)
    # accelerometer bias: the tilt takes it up, no velocity error
    assert ra.y[-1, 7] == pytest.approx(B_ACC / G0, rel=1e-6)
    assert abs(ra.y[-1, 3]) < 1e-6 * B_ACC / earth.OMEGA_IE
    # gyro drift: the Schuler mean velocity error stays (damping removes only the ringing)
    assert rg.y[-1, 3] == pytest.approx(R_N0 * EPS / (1.0 - k2), rel=1e-6)
    assert rg.y[-1, 7] == pytest.approx(-k1 * R_N0 * EPS / (G0 * (1.0 - k2)), rel=1e-6, abs=1e-12)
    # undamped, the same drift rings at the Schuler period about that mean
    _, _, ru = _east_channel("undamped", gyro, VelocityLog("l"))
    assert np.ptp(ru.y[-300:, 3]) > 0.5 * R_N0 * EPS > 1e3 * np.ptp(rg.y[-300:, 3])


@pytest.mark.parametrize("period", [None, 3600.0])
def test_log_error_enters_as_the_closed_form_step_response(period):
    """A log bias (and, with the opposite sign, a steady current) east:
    the velocity error is the step response of (k1 s - k2 w^2) / (s^2 + k1 s
    + (1 - k2) w^2), w^2 = g / R_N (scipy.signal), over the whole run."""
    sc, t, r = _east_channel("external", ImuErrors("z"), VelocityLog("l", bias=[LOG_BIAS, 0.0, 0.0]), period)
    k1, k2 = sc.navigation.external.gains(sc.omega_s)
    w2 = G0 / R_N0
    _, y = signal.step(signal.lti([k1, -k2 * w2], [1.0, k1, (1.0 - k2) * w2]), T=t)
    assert np.max(np.abs(r.y[:, 3] - LOG_BIAS * y)) < 1e-6 * LOG_BIAS
    assert r.y[-1, 3] == pytest.approx(-k2 * LOG_BIAS / (1.0 - k2), abs=1e-7)
    assert r.y[-1, 7] == pytest.approx(k1 * LOG_BIAS / (G0 * (1.0 - k2)), rel=1e-6)
    # a current c(0) = c0 decaying with tau (its mean path) is a reference error -c0 exp(-t / tau)
    c0, tau = 0.3, 5400.0
    m = ErrorModel(replace(sc, log=VelocityLog("c", current_sigma=0.2, current_time=tau)), "phi")
    x0 = np.zeros(m.n)
    x0[m.index["log.current_E"]] = c0
    X, _, _ = run(m, t, x0[:, None], [], step=60.0, groups=[])
    _, yc, _ = signal.lsim(signal.lti([k1, -k2 * w2], [1.0, k1, (1.0 - k2) * w2]), -c0 * np.exp(-t / tau), t)
    assert np.max(np.abs(yc)) > 0.01 * c0
    assert np.max(np.abs(X[:, 3, 0] - yc)) < 1e-5 * c0


def test_log_scale_factor_is_a_bias_of_scale_times_speed():
    """Under way, ``L theta`` of a log scale s is ``s v_n``: the linear
    model's response to scale s equals its response to a log bias s v in
    the log (= body) frame, heading east so that body x is east."""
    veh = VehicleMotion(speed=8.0, heading=90 * DEG)
    s = 0.01
    base = Scenario("x", imus=(ImuErrors("z"),), latitude=0.2, duration=7200.0, navigation=nav("external"),
                    vehicle=veh, log=VelocityLog("s", scale=s))
    t = np.arange(0.0, 7201.0, 300.0)
    a = propagate_scenario(base, times=t, covariance=False)
    # body y points along the heading (east): a bias s v on body y
    b = propagate_scenario(replace(base, log=VelocityLog("b", bias=[0.0, s * 8.0, 0.0])), times=t,
                           covariance=False)
    assert np.max(np.abs(a.y[:, :2])) > 1.0
    assert np.allclose(a.y, b.y, rtol=1e-9, atol=1e-12 * np.max(np.abs(a.y)))


# ---------------------------------------------------------- linear vs truth
def test_truth_settles_to_the_closed_forms_at_the_equator():
    """The truth navigator on the same east channel: tilt b / g for an
    accelerometer bias and R_N eps for a drift, external damping."""
    for imu, col, want in ((ImuErrors("a", accel=SensorErrors(bias=[B_ACC, 0.0, 0.0])), "att", B_ACC / G0),
                           (ImuErrors("g", gyro=SensorErrors(bias=[0.0, EPS, 0.0])), "vel", R_N0 * EPS)):
        sc = Scenario("x", imus=(imu,), latitude=0.0, duration=8 * 3600.0, navigation=nav("external"),
                      log=VelocityLog("l"))
        tr = simulate(config_from_scenario(sc, sample_rate=10.0, noise=False, output_interval=600.0))
        got = tr.attitude_error[-1, 1] if col == "att" else tr.velocity_error[-1, 0]
        assert got == pytest.approx(want, rel=1e-4)



def _matches_truth(sc):
    """Deterministic linear prediction of ``sc`` checked against a noise-free
    truth run with the paper scenarios' rule (position within 1 % or 10 m,
    attitude within 1 % or 0.05 arcsec; 100 Hz under way, where the 10-s
    sea-state motion needs it, 10 Hz at rest); returns (times, result)."""
    rate = 100.0 if not sc.vehicle.static else 10.0
    cfg = config_from_scenario(sc, sample_rate=rate, noise=False, output_interval=60.0)
    t = np.arange(0.0, cfg.duration + 1e-9, 600.0)
    lin = propagate_scenario(sc, times=t, covariance=False)
    cc = cross_check(cfg, t, lin.y[:, :2], lin.y[:, 6:9], rtol=0.01, position_atol=10.0,
                     attitude_atol=0.05 * ARCSEC)
    assert cc.ok, cc.table()
    return t, lin

LOG = VelocityLog("test-log", scale=0.005, misalignment=[0.0, 0.0, 1e-3], bias=[0.02, 0.01, 0.0],
                  current_sigma=0.2, current_time=7200.0, noise=[0.05] * 3)
TIMELINE = (DampingPhase(0.0, "undamped"), DampingPhase(3600.0, "internal"), DampingPhase(7200.0, "external"),
            DampingPhase(4 * 3600.0, "undamped"))


@pytest.mark.parametrize("name, phases", [
    ("paper_6pos_imu1", (DampingPhase(0.0, "internal"),)),
    ("paper_6pos_imu1", (DampingPhase(0.0, "external"),)),
    ("paper_joint", TIMELINE),
    pytest.param("sailing_6pos_imu1", (DampingPhase(0.0, "external"),), marks=pytest.mark.slow),
    pytest.param("sailing_6pos_imu1", TIMELINE, marks=pytest.mark.slow),
])
def test_damped_linear_model_matches_truth(name, phases):
    """Deterministic errors (IMU and log constants; no noise, no current),
    6 h: the rule of the paper scenarios, position within 1 % of the error or
    10 m, attitude within 1 % or 0.05 arcsec; at 100 Hz for the ship (its
    10-s sea-state motion needs it), 10 Hz at rest.  Mode switches included."""
    sc = replace(load(model("scenarios", name + ".toml")), navigation=Navigation(phases), log=LOG,
                 duration=6 * 3600.0)
    t, lin = _matches_truth(sc)
    assert np.max(np.abs(lin.y[:, :2])) > 100.0
    # the damping changes the answer (the comparison is not of two undamped runs)
    free = propagate_scenario(replace(sc, navigation=Navigation()), times=t, covariance=False)
    assert np.max(np.abs(free.y[:, :2] - lin.y[:, :2])) > 10.0


@pytest.mark.slow
def test_psi_and_phi_forms_agree_damped_under_way():
    """Two formulations of the damped loops (the psi form needs the frame
    correction of the network state, dtheta_dot x v, radius derivatives
    included): 2e-11 relative measured; 1e-8 allowed."""
    sc = replace(load(model("scenarios", "sailing_6pos_imu1.toml")), navigation=Navigation(TIMELINE), log=LOG,
                 duration=5 * 3600.0)
    t = np.arange(0.0, sc.duration + 1.0, 600.0)
    a, b = (propagate_scenario(sc, times=t, covariance=False, formulation=f) for f in ("psi", "phi"))
    cols = [0, 1, 3, 4, 6, 7, 8]
    assert np.all(np.max(np.abs(a.y - b.y), axis=0)[cols] < 1e-8 * np.max(np.abs(a.y), axis=0)[cols])


# ------------------------------------------------------------ azimuth damping
def _gyrocompass(azimuth, eps_E=EPS, hours=96.0):
    lat = math.radians(30.5)
    nav = Navigation((DampingPhase(0.0, "external", azimuth),))
    imu = ImuErrors("g", gyro=SensorErrors(bias=[eps_E, 0.0, 0.0]))
    return Scenario("x", imus=(imu,), latitude=lat, duration=hours * 3600.0, navigation=nav, log=VelocityLog("l"))


def test_azimuth_damping_gives_the_gyrocompass_heading_error():
    """Steady state with the azimuth damped (rinscov.damping, exact): zero
    velocity and north difference force phi_E = phi_N = 0 and, for an east
    drift eps_E, phi_U = -eps_E / (W cos L), the classic gyrocompass error;
    the position error then settles.  Without azimuth damping the same drift
    drives the undamped Earth-rate (24 h) oscillation of the position (8.4 km
    peak to peak over the last day measured; 0.43 m with it)."""
    t = np.arange(0.0, 96 * 3600.0 + 1.0, 3600.0)
    sc = _gyrocompass("damped")
    want = -EPS / (earth.OMEGA_IE * math.cos(sc.latitude))
    on = propagate_scenario(sc, times=t, covariance=False)
    off = propagate_scenario(_gyrocompass("undamped"), times=t, covariance=False)
    assert on.y[-1, 8] == pytest.approx(want, rel=0.01)
    ring_on, ring_off = np.ptp(on.y[-25:, :2], axis=0), np.ptp(off.y[-25:, :2], axis=0)
    assert np.all(ring_off > 1000.0) and np.all(ring_on < 1e-3 * ring_off)
    tr = simulate(config_from_scenario(sc, sample_rate=10.0, noise=False, output_interval=3600.0))
    assert tr.attitude_error[-1, 2] == pytest.approx(want, rel=0.01)


def test_azimuth_damping_damps_the_earth_rate_mode():
    """The Earth-rate pair (one sidereal day), undamped in the external loop,
    becomes a damped pair with the azimuth damped: for tau_a = 4 h at 30.5
    deg the measured mode is zeta 0.49, 26.6 h, time constant 7.6 h (the
    quasi-static first-order decay rate 1 / tau_a is of the same order)."""
    def earth_pair(azimuth):
        ev = np.linalg.eigvals(ErrorModel(_gyrocompass(azimuth)).F_nav(0.0))
        return ev[(ev.imag > 1e-5) & (ev.imag < 2e-4)]
    off, on = earth_pair("undamped"), earth_pair("damped")
    assert len(off) == 1 and abs(off[0].imag - earth.OMEGA_IE) < 1e-9 and abs(off[0].real) < 1e-15
    assert len(on) == 1 and on[0].real < 0
    tau = -1.0 / on[0].real
    assert 4 * 3600.0 < tau < 12 * 3600.0


def test_azimuth_damping_needs_an_external_phase():
    with pytest.raises(DampingError) as e:
        DampingPhase(0.0, "internal", "damped")
    assert e.value.key == "azimuth"


@pytest.mark.parametrize("name", ["paper_6pos_imu1", pytest.param("sailing_6pos_imu1", marks=pytest.mark.slow)])
def test_azimuth_damped_linear_model_matches_truth(name):
    """EM log (built-in), external from 0, the azimuth damped from 1 h, 8 h;
    measured 5 cm at rest, 0.9 m of 1300 m under way."""
    sc = replace(load(model("scenarios", name + ".toml")), log=load(model("aids", "em_log.toml")),
                 navigation=Navigation((DampingPhase(0.0, "external"), DampingPhase(3600.0, "external", "damped"))),
                 duration=8 * 3600.0)
    t, lin = _matches_truth(sc)
    free = propagate_scenario(replace(sc, navigation=Navigation((DampingPhase(0.0, "external"),))), times=t,
                              covariance=False)
    assert np.max(np.abs(free.y[:, 8] - lin.y[:, 8])) > 1.0 * ARCSEC       # the azimuth loop acts


def test_log_only_input_matrix_is_the_log_columns_of_the_full_one():
    """``B(t, imus=False)`` (used by the nested noise quadrature when only
    the current drives sensor states) is the full B's log columns and zero
    elsewhere, under way with the IMUs rotating."""
    sc = load(model("scenarios", "ship_joint_em_log.toml"))
    m = ErrorModel(sc)
    t = np.linspace(0.0, 3600.0, 97)
    full, lo = m.B(t), m.B(t, imus=False)
    c = m.log_columns
    assert len(c) == 9 and np.any(full[..., c] != 0.0)
    assert np.array_equal(lo[..., c], full[..., c])
    rest = np.setdiff1d(np.arange(m.n_sensor), c)
    assert not np.any(lo[..., rest]) and np.any(full[..., rest])


@pytest.mark.parametrize("name", ["ship_joint_undamped", "ship_joint_internal", "ship_joint_em_log",
                                  "ship_joint_lever_arms", "submarine_joint_dvl"])
def test_builtin_marine_scenarios_match_truth(name):
    """Every built-in marine scenario, 2 h at 100 Hz, deterministic errors
    (the issue's rule); the 72 h runs are scripts/bench_truth.py --linear
    --only 'ship_*' (0.43 m of 5.3 km, 0.021 arcsec measured).  The
    submarine's DVL is a Kalman measurement, which the truth does not run:
    compared unaided."""
    sc = load(model("scenarios", name + ".toml"))
    sc = replace(sc, duration=2 * 3600.0, aiding=None)
    _, lin = _matches_truth(sc)
    assert np.max(np.abs(lin.y[:, :2])) > 20.0


def test_the_reports_ship_truth_rate_holds_against_100_hz():
    """The paper report's ship truth runs (rinscov.report.ship: 25 Hz,
    three-sample) against 100 Hz two-sample, 6 h of the EM-log damped ship
    in its seaway: within 1 cm and 1e-3 arcsec (1.6 mm and 1.3e-4 arcsec
    measured; 1.1 cm over 72 h).  The check can fail: at 10 Hz two-sample
    the same run is 0.84 m off, more than ten times the bound."""
    from rinscov.report import ship
    sc = replace(load(model("scenarios", "ship_joint_em_log.toml")), aiding=None)

    def run(rate, algorithm):
        return simulate(config_from_scenario(sc, sample_rate=rate, noise=False, duration=6 * 3600.0,
                                             algorithm=algorithm)).states
    ref = run(100.0, "two-sample")
    d = np.abs(run(ship.TRUTH_RATE_HZ, ship.TRUTH_ALGORITHM) - ref)
    assert np.max(d[:, :3]) < 0.01 and np.max(d[:, 6:9]) < 1e-3 * ARCSEC
    coarse = np.abs(run(10.0, "two-sample") - ref)
    assert np.max(coarse[:, :3]) > 10 * 0.01


def test_a_shorter_run_drops_the_phases_it_never_reaches():
    """ship_joint_switching is EM-log damped up to 24 h like ship_joint_em_log
    (the other designs unused until then): run for 1 h, both models give
    the same errors for the two files; a run to 25 h keeps two phases."""
    sw = load(model("scenarios", "ship_joint_switching.toml"))
    em = load(model("scenarios", "ship_joint_em_log.toml"))
    assert sw.navigation.modes == ("external", "undamped", "external", "internal")
    assert with_duration(sw, 25 * 3600.0).navigation.modes == ("external", "undamped")
    with pytest.raises(RinscovError, match="phase"):         # the file itself may not do it
        replace(sw, duration=3600.0)
    t = np.arange(0.0, 3600.0 + 1e-9, 600.0)
    a = propagate_scenario(with_duration(sw, 3600.0), times=t, covariance=False).y
    b = propagate_scenario(with_duration(em, 3600.0), times=t, covariance=False).y
    assert np.array_equal(a, b) and np.max(np.abs(a[:, :2])) > 10.0
    ta = simulate(config_from_scenario(sw, sample_rate=10.0, noise=False, duration=3600.0)).states
    tb = simulate(config_from_scenario(em, sample_rate=10.0, noise=False, duration=3600.0)).states
    assert np.array_equal(ta, tb)
