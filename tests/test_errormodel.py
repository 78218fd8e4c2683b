"""Linear error model: structure, closed forms and the psi/phi equivalence."""
import math
from dataclasses import replace

import numpy as np
import pytest

from rinscov import earth
from rinscov import io as modelfiles
from rinscov.frames import skew
from rinscov.imu import PARAMETERS, ImuErrors, SensorErrors
from rinscov.linear.errormodel import NAV_PHI, NAV_PSI, ErrorModel, ModelError, input_matrix
from rinscov.linear.propagate import propagate_scenario
from rinscov.scenario import InitialErrors, Scenario, ScenarioError, VehicleMotion, VerticalChannel

MODELS = "models"
SIDEREAL_DAY = 2.0 * math.pi / earth.OMEGA_IE


@pytest.fixture(scope="module")
def imu1():
    return modelfiles.load(f"{MODELS}/imu/paper_imu1.toml")


@pytest.fixture(scope="module")
def six():
    return modelfiles.load(f"{MODELS}/schemes/six_position.toml")


def rel(a, b):
    """Largest deviation relative to the largest magnitude, per column."""
    scale = np.max(np.abs(b), axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    return np.max(np.abs(a - b), axis=0) / scale


WAVES = VehicleMotion(speed=10.0, heading=math.radians(40), yaw_amplitude=math.radians(2),
                      pitch_amplitude=math.radians(1), roll_amplitude=math.radians(3),
                      yaw_period=12.0, pitch_period=8.0, roll_period=10.0, roll_phase=0.5)
INITIAL = InitialErrors(attitude=[1e-5, 2e-5, 3e-5], velocity=[0.01, 0.02, 0.0], position=[10.0, 20.0, 0.0])


def test_state_names_follow_imu_parameters(imu1, six):
    m = ErrorModel(Scenario("s", (imu1,), scheme=six))
    assert m.states[:9] == NAV_PSI
    assert m.states[9:24] == tuple(f"imu1.gyro_{p}" for p in PARAMETERS)
    assert m.states[24:39] == tuple(f"imu1.accel_{p}" for p in PARAMETERS)
    assert m.n == 39 and m.index["imu1.accel_mis_zy"] == 38
    gm = replace(imu1, gyro=replace(imu1.gyro, bias_instability=np.full(3, 1e-9)))
    m2 = ErrorModel(Scenario("s", (gm,), scheme=six))
    assert m2.states[39:] == ("imu1.gyro_gm_x", "imu1.gyro_gm_y", "imu1.gyro_gm_z")
    assert ErrorModel(Scenario("s", (imu1,), scheme=six), "phi").states[:9] == NAV_PHI
    with pytest.raises(ModelError, match="formulation"):
        ErrorModel(Scenario("s", (imu1,), scheme=six), "theta")


def test_input_matrix_reproduces_sensor_error_model():
    """[I, diag x, diag |x|, M(x)] theta == SensorErrors.error(x) (paper eqs. 3, 6)."""
    rng = np.random.default_rng(3)
    mis = rng.normal(size=(3, 3)) * 1e-5
    np.fill_diagonal(mis, 0.0)
    se = SensorErrors(bias=rng.normal(size=3), scale=rng.normal(size=3), asym=rng.normal(size=3),
                      misalignment=mis)
    x = rng.normal(size=(7, 3))
    np.testing.assert_allclose(input_matrix(x) @ se.deterministic, se.error(x), rtol=1e-13, atol=1e-15)


def test_vehicle_rate_is_derivative_of_attitude():
    """C_nb' = C_nb [omega_nb_b x], central differences (error O(dt^2))."""
    t = np.array([0.3, 4.1, 7.7])
    dt = 1e-4
    C, w = WAVES.attitude(t)
    Cp, _ = WAVES.attitude(t + dt)
    Cm, _ = WAVES.attitude(t - dt)
    W = np.einsum("nji,njk->nik", C, (Cp - Cm) / (2 * dt))
    np.testing.assert_allclose(W, skew(w), atol=1e-8)


def test_gyro_input_is_derivative_of_inertial_attitude(imu1, six):
    """omega_ip_p (paper eq. 8) against finite differences of
    C_ip(t) = C_ie(t) C_en C_nb C_bp(t), at rest during a rotation."""
    sc = Scenario("s", (imu1,), scheme=six, latitude=math.radians(30), longitude=0.3)
    m = ErrorModel(sc)
    tl = m.timelines[0]
    C_en = earth.C_en(sc.latitude, sc.longitude)

    def C_ip(t):
        a = earth.OMEGA_IE * t
        C_ie = np.array([[math.cos(a), -math.sin(a), 0], [math.sin(a), math.cos(a), 0], [0, 0, 1]])
        return C_ie @ C_en @ tl.C_bp(t)
    for t in (5.0, 12.0, 75.0):
        dt = 1e-4
        W = C_ip(t).T @ (C_ip(t + dt) - C_ip(t - dt)) / (2 * dt)
        w = m.kinematics(np.array([t]))[1][0, 0]
        np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], w, atol=1e-10)
    # specific force at rest is minus gravity, rotated into p
    f_p = m.kinematics(np.array([75.0]))[2][0, 0]
    np.testing.assert_allclose(tl.C_bp(75.0) @ f_p, [0, 0, earth.gravity(sc.latitude)], rtol=1e-14)


