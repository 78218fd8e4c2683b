"""Velocity log / DVL as a Kalman measurement (``velocity_log`` aiding).

* the rows of ``ErrorModel.log_measurement_map`` against central finite
  differences of the nonlinear residual ``y = v_log_l - C_hat_bn v_hat``,
  the log reading written as in ``rinscov.aids`` with exact rotation
  matrices and the computed attitude, velocity and (psi form) local frame
  rebuilt from the perturbed state by geodesy, independent of the linear
  code; psi and phi forms, at rest and under way with yaw, pitch and roll,
  vertical channel fixed and free, ground- and water-relative logs;
* a stationary, error-free INS with a ground-relative log: the closed form of
  a constant observed n times;
* 24 h under way: DVL-aided position error far below the free-inertial one;
* psi and phi forms give the same aided covariance; a filter that ignores
  the log's errors (consider analysis) is no better than the optimal one;
* scenario files: [aiding.velocity_log] without [aids.log], bad sigma,
  interval longer than the run (errors naming file and key).
"""
import math
import os

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rinscov import earth
from rinscov import io as modelfiles
from rinscov.aids import VelocityLog
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.io.modelfiles import ModelFileError
from rinscov.io.scenariofiles import load_scenario
from rinscov.linear.errormodel import NAV_PHI, NAV_PSI, ErrorModel
from rinscov.linear.kalman import kalman_scenario, measurement_sigmas
from rinscov.scenario import (
    Aiding,
    FilterModel,
    InitialErrors,
    Measurement,
    Scenario,
    ScenarioError,
    VehicleMotion,
    VerticalChannel,
)

MODELS = "models"
H1 = 3600.0
KN = 1852.0 / 3600.0


@pytest.fixture(scope="module")
def files():
    return {k: modelfiles.load(f"{MODELS}/{p}.toml") for k, p in (
        ("imu1", "imu/paper_imu1"), ("six", "schemes/six_position"), ("dvl", "aids/dvl"),
        ("em", "aids/em_log"))}


AT_REST = VehicleMotion()
UNDER_WAY = VehicleMotion(speed=8 * KN, heading=math.radians(120.0), pitch=math.radians(2.0),
                          roll=math.radians(-3.0), yaw_amplitude=math.radians(4.0), yaw_period=31.0,
                          pitch_amplitude=math.radians(5.0), pitch_period=9.0, pitch_phase=0.4,
                          roll_amplitude=math.radians(10.0), roll_period=13.0, roll_phase=1.1)


def _enu(lat, lon):
    """Rows: east, north, up unit vectors in ECEF (C_n<-e)."""
    sL, cL, sl, cl = math.sin(lat), math.cos(lat), math.sin(lon), math.cos(lon)
    return np.array([[-sl, cl, 0.0], [-sL * cl, -sL * sl, cL], [cL * cl, cL * sl, sL]])


def _c_nb(motion, t):
    """True C_nb = Rz(-H) Rx(P) Ry(R) with scipy's rotations (not rinscov's)."""
    w = [2 * math.pi / T for T in (motion.yaw_period, motion.pitch_period, motion.roll_period)]
    H = motion.heading + motion.yaw_amplitude * math.sin(w[0] * t + motion.yaw_phase)
    P = motion.pitch + motion.pitch_amplitude * math.sin(w[1] * t + motion.pitch_phase)
    R = motion.roll + motion.roll_amplitude * math.sin(w[2] * t + motion.roll_phase)
    return Rotation.from_euler("ZXY", [-H, P, R]).as_matrix()


