"""Lever arms in the linear model (docs/lever_arms.md).

* the log's lever-arm columns of ``log_measurement_map`` against the body
  rate of the log's point computed independently (scipy rotations,
  differentiated numerically);
* an uncompensated IMU lever arm on a rolling, pitching ship against the
  rigid-body closed form: the navigation integrates the specific force of
  the IMU's point, so its velocity error is the velocity of that point
  relative to the reference point, minus its initial value;
* psi and phi forms agree with lever-arm states;
* scenario files: the lever-arm table, its errors, the budget rows.
"""
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rinscov import earth
from rinscov import io as modelfiles
from rinscov.frames import skew
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.io.modelfiles import ModelFileError
from rinscov.io.scenariofiles import load_scenario
from rinscov.linear.budget import budget_scenario
from rinscov.linear.errormodel import ErrorModel
from rinscov.linear.propagate import propagate_scenario
from rinscov.scenario import Aiding, LeverArms, Measurement, Scenario, ScenarioError, VehicleMotion

MODELS = "models"
KN = 1852.0 / 3600.0
SHIP = VehicleMotion(speed=15 * KN, heading=math.radians(45.0), yaw_amplitude=math.radians(1.0), yaw_period=20.0,
                     pitch_amplitude=math.radians(2.0), pitch_period=8.0, roll_amplitude=math.radians(5.0),
                     roll_period=10.0, roll_phase=math.radians(30.0))
PERFECT = ImuErrors("perfect", SensorErrors(), SensorErrors())


@pytest.fixture(scope="module")
def files():
    return {k: modelfiles.load(f"{MODELS}/{p}.toml") for k, p in (
        ("imu1", "imu/paper_imu1"), ("imu2", "imu/paper_imu2"), ("six", "schemes/six_position"),
        ("joint", "schemes/joint_six_position"), ("dvl", "aids/dvl"), ("em", "aids/em_log"))}


def _c_nb(motion, t):
    """True C_nb = Rz(-H) Rx(P) Ry(R) with scipy's rotations (not rinscov's)."""
    w = [2 * math.pi / T for T in (motion.yaw_period, motion.pitch_period, motion.roll_period)]
    H = motion.heading + motion.yaw_amplitude * math.sin(w[0] * t + motion.yaw_phase)
    P = motion.pitch + motion.pitch_amplitude * math.sin(w[1] * t + motion.pitch_phase)
    R = motion.roll + motion.roll_amplitude * math.sin(w[2] * t + motion.roll_phase)
    return Rotation.from_euler("ZXY", [-H, P, R]).as_matrix()


def _omega_nb_b(motion, t, h=1e-4):
    """omega_nb_b from C_bn dC_nb/dt (central differences, error ~h^2)."""
    dC = (_c_nb(motion, t + h) - _c_nb(motion, t - h)) / (2 * h)
    W = _c_nb(motion, t).T @ dC
    return np.array([W[2, 1], W[0, 2], W[1, 0]])


@pytest.mark.parametrize("logname", ["dvl", "em"])
def test_log_lever_arm_rows_are_the_rate_of_the_log_point(files, logname):
    arm = np.array([1.5, 40.0, -6.0])
    sc = Scenario("fd", (files["imu1"],), scheme=files["six"], latitude=math.radians(30.5), duration=3600.0,
                  vehicle=SHIP, log=files[logname], aiding=Aiding((Measurement("velocity_log", 0.01, 1.0),)),
                  lever_arms=LeverArms(log=arm, sigma=0.01))
    model = ErrorModel(sc)
    t = 137.3
    R_M, R_N = earth.radii(sc.latitude, sc.height)
    v = sc.vehicle.v_n
    lat = sc.latitude + v[1] * t / R_M
    w_en = np.array([-v[1] / R_M, v[0] / R_N, v[0] * math.tan(lat) / R_N])
    w_eb = _c_nb(SHIP, t).T @ w_en + _omega_nb_b(SHIP, t)
    H = model.log_measurement_map(t)
    cols = [model.index[f"log.lever_{a}"] for a in "xyz"]
    # y = (v_log - omega x l_hat) - C_hat_bn v_hat: a survey error dl adds omega_eb_b x dl
    assert np.max(np.abs(H[:, cols] - skew(w_eb))) < 1e-8 * np.max(np.abs(w_eb))
    assert np.max(np.abs(w_eb)) > 1e-3       # the ship's attitude rate, not the transport rate (~1e-6 rad/s)