def test_static_periods_schuler_foucault_earth():
    """Eigenvalues of the static nav block: Foucault-split Schuler pair
    w = sqrt(ws^2 + (W sin L)^2) +- W sin L with ws = sqrt(g / R)
    (Titterton & Weston 2004, sec. 12.3.5; ws <-> 84.4 min) and the Earth-rate
    mode of psi (one sidereal day).  R = sqrt(R_M R_N): the anisotropy of the
    two radii moves the pair by less than 0.2 %."""
    lat = math.radians(45)
    m = ErrorModel(Scenario("s", (ImuErrors("none"),), latitude=lat))
    ev = np.linalg.eigvals(m.F_nav(0.0))
    w = np.sort(np.unique(np.round(np.abs(ev.imag[ev.imag > 0]), 15)))
    R_M, R_N = earth.radii(lat)
    ws = math.sqrt(earth.gravity(lat) / math.sqrt(R_M * R_N))
    wf = earth.OMEGA_IE * math.sin(lat)
    assert len(w) == 3
    np.testing.assert_allclose(w[0], earth.OMEGA_IE, rtol=1e-12)            # Earth rate
    np.testing.assert_allclose(0.5 * (w[2] - w[1]), wf, rtol=2e-3)           # Foucault
    np.testing.assert_allclose(0.5 * (w[2] + w[1]), math.hypot(ws, wf), rtol=2e-3)
    schuler_min = 2 * math.pi / (0.5 * (w[2] + w[1])) / 60
    assert abs(schuler_min - 84.4) < 0.2
    assert abs(2 * math.pi / wf / 3600 - 2 * math.pi / (0.5 * (w[2] - w[1])) / 3600) < 0.1   # ~34 h


@pytest.mark.parametrize("axis", [1, 2])
def test_east_error_rate_of_constant_gyro_drift(axis):
    """Long-term east error of a constant gyro drift eps (north or up), at rest.

    Psi decouples from position (psi' = -w_ie x psi - eps): its component
    along the Earth axis u = [0, cos L, sin L] grows as -(eps . u) t and the
    rest returns to zero after each sidereal day.  Slower than Schuler the
    tilt vanishes (phi_h = 0), so dr_E = -R_N psi_N, i.e.
    dr_E(t) = R_N cos L (eps . u) t  (north drift: R_N eps_N cos^2 L;
    up drift: R_N eps_U sin L cos L).  Checked at three sidereal days,
    averaged over one Schuler period to remove that oscillation."""
    lat = math.radians(45)
    b = np.zeros(3)
    b[axis] = 0.01 * earth.DEG_PER_H
    sc = Scenario("drift", (ImuErrors("d", gyro=SensorErrors(bias=b)),), latitude=lat,
                  duration=3 * SIDEREAL_DAY + 3600)
    R_M, R_N = earth.radii(lat)
    Ts = 2 * math.pi * math.sqrt(math.sqrt(R_M * R_N) / earth.gravity(lat))
    t = 3 * SIDEREAL_DAY + np.linspace(-Ts / 2, Ts / 2, 401)
    r = propagate_scenario(sc, times=t, covariance=False)
    u = np.array([0.0, math.cos(lat), math.sin(lat)])
    pred = R_N * math.cos(lat) * (b @ u) * t
    np.testing.assert_allclose(np.mean(r.y[:, 0]), np.mean(pred), rtol=2e-3)


def test_signs_of_bias_responses():
    """Early response (t << Schuler) of single biases at rest, strapdown:
    psi' = -eps_n (a positive up-gyro bias turns psi_U negative, phi_U too),
    dv' = +nabla_n (a positive east accelerometer bias gives dv_E > 0)."""
    eps = 1e-7
    sc = Scenario("s", (ImuErrors("g", gyro=SensorErrors(bias=[0, 0, eps]),
                                  accel=SensorErrors(bias=[1e-4, 0, 0])),), latitude=0.5)
    r = propagate_scenario(sc, times=np.array([0.0, 10.0]), covariance=False)
    np.testing.assert_allclose(r.state("psi_U")[1], -eps * 10.0, rtol=1e-6)
    np.testing.assert_allclose(r.state("dv_E")[1], 1e-4 * 10.0, rtol=1e-3)
    R_N = earth.radii(0.5)[1]   # att_U = phi_U = psi_U + dr_E tan(L) / R_N
    np.testing.assert_allclose(r.y[1, 8], r.state("psi_U")[1] + r.state("dr_E")[1] * math.tan(0.5) / R_N,
                               rtol=1e-12)