def _residual(model, x, t, lat, C_nb):
    """Nonlinear y = v_log_l - C_hat_bn v_hat at the state x (full vector)."""
    sc, log = model.scenario, model.scenario.log
    ix = model.index
    v = sc.vehicle.v_n
    s = x[ix["log.scale"]]
    mis = np.array([x[ix[f"log.mis_{a}"]] for a in "xyz"])
    b = np.array([x[ix[f"log.bias_{a}"]] for a in "xyz"])
    c = np.zeros(3)
    if log.has_current:
        c[:2] = [x[ix["log.current_E"]], x[ix["log.current_N"]]]
    C_lb = Rotation.from_rotvec(-mis).as_matrix()                     # I - [mis x], exactly a rotation
    v_log = (1.0 + s) * C_lb @ C_nb.T @ (v - c) + b                    # rinscov.aids
    fixed = sc.vertical.mode == "fixed"
    if model.formulation == "phi":
        att = np.array([x[ix[n]] for n in NAV_PHI[0:3]])
        dv = np.array([x[ix[n]] for n in NAV_PHI[3:6]])
        C_hat_nb = Rotation.from_rotvec(-att).as_matrix() @ C_nb       # (I - [phi x]) C_nb
        v_hat = v + dv
        if fixed:
            v_hat[2] = v[2]                                            # the aided vertical velocity
    else:
        psi = np.array([x[ix[n]] for n in NAV_PSI[0:3]])
        dv = np.array([x[ix[n]] for n in NAV_PSI[3:6]])
        dr = np.array([x[ix[n]] for n in NAV_PSI[6:9]])
        R_M, R_N = earth.radii(lat, sc.height)
        lon = sc.longitude
        dlat, dlon = dr[1] / R_M, dr[0] / (R_N * math.cos(lat))
        C_cn = _enu(lat + dlat, lon + dlon) @ _enu(lat, lon).T        # true ENU -> computed ENU
        C_hat_nb = Rotation.from_rotvec(-psi).as_matrix() @ C_cn @ C_nb   # (I - [psi x]) C_cb
        v_hat = C_cn @ v + dv                                          # in the computed frame
        if fixed:
            v_hat[2] = v[2]                                            # held to the true up velocity
    return v_log - C_hat_nb.T @ v_hat


def _step(name):
    if name.startswith(("psi", "phi")) or ".mis" in name:
        return 1e-6
    if name.startswith("dr") or name in ("dh",):
        return 10.0
    if name in ("dlat", "dlon"):
        return 1e-6
    if name == "log.scale":
        return 1e-5
    return 1e-4


def _scale(name):
    """Typical size of a state: columns are compared as y changes of that size."""
    if name.startswith(("psi", "phi")) or ".mis" in name:
        return 1e-4
    if name.startswith("dr") or name == "dh":
        return 100.0
    if name in ("dlat", "dlon"):
        return 1e-5
    if name == "log.scale":
        return 1e-3
    return 0.1


@pytest.mark.parametrize("form", ["psi", "phi"])
@pytest.mark.parametrize("motion", [AT_REST, UNDER_WAY], ids=["at-rest", "under-way"])
@pytest.mark.parametrize("vertical", ["fixed", "free"])
@pytest.mark.parametrize("logname", ["dvl", "em"])
def test_rows_against_finite_differences(files, form, motion, vertical, logname):
    sc = Scenario("fd", (files["imu1"],), scheme=files["six"], latitude=math.radians(30.5),
                  longitude=math.radians(114.3), height=-100.0, duration=H1, vehicle=motion,
                  vertical=VerticalChannel(vertical), log=files[logname],
                  aiding=Aiding((Measurement("velocity_log", 0.01, 1.0),)))
    model = ErrorModel(sc, form)
    assert "log.scale" in model.index and (("log.current_E" in model.index) == (logname == "em"))
    t = 137.3
    C_nb = _c_nb(motion, t)
    assert np.allclose(C_nb, motion.attitude(np.array([t]))[0][0], atol=1e-14)      # the same nominal
    R_M, _ = earth.radii(sc.latitude, sc.height)
    lat = sc.latitude + sc.vehicle.v_n[1] * t / R_M
    H = model.log_measurement_map(t)
    for j, name in enumerate(model.states):
        h = _step(name)
        xp, xm = np.zeros(model.n), np.zeros(model.n)
        xp[j], xm[j] = h, -h
        col = (_residual(model, xp, t, lat, C_nb) - _residual(model, xm, t, lat, C_nb)) / (2 * h)
        err = float(np.max(np.abs(col - H[:, j]))) * _scale(name)
        assert err < 1e-10, f"{name}: finite difference {col}, model {H[:, j]}"
    if motion is UNDER_WAY:
        # the rows see the attitude error (a test that cannot pass with the attitude columns left out)
        att = [model.index[n] for n in (NAV_PSI if form == "psi" else NAV_PHI)[0:3]]
        assert np.max(np.abs(H[:, att])) * 1e-4 > 1e3 * 1e-10
        if form == "psi" and vertical == "fixed":
            dr = [model.index[n] for n in NAV_PSI[6:8]]
            assert np.max(np.abs(H[:, dr])) * 100.0 > 1e3 * 1e-10      # the aided-vertical position term