def test_uncompensated_imu_lever_arm_is_the_velocity_of_its_point():
    """Perfect strapdown IMU at l, navigation assumes it at the reference
    point: ``dv(t) = C_nb(t) (w x l)(t) - C_nb(0) (w x l)(0)`` and ``dr(t) =
    C_nb(t) l - C_nb(0) l - t C_nb(0) (w x l)(0)`` (rigid body, ``w =
    omega_eb_b``), up to the Coriolis and Schuler feedback of the error
    itself, ~(2 Omega + w_s^2 t) t = 4e-3 relative at 20 s."""
    arm = np.array([0.6, -3.0, 1.5])
    sc = Scenario("lever", (PERFECT,), latitude=math.radians(30.5), duration=60.0, vehicle=SHIP,
                  lever_arms=LeverArms(imus=(arm,), compensated=False))
    model = ErrorModel(sc)
    assert [s for s in model.states if "lever" in s] == ["imu1.lever_x", "imu1.lever_y", "imu1.lever_z"]
    times = np.arange(1.0, 21.0)
    res = propagate_scenario(sc, times=times, covariance=False, method="steps")
    y = res.y          # (n, 9): pos E N U, vel E N U, att

    def point(t):
        C = _c_nb(SHIP, t)
        return C @ arm, C @ np.cross(_omega_nb_b(SHIP, t), arm)
    r0, v0 = point(0.0)
    want_v = np.array([point(t)[1] - v0 for t in times])
    want_r = np.array([point(t)[0] - r0 - t * v0 for t in times])
    scale_v, scale_r = np.max(np.abs(want_v[:, :2])), np.max(np.abs(want_r[:, :2]))
    assert scale_v > 0.1 and scale_r > 1.0                     # a test that a missing term cannot pass
    assert np.max(np.abs(y[:, 3:5] - want_v[:, :2])) < 4e-3 * scale_v
    assert np.max(np.abs(y[:, 0:2] - want_r[:, :2])) < 4e-3 * scale_r


def test_compensated_lever_arms_without_survey_error_change_nothing_but_the_sensed_force(files):
    sc0 = Scenario("joint", (files["imu1"], files["imu2"]), schedule=files["joint"], latitude=math.radians(30.5),
                   duration=1800.0, vehicle=SHIP)
    arms = LeverArms(imus=(np.array([0.6, -3.0, 1.5]), np.array([-0.6, -3.0, 1.5])))
    sc1 = Scenario("joint", (files["imu1"], files["imu2"]), schedule=files["joint"], latitude=math.radians(30.5),
                   duration=1800.0, vehicle=SHIP, lever_arms=arms)
    assert ErrorModel(sc1).states == ErrorModel(sc0).states      # no lever-arm error, no states
    a = propagate_scenario(sc0, times=[900.0, 1800.0], covariance=False, method="steps").y
    b = propagate_scenario(sc1, times=[900.0, 1800.0], covariance=False, method="steps").y
    # only the scale factors see the lever-arm force (ppm of ~0.3 m/s^2)
    assert 0 < np.max(np.abs(a - b)[:, 0:2]) < 1e-3 * np.max(np.abs(a[:, 0:2]))


@pytest.mark.parametrize("compensated", [True, False])
def test_psi_and_phi_agree_with_lever_arms(files, compensated):
    arms = LeverArms(imus=(np.array([0.6, -3.0, 1.5]), np.array([-0.6, -3.0, 1.5])), log=np.array([0.0, 40.0, -6.0]),
                     compensated=compensated, sigma=0.005)
    from rinscov.damping import DampingPhase, Navigation
    sc = Scenario("joint", (files["imu1"], files["imu2"]), schedule=files["joint"], latitude=math.radians(30.5),
                  duration=1800.0, vehicle=SHIP, log=files["em"], lever_arms=arms,
                  navigation=Navigation((DampingPhase(0.0, "undamped"), DampingPhase(600.0, "external"))))
    out = {}
    for form in ("psi", "phi"):
        r = propagate_scenario(sc, times=[600.0, 1200.0, 1800.0], formulation=form, method="steps")
        out[form] = (r.y, np.sqrt(r.y_var))
    for k in range(2):
        a, b = out["psi"][k], out["phi"][k]
        assert np.max(np.abs(a - b)[:, 0:2]) < 1e-7 * np.max(np.abs(a[:, 0:2]))


def _write(tmp_path, lever, extra=""):
    body = f'''[scenario]
name = "x"
imus = ["{MODELS}/imu/paper_imu1.toml", "{MODELS}/imu/paper_imu2.toml"]
schedule = "{MODELS}/schemes/joint_six_position.toml"
latitude = "30.5 deg"
duration = "1 h"
budget_times = ["1 h"]
{extra}
[vehicle]
speed = "15 kn"
heading = "45 deg"
roll_amplitude = "5 deg"
roll_period = "10 s"

[vehicle.lever_arm]
{lever}
'''
    p = tmp_path / "s.toml"
    p.write_text(body.replace(f'"{MODELS}/', f'"{__import__("os").path.abspath(MODELS)}/'))
    return str(p)