def test_six_position_cycle_integrals_paper_eqs_16_18(six):
    """One 6-position cycle at the equator from rest: a horizontal gyro bias
    leaves no attitude (eqs. 16-17) and an asymmetric z scale factor leaves
    psi_U = -4 pi k- (eq. 18; the 720 deg turned per cycle).  Earth-rate
    coupling over 600 s changes these by (W T)^2 / 6 < 4e-4."""
    T = six.period
    imu = ImuErrors("x", gyro=SensorErrors(bias=[1e-8, 0, 0]))
    r = propagate_scenario(Scenario("s", (imu,), scheme=six, duration=T), times=np.array([0.0, T]),
                           covariance=False, method="steps")
    assert np.max(np.abs(r.x[1, :3])) < 1e-3 * 1e-8 * T
    k = 0.5e-6
    imu = ImuErrors("a", gyro=SensorErrors(asym=[0, 0, k]))
    r = propagate_scenario(Scenario("s", (imu,), scheme=six, duration=T), times=np.array([0.0, T]),
                           covariance=False, method="steps")
    np.testing.assert_allclose(r.state("psi_U")[1], -4 * math.pi * k, rtol=1e-3)


def test_psi_and_phi_agree_over_72_hours(imu1, six):
    """phi = psi + dtheta(dr), dv and position identical, along 72 h of a
    rotating IMU at rest (two independent linearisations; fast path)."""
    sc = Scenario("s", (imu1,), scheme=six, latitude=math.radians(30), initial=INITIAL)
    times = np.arange(0.0, 259200.0 + 1, 1800.0)
    rp = propagate_scenario(sc, times=times, covariance=False)
    rf = propagate_scenario(sc, times=times, covariance=False, formulation="phi")
    T = ErrorModel(sc).psi_to_phi(0.0)
    assert np.all(rel(rp.x[:, :9] @ T.T, rf.x[:, :9])[[0, 1, 2, 3, 4, 6, 7]] < 1e-9)
    assert np.all(rel(rp.y, rf.y)[[0, 1, 3, 4, 6, 7, 8]] < 1e-9)


@pytest.mark.parametrize("mode", ["fixed", "damped"])
def test_psi_and_phi_agree_when_moving(imu1, six, mode):
    """Sailing at 10 m/s with yaw/pitch/roll oscillation: both formulations
    keep every first-order term (radius derivatives, transport-rate
    perturbations), so they agree to the step discretisation (F frozen at
    the step midpoint: O(h^2 dF/dt) per step)."""
    sc = Scenario("s", (imu1,), scheme=six, latitude=math.radians(30), initial=INITIAL, vehicle=WAVES,
                  duration=1200.0, vertical=VerticalChannel(mode))
    times = np.array([0.0, 600.0, 1200.0])
    rp = propagate_scenario(sc, times=times, covariance=False)
    rf = propagate_scenario(sc, times=times, covariance=False, formulation="phi")
    m = ErrorModel(sc)
    xp = np.stack([m.psi_to_phi(t) @ x for t, x in zip(times, rp.x[:, :9])])
    cols = [0, 1, 2, 3, 4, 6, 7] + ([5, 8] if mode == "damped" else [])
    assert np.all(rel(xp, rf.x[:, :9])[cols] < 1e-8)
    if mode == "fixed":
        assert np.all(rf.x[:, [5, 8]] == 0.0)


def test_fixed_vertical_holds_vertical_states(imu1, six):
    sc = Scenario("s", (imu1,), scheme=six, latitude=0.4, duration=3600.0)
    r = propagate_scenario(sc, times=np.array([0.0, 3600.0]))
    assert np.all(r.x[:, [5, 8]] == 0.0)
    assert np.all(r.P[:, [5, 8], :] == 0.0)
    free = propagate_scenario(replace(sc, vertical=VerticalChannel("free")), times=np.array([0.0, 3600.0]),
                              covariance=False)
    damped = propagate_scenario(replace(sc, vertical=VerticalChannel("damped")), times=np.array([0.0, 3600.0]),
                                covariance=False)
    # the free channel diverges (gravity gradient 2 g / R), the loop keeps it small
    assert abs(free.state("dr_U")[1]) > 100 * abs(damped.state("dr_U")[1]) > 0


def test_scenario_validation(imu1, six):
    with pytest.raises(ScenarioError, match="latitude"):
        Scenario("s", (imu1,), latitude=math.radians(89.5))
    with pytest.raises(ScenarioError, match="one IMU"):
        Scenario("s", (imu1, imu1), scheme=six)
    with pytest.raises(ScenarioError, match="mode"):
        VerticalChannel("floating")
    with pytest.raises(ScenarioError, match="speed"):
        VehicleMotion(speed=-1.0)