def _error_free(duration, log, interval, heading=30.0, velocity=0.1):
    return Scenario("still", (ImuErrors("perfect", SensorErrors(), SensorErrors()),), latitude=math.radians(30.5),
                    duration=duration, vehicle=VehicleMotion(heading=math.radians(heading)),
                    initial=InitialErrors(velocity=velocity), log=log,
                    aiding=Aiding((Measurement("velocity_log", None, interval),)))


def test_stationary_ground_log_is_a_constant_observed_n_times():
    """Error-free strapdown INS at rest, heading 30 deg, initial velocity error
    sigma0 = 0.1 m/s per axis, a ground-relative log without errors but its
    white noise (density 0.01 m/s/sqrt(Hz)) every 2 s, no sigma given: each
    update's sigma is r = 0.01 / sqrt(2) m/s.  The east and north velocity
    errors are constants seen through the rotation C_bn (the three log rows
    together see dv_E and dv_N with unit weight), so after n updates, per axis,

        var = 1 / (1 / sigma0**2 + n / r**2)      (-> r**2 / n for sigma0 >> r / sqrt(n))

    up to the Schuler coupling dv -> dr -> gravity, which makes the measured
    error dv0 cos(w t): relative (2/3) (w_s T)**2 = 9e-4 over T = 30 s, bounded
    here by (w_s T)**2.  With that included the closed form is exact for the
    undamped Schuler oscillator (w = sqrt(g / R_N) east, sqrt(g / R_M) north),

        var(T) = cos(w T)**2 / (1 / sigma0**2 + sum_k cos(w t_k)**2 / r**2),

    up to the Foucault rotation (2 Omega sin L T = 2.2e-3 rad: no effect on
    an isotropic covariance, second order through R_M != R_N; bound
    (2 Omega sin L T)**2 = 5e-6)."""
    log = VelocityLog("white-only", measures="ground", noise=np.full(3, 0.01))
    interval, T = 2.0, 30.0
    sc = _error_free(T, log, interval)
    res = kalman_scenario(sc, times=np.array([0.0, T]), unaided=False)
    n = len(res.updates)
    assert n == 15
    r2 = 0.01**2 / interval
    assert measurement_sigmas(sc.aiding.measurements[0], ErrorModel(sc)) == pytest.approx(np.full(3, r2**0.5))
    post = res.variance_at(T, side="post")
    constant = 1.0 / (1.0 / 0.1**2 + n / r2)
    for i in (3, 4):
        assert abs(post[i] / constant - 1.0) < (sc.omega_s * T) ** 2
    hv = math.sqrt(post[3] + post[4])
    assert abs(hv / math.sqrt(2 * r2 / n) - 1.0) < (sc.omega_s * T) ** 2      # the sigma_v^2 / n limit
    R_M, R_N = earth.radii(sc.latitude, 0.0)
    g = earth.gravity(sc.latitude, 0.0)
    foucault = (2 * earth.OMEGA_IE * math.sin(sc.latitude) * T) ** 2
    for k in range(1, n + 1):
        tk = interval * np.arange(1, k + 1)
        for i, R in ((3, R_N), (4, R_M)):
            w = math.sqrt(g / R)
            want = math.cos(w * tk[-1]) ** 2 / (1.0 / 0.1**2 + np.sum(np.cos(w * tk) ** 2) / r2)
            assert abs(res.updates[k - 1].post_var[i] / want - 1.0) < foucault