def test_a_lever_arm_table_loads(tmp_path):
    sc = load_scenario(_write(tmp_path, 'imu1 = ["0.6 m", "-3 m", "150 cm"]\nimu2 = ["-0.6 m", "-3 m", "1.5 m"]\n'
                                        'compensated = false\nsigma = "5 mm"'))
    la = sc.lever_arms
    assert np.allclose(la.imu(1), [-0.6, -3.0, 1.5]) and np.allclose(la.imu(0), [0.6, -3.0, 1.5])
    assert not la.compensated and la.sigma == pytest.approx(0.005)
    model = ErrorModel(sc)
    x0, s0 = model.initial_state(), model.initial_sigma()
    i = model.index["imu2.lever_x"]
    assert x0[i] == pytest.approx(-0.6) and s0[i] == pytest.approx(math.hypot(0.6, 0.005))


@pytest.mark.parametrize("lever,key", [
    ('imu3 = ["0 m", "0 m", "0 m"]', "vehicle.lever_arm.imu3"),
    ('imu1 = "1 m"', "vehicle.lever_arm.imu1"),
    ('imu1 = ["1 m", "2 m"]', "vehicle.lever_arm.imu1"),
    ('imu1 = ["1 deg", "2 m", "0 m"]', "vehicle.lever_arm.imu1[0]"),
    ('imu1 = ["1 km", "2 m", "0 m"]', "vehicle.lever_arm.imu1"),
    ('compensated = "no"', "vehicle.lever_arm.compensated"),
    ('sigma = "-1 mm"', "vehicle.lever_arm.sigma"),
    ('sigma = "1 deg/h"', "vehicle.lever_arm.sigma"),
    ('log = ["0 m", "40 m", "-6 m"]', "vehicle.lever_arm.log"),
    ('height = "1 m"', "vehicle.lever_arm"),
])
def test_bad_lever_arm_tables_name_the_key(tmp_path, lever, key):
    path = _write(tmp_path, lever)
    with pytest.raises(ModelFileError) as e:
        load_scenario(path)
    assert f"{path}: {key}" in str(e.value), str(e.value)


def test_lever_arms_for_more_imus_than_the_scenario_has():
    with pytest.raises(ScenarioError) as e:
        Scenario("x", (PERFECT,), lever_arms=LeverArms(imus=(np.zeros(3), np.ones(3))))
    assert e.value.key == "imu2"


def test_budget_has_lever_arm_rows(tmp_path):
    sc = load_scenario(_write(tmp_path, 'imu1 = ["0.6 m", "-3 m", "1.5 m"]\nimu2 = ["-0.6 m", "-3 m", "1.5 m"]\n'
                                        'compensated = false'))
    b = budget_scenario(sc)
    names, det, sig = b.grouped("kind")
    assert "imu1.lever_arm" in names and "imu2.lever_arm" in names
    i = names.index("imu1.lever_arm")
    assert np.max(np.abs(sig[i])) > 1.0       # metres of position error from an uncompensated arm


def test_static_fast_path_equals_the_steps_with_lever_arms(files):
    """At rest the lever-arm force is the constant Earth-rate centripetal
    ``omega_ie x (omega_ie x l)`` (5e-9 m/s^2 per m): the periodic fast path
    must carry it like every other constant input."""
    arms = LeverArms(imus=(np.array([0.6, -3.0, 1.5]), np.array([-0.6, -3.0, 1.5])), compensated=False, sigma=0.01)
    sc = Scenario("joint", (files["imu1"], files["imu2"]), schedule=files["joint"], latitude=math.radians(30.5),
                  duration=6 * 3600.0, lever_arms=arms)
    times = [3600.0, 6 * 3600.0]
    fast = propagate_scenario(sc, times=times, method="fast")
    steps = propagate_scenario(sc, times=times, method="steps")
    assert fast.method == "fast" and steps.method == "steps"
    for a, b in ((fast.x, steps.x), (fast.P, steps.P)):
        assert np.max(np.abs(a - b)) < 1e-9 * np.max(np.abs(b))
    i = steps.states.index("imu1.lever_x")
    assert np.any(steps.P[-1][:9, i] != 0)        # the lever-arm states drive the navigation


def test_compensated_lever_arms_match_the_truth():
    """The lever-arm ship with its arms compensated: what is left is the
    sensors' own errors acting on the sensed lever terms (accelerometer scale
    and misalignment on ``L l``, the log's on ``omega_eb_b x l_log``), in both
    models; 2 h at 100 Hz against the truth with the paper scenarios' rule
    (position within 1 % or 10 m, attitude within 1 % or 0.05 arcsec)."""
    from dataclasses import replace

    from test_damping import _matches_truth
    sc = load_scenario(f"{MODELS}/scenarios/ship_joint_lever_arms.toml")
    comp = replace(sc, duration=2 * 3600.0, lever_arms=replace(sc.lever_arms, compensated=True))
    bare = replace(comp, lever_arms=LeverArms())
    _, lin = _matches_truth(comp)
    ref = propagate_scenario(bare, times=lin.time, covariance=False).y
    # the residue is there (a model without it differs), and far below the uncompensated error
    assert np.max(np.abs(lin.y[:, :2] - ref[:, :2])) > 1e-3