@pytest.mark.slow
def test_dvl_bounds_the_position_error_under_way(files):
    """24 h, strapdown INS of IMU 1 with gyro biases of 0.01 deg/h (no
    rotation), 8 kn on 120 deg, small yaw/pitch/roll motion: free inertial
    the position error grows by kilometres; with the bottom-track DVL every
    60 s it stays far below (the DVL's own errors, scale 0.3 % and bias 2 mm/s,
    would dead-reckon to ~1.1 km in 24 h; the filter calibrates part of them
    against the INS)."""
    imu = files["imu1"]
    from dataclasses import replace
    imu = replace(imu, gyro=replace(imu.gyro, bias=np.full(3, 0.01 * earth.DEG_PER_H)))
    motion = VehicleMotion(speed=8 * KN, heading=math.radians(120.0), yaw_amplitude=math.radians(0.5),
                           yaw_period=30.0, pitch_amplitude=math.radians(0.5), pitch_period=30.0,
                           roll_amplitude=math.radians(0.5), roll_period=30.0, roll_phase=1.0)
    sc = Scenario("sub", (imu,), latitude=math.radians(30.5), height=-100.0, duration=24 * H1, vehicle=motion,
                  initial=InitialErrors(attitude=np.radians([10, 10, 60]) / 3600, velocity=0.01, position=10.0),
                  log=files["dvl"], aiding=Aiding((Measurement("velocity_log", None, 60.0),)))
    res = kalman_scenario(sc, times=np.array([0.0, 6 * H1, 24 * H1]))
    aided, free = res.horizontal_at(24 * H1), res.horizontal_at(24 * H1, "unaided")
    assert free > 5000.0
    assert aided < 0.05 * free
    assert res.horizontal_at(6 * H1) < res.horizontal_at(6 * H1, "unaided")


@pytest.mark.slow
def test_psi_and_phi_forms_agree_and_consider_ignoring_the_log(files):
    """Under way with roll, an EM log (water-relative, with current) every
    10 s: the psi and phi forms give the same aided covariance (to 1e-9 as
    for the other measurements in test_kalman.py; no initial position error,
    see there); a filter that ignores the log's errors is no better than the
    optimal one and believes itself better than it is."""
    motion = VehicleMotion(speed=8 * KN, heading=math.radians(120.0), roll_amplitude=math.radians(2.0),
                           roll_period=15.0)
    sc = Scenario("sub", (files["imu1"],), scheme=files["six"], latitude=math.radians(30.5), duration=1800.0,
                  vehicle=motion, initial=InitialErrors(attitude=1e-4, velocity=0.05),
                  log=files["em"], aiding=Aiding((Measurement("velocity_log", 0.02, 10.0),)))
    t = np.array([0.0, 600.0, 1800.0])
    a = kalman_scenario(sc, times=t, unaided=False, formulation="psi")
    b = kalman_scenario(sc, times=t, unaided=False, formulation="phi")
    assert len(a.updates) == 180
    for i in np.flatnonzero(np.max(b.var, axis=0) > 0):
        assert np.max(np.abs(a.var[:, i] - b.var[:, i])) < 1e-9 * np.max(b.var[:, i]), i
    ign = Aiding(sc.aiding.measurements, FilterModel(ignores=("log",)))
    c = kalman_scenario(sc, ign, times=t, unaided=False)
    assert c.consider
    assert np.all(c.var[-1] >= a.var[-1] * (1 - 1e-9))                # no better than optimal
    # the filter believes itself better than it is: it takes the log as perfect but for its noise
    assert c.horizontal_at(1800.0, "filter") < c.horizontal_at(1800.0)
    assert c.variance_at(1800.0)[4] > 2 * a.variance_at(1800.0)[4]    # the current it ignores


def test_velocity_log_needs_a_log(files):
    with pytest.raises(ScenarioError, match="velocity log"):
        Scenario("x", (files["imu1"],), duration=H1, aiding=Aiding((Measurement("velocity_log", 0.01, 1.0),)))
    with pytest.raises(ScenarioError, match="sigma"):
        Measurement("position", None, 1.0)
    with pytest.raises(ScenarioError, match="positive"):
        Measurement("velocity_log", -0.01, 1.0)
    with pytest.raises(ScenarioError, match="after the end of the run"):
        Scenario("x", (files["imu1"],), duration=H1, log=files["dvl"],
                 aiding=Aiding((Measurement("velocity_log", 0.01, 2 * H1),)))


_SC = """[scenario]
name = "s"
imu = "{imu}"
scheme = "{scheme}"
latitude = "30 deg"
duration = "6 h"
"""
_LOG = '[aids.log]\nfile = "{log}"\n'


@pytest.mark.parametrize("extra,key", [
    ('[aiding.velocity_log]\ninterval = "1 s"\n', r": aiding\.velocity_log: .*\[aids\.log\]"),
    (_LOG + '[aiding.velocity_log]\ninterval = "1 s"\nsigma = "-0.01 m/s"\n', r": aiding\.velocity_log\.sigma: "),
    (_LOG + '[aiding.velocity_log]\ninterval = "1 s"\nsigma = "0.01 m"\n', r": aiding\.velocity_log\.sigma: "),
    (_LOG + '[aiding.velocity_log]\ninterval = "7 h"\n', r": aiding\.velocity_log\.interval: .*after the end"),
    (_LOG + '[aiding.velocity_log]\ninterval = "1 s"\nstart = "8 h"\n', r": aiding\.velocity_log\.start: "),
    (_LOG + '[aiding.velocity_log]\nsigma = "0.01 m/s"\n', r": aiding\.velocity_log: missing key\(s\) interval"),
    (_LOG + '[aiding.filter]\nignores = ["gyro_log"]\n[aiding.velocity_log]\ninterval = "1 s"\n',
     r": aiding\.filter\.ignores: "),
])
def test_bad_velocity_log_tables(tmp_path, extra, key):
    m = os.path.abspath(MODELS)
    text = _SC.format(imu=f"{m}/imu/paper_imu1.toml", scheme=f"{m}/schemes/six_position.toml") + extra.format(
        log=f"{m}/aids/dvl.toml")
    p = tmp_path / "s.toml"
    p.write_text(text)
    with pytest.raises(ModelFileError, match=key) as e:
        load_scenario(str(p))
    assert str(p) in str(e.value)


def test_sigma_from_a_log_without_noise_is_refused(tmp_path):
    m = os.path.abspath(MODELS)
    quiet = tmp_path / "quiet.toml"
    quiet.write_text('[log]\nname = "q"\nmeasures = "ground"\nscale = "0.3 %"\n')
    p = tmp_path / "s.toml"
    p.write_text(_SC.format(imu=f"{m}/imu/paper_imu1.toml", scheme=f"{m}/schemes/six_position.toml")
                 + _LOG.format(log=str(quiet)) + '[aiding.velocity_log]\ninterval = "1 s"\n')
    with pytest.raises(ModelFileError, match=r"aiding\.velocity_log\.sigma: .*noise"):
        load_scenario(str(p))


def test_the_builtin_submarine_scenario(files):
    sc = load_scenario(f"{MODELS}/scenarios/submarine_joint_dvl.toml")
    assert sc.log is not None and sc.log.measures == "ground" and sc.vertical.mode == "fixed"
    (m,) = sc.aiding.measurements
    assert m.kind == "velocity_log" and m.sigma is None and m.interval == 5.0
    model = ErrorModel(sc)
    assert [s for s in model.states if s.startswith("log.")] == [
        "log.scale", "log.mis_x", "log.mis_y", "log.mis_z", "log.bias_x", "log.bias_y", "log.bias_z"]
    # no external phase: the log states drive nothing
    nn = model.n_nav
    c = model.index["log.scale"] - nn
    assert np.all(model.B(np.array([0.0, 100.0, 1000.0]))[:, :, c:c + 7] == 0.0)
    assert measurement_sigmas(m, model) == pytest.approx(files["dvl"].noise / math.sqrt(5.0))
