"""g-sensitive gyro bias, accelerometer second-order (K2) and temperature terms.

Closed forms: with a constant specific force f_p (a vehicle at rest, a
mount that turns about the vertical) ``d omega_p = G f_p`` is a gyro bias
``G f_p`` and ``d f_i = k2_i f_i^2`` an accelerometer bias ``k2_i f_i^2``,
modulated by the scheme exactly as those biases; a temperature coefficient
``c`` under a warm-up ``dT = A exp(-t / tau)`` tilts a level strapdown by
``c A tau (1 - exp(-t / tau))`` over times short against the Earth rate and
the Schuler loop.  Each term is implemented twice (the linear model's input
columns, the truth's corrupted increments), and the two are checked
against these closed forms and against each other.
"""
import math
from dataclasses import replace

import numpy as np
import pytest

from rinscov.earth import DEG_PER_H, OMEGA_IE
from rinscov.imu import ImuError, ImuErrors, SensorErrors
from rinscov.io.scenariofiles import load_scenario
from rinscov.linear.budget import budget_scenario
from rinscov.linear.errormodel import ErrorModel
from rinscov.linear.propagate import propagate_scenario
from rinscov.scenario import Temperature, VehicleMotion
from rinscov.simulation import truth_of_scenario

from conftest import model

UG = 9.80665e-6
G_XZ = 0.002 * DEG_PER_H / 9.80665          # 0.002 deg/h per g
K2_X = 50 * UG / 9.80665 ** 2                # 50 ug/g^2


def _g(sc):
    return float(np.linalg.norm(ErrorModel(sc).trajectory.rates(np.zeros(1))[2][0]))


def _pair(base, terms, equivalent, truth_rate=None, hours=1.0):
    """Outputs of ``base`` with the IMU's ``terms`` and with ``equivalent``, linear (and truth)."""
    a = replace(base, imus=(replace(base.imus[0], **terms),), duration=hours * 3600.0)
    b = replace(base, imus=(replace(base.imus[0], **equivalent),), duration=hours * 3600.0)
    t = np.arange(0.0, a.duration + 1.0, 60.0)
    out = [propagate_scenario(s, times=t, covariance=False, method="steps").y for s in (a, b)]
    if truth_rate:
        out += [truth_of_scenario(s, sample_rate=truth_rate, noise=False, output_interval=60.0)["y"] for s in (a, b)]
    return out


@pytest.mark.parametrize("scheme", [None, "six_position"])
def test_g_sensitivity_is_the_bias_g_f_in_both_models(scheme):
    """Level, at rest, heading north: f_p = (0, 0, g), so G_xz gives the gyro
    x the bias ``G_xz g``; on the 6-position scheme (turns about z) f_p stays
    (0, 0, g) and the term is modulated exactly as that bias."""
    base = load_scenario(model("scenarios", "paper_6pos_imu1.toml"))
    base = replace(base, imus=(ImuErrors("zero"),), scheme=None if scheme is None else base.scheme)
    g = _g(base)
    Gm = np.zeros((3, 3))
    Gm[0, 2] = G_XZ
    ya, yb, ta, tb = _pair(base, {"gyro": SensorErrors(g_sensitivity=Gm)},
                           {"gyro": SensorErrors(bias=[G_XZ * g, 0.0, 0.0])}, truth_rate=10.0)
    big = np.max(np.abs(yb[:, :2]))
    assert big > 1.0 if scheme is None else big > 1e-3
    assert np.max(np.abs(ya - yb)) <= 1e-9 * np.max(np.abs(yb))
    assert np.max(np.abs(ta[:, :2] - tb[:, :2])) <= 1e-6 * big + 1e-9


def test_k2_is_the_bias_k2_f_squared_in_both_models():
    """Rolled 10 deg at rest (strapdown): ``f_x = g sin 10 deg`` on the
    accelerometer x (and f_z = g cos 10 deg on z): k2 gives the biases
    ``k2 f^2`` per axis."""
    base = load_scenario(model("scenarios", "paper_6pos_imu1.toml"))
    base = replace(base, imus=(ImuErrors("zero"),), scheme=None, vehicle=VehicleMotion(roll=math.radians(10.0)))
    f_b = ErrorModel(base).kinematics(np.zeros(1))[2][0, 0]
    assert abs(f_b[0]) > 1.0
    k2 = np.array([K2_X, 0.0, 0.5 * K2_X])
    ya, yb, ta, tb = _pair(base, {"accel": SensorErrors(k2=k2)}, {"accel": SensorErrors(bias=k2 * f_b ** 2)},
                           truth_rate=10.0)
    big = np.max(np.abs(yb[:, :2]))
    assert big > 1.0
    assert np.max(np.abs(ya - yb)) <= 1e-9 * big
    assert np.max(np.abs(ta[:, :2] - tb[:, :2])) <= 1e-6 * big


def test_a_warm_up_tilts_a_strapdown_in_closed_form():
    """Gyro x (east) with c per kelvin under ``dT = A exp(-t / tau)``:
    ``psi_E(t) = -c A tau (1 - exp(-t / tau))`` to within the Earth-rate and
    Schuler couplings, ``Omega t + g t^2 / R < 1e-2`` at t = 60 s (both
    models)."""
    base = load_scenario(model("scenarios", "paper_6pos_imu1.toml"))
    c = 0.001 * DEG_PER_H
    A, tau = 10.0, 60.0
    sc = replace(base, imus=(ImuErrors("warm", gyro=SensorErrors(bias_per_kelvin=[c, 0.0, 0.0])),), scheme=None,
                 temperature=Temperature(warmup_kelvin=A, warmup_time=tau), duration=120.0)
    t = np.array([0.0, 30.0, 60.0])
    lin = propagate_scenario(sc, times=t, covariance=False, method="steps").y
    tr = truth_of_scenario(sc, sample_rate=100.0, noise=False, output_interval=30.0)
    want = -c * A * tau * (1.0 - np.exp(-t[1:] / tau))
    bound = OMEGA_IE * 60.0 + 9.8 * 60.0 ** 2 / 6.37e6
    assert bound < 1e-2
    assert lin[1:, 6] == pytest.approx(want, rel=bound)
    assert tr["y"][1:3, 6] == pytest.approx(want, rel=bound)


def test_linear_model_against_truth_with_every_higher_order_term_on_the_joint_scheme():
    """g-sensitivity, K2 and a daily temperature cycle (1 h period here) on
    both IMUs of the joint scheme with the paper's IMU errors, 2 h at 10 Hz:
    the two models agree within 1 % of what the terms move."""
    sc = load_scenario(model("scenarios", "paper_joint.toml"))
    Gm = np.array([[0.0, 0.001, 0.003], [-0.002, 0.0, 0.002], [0.001, 0.0, 0.002]]) * DEG_PER_H / 9.80665
    imus = tuple(replace(i, gyro=replace(i.gyro, g_sensitivity=Gm * (1 + k), bias_per_kelvin=[2e-4 * DEG_PER_H] * 3),
                         accel=replace(i.accel, k2=[K2_X, -K2_X, 2 * K2_X], bias_per_kelvin=[2 * UG] * 3))
                 for k, i in enumerate(sc.imus))
    sc = replace(sc, imus=imus, duration=7200.0,
                 temperature=Temperature(warmup_kelvin=5.0, warmup_time=1800.0, cycle_kelvin=3.0, cycle_period=3600.0))
    plain = replace(sc, imus=load_scenario(model("scenarios", "paper_joint.toml")).imus, temperature=Temperature())
    T = truth_of_scenario(sc, sample_rate=10.0, noise=False, output_interval=60.0)
    lin = propagate_scenario(sc, times=T["t"], covariance=False, method="steps").y
    free = propagate_scenario(plain, times=T["t"], covariance=False, method="steps").y
    moved = np.max(np.hypot(lin[:, 0] - free[:, 0], lin[:, 1] - free[:, 1]))
    assert moved > 5.0
    assert np.max(np.hypot(T["y"][:, 0] - lin[:, 0], T["y"][:, 1] - lin[:, 1])) < 0.01 * moved


def test_budget_lists_the_new_sources_and_the_states_are_named():
    sc = load_scenario(model("scenarios", "paper_6pos_imu1.toml"))
    Gm = np.zeros((3, 3))
    Gm[1, 2] = G_XZ
    imu = replace(sc.imus[0], gyro=replace(sc.imus[0].gyro, g_sensitivity=Gm, bias_per_kelvin=[1e-9, 0, 0]),
                  accel=replace(sc.imus[0].accel, k2=[0, 0, K2_X]))
    sc = replace(sc, imus=(imu,), duration=86400.0, temperature=Temperature(cycle_kelvin=2.0))
    names = [n for n in ErrorModel(sc).states if any(k in n for k in ("_g_", "_k2_", "_temp_"))]
    assert names == ["imu1.gyro_g_yz", "imu1.accel_k2_z", "imu1.gyro_temp_x"]
    csv = budget_scenario(sc, times=(86400.0,)).to_csv()
    for kind in ("imu1.gyro_g", "imu1.accel_k2", "imu1.gyro_temp"):
        assert kind in csv
    # without a temperature profile a coefficient is no source
    assert "imu1.gyro_temp_x" not in ErrorModel(replace(sc, temperature=Temperature())).states


def test_files_and_their_errors(tmp_path, capsys):
    from rinscov.cli.main import main
    imu = open(model("imu", "paper_imu1.toml")).read()
    ok = tmp_path / "imu.toml"
    ok.write_text(imu.replace("[gyro]", '[gyro]\ng_sensitivity = [["0 deg/h/g", "0 deg/h/g", "0.002 deg/h/g"], '
                              '["0 deg/h/g", "0 deg/h/g", "0 deg/h/g"], ["0 deg/h/g", "0 deg/h/g", "0 deg/h/g"]]\n'
                              'bias_per_kelvin = "0.0002 deg/h"\nflicker = "0.003 deg/h"\n'
                              'flicker_band = ["10 s", "10 h"]', 1)
                  .replace("[accel]", '[accel]\nk2 = "50 ug/g**2"\nbias_per_kelvin = "2 ug"', 1))
    from rinscov.io.modelfiles import load_imu
    e = load_imu(ok)
    assert e.gyro.g_sensitivity[0, 2] == pytest.approx(G_XZ) and e.accel.k2 == pytest.approx([K2_X] * 3)
    assert e.accel.bias_per_kelvin == pytest.approx([2 * UG] * 3)
    assert e.gyro.flicker == pytest.approx([0.003 * DEG_PER_H] * 3) and e.gyro.flicker_band == (10.0, 36000.0)
    bad = {
        ('g_sensitivity = [["0.002 deg/h", "0 deg/h/g", "0 deg/h/g"], ["0 deg/h/g", "0 deg/h/g", "0 deg/h/g"], '
         '["0 deg/h/g", "0 deg/h/g", "0 deg/h/g"]]'): "gyro.g_sensitivity[0][0]: expected a g-sensitivity",
        'g_sensitivity = "0.002 deg/h/g"': "gyro.g_sensitivity: expected 3 rows of 3",
        'flicker_band = ["10 s"]': "gyro.flicker_band: expected 2 averaging times",
        'flicker_band = ["10 h", "10 s"]': "flicker_band must be two averaging times",
        'flicker = "0.003 deg/sqrt(h)"': "gyro.flicker: expected an angular rate",
    }
    for extra, want in bad.items():
        p = tmp_path / "bad.toml"
        p.write_text(imu.replace("[gyro]", "[gyro]\n" + extra, 1))
        assert main(["validate", str(p)]) == 2
        err = capsys.readouterr().err
        assert want in err and str(p) in err, err
    p = tmp_path / "bad.toml"
    p.write_text(imu.replace("[accel]", '[accel]\nk2 = "50 ug"', 1))
    assert main(["validate", str(p)]) == 2
    assert "accel.k2: expected a second-order coefficient" in capsys.readouterr().err
    with pytest.raises(ImuError, match="belongs to the gyros"):
        ImuErrors("x", accel=SensorErrors(g_sensitivity=np.eye(3) * 1e-9))
    base = open(model("scenarios", "paper_joint.toml")).read().replace('"../', '"' + model("") + '/')
    for extra, want in {'[temperature]\nwarmup_kelvin = "10 K"\n': "temperature.warmup_kelvin: expected a "
                        "temperature difference in kelvin as a number",
                        '[temperature]\nwarmup_time = "0 s"\n': "temperature.warmup_time",
                        '[temperature]\ncycle_kelvin = 500.0\n': "temperature",
                        '[temperature]\nwarmup = 1.0\n': "temperature"}.items():
        p = tmp_path / "sc.toml"
        p.write_text(base + "\n" + extra)
        assert main(["validate", str(p)]) == 2
        err = capsys.readouterr().err
        assert want in err and str(p) in err, (extra, err)
    p.write_text(base + '\n[temperature]\nwarmup_kelvin = 8.0\nwarmup_time = "2 h"\ncycle_kelvin = 1.5\n')
    assert load_scenario(p).temperature.delta([0.0])[0] == pytest.approx(8.0)


@pytest.mark.parametrize("name", ["six_position", "dual_axis_16", "four_position"])
def test_higher_order_modulation_integrals_closed_form_against_quadrature(name):
    """The closed forms of rinscov.modulation.higher (g terms through their
    accelerometer twins, K2 as a degree-3 trigonometric polynomial) against
    Gauss-Legendre quadrature of the pointwise integrand, with the vehicle
    rolled and pitched so that every specific-force component is excited."""
    from rinscov.frames import dcm_from_euler_enu
    from rinscov.io.modelfiles import load_scheme
    from rinscov.modulation.higher import HIGHER_TERMS, higher_integrals, higher_quadrature
    sc = load_scheme(model("schemes", f"{name}.toml"))
    C_nb = dcm_from_euler_enu(0.3, math.radians(8.0), math.radians(-12.0))
    a = higher_integrals(sc, lat=0.6, C_nb=C_nb)
    b = higher_quadrature(sc, lat=0.6, C_nb=C_nb)
    scale = max(float(np.max(np.abs(v))) for v in b.values())
    for t in HIGHER_TERMS:
        assert a[t] == pytest.approx(b[t], abs=1e-12 * scale), t


def test_higher_order_cycle_integrals_in_closed_form():
    """Level at rest on the 6-position scheme (turns about z): f_p = (0, 0,
    g), so ``gyro_g_xz`` is modulated like a gyro x bias (it cancels), while
    ``accel_k2_z`` sees ``g^2`` all the time: ``g^2 T`` up; ``gyro_g_zz``: ``g T``."""
    from rinscov.io.modelfiles import load_scheme
    from rinscov.modulation import vehicle_input_b
    from rinscov.modulation.higher import higher_integrals
    sc = load_scheme(model("schemes", "six_position.toml"))
    g = float(np.linalg.norm(vehicle_input_b("accel", 0.5)))
    ints = higher_integrals(sc, lat=0.5)
    T = sc.period
    assert ints["accel_k2_z"] == pytest.approx([0.0, 0.0, g * g * T], abs=1e-9 * g * g * T)
    assert ints["gyro_g_zz"] == pytest.approx([0.0, 0.0, g * T], abs=1e-9 * g * T)
    assert np.max(np.abs(ints["gyro_g_xz"])) < 1e-12 * g * T
    assert np.max(np.abs(ints["accel_k2_x"])) < 1e-12 * g * g * T


def test_the_flicker_expansion_has_a_flat_allan_deviation():
    """The sum of the Gauss-Markov terms of a flicker coefficient B has the
    Allan deviation 0.664 B (IEEE 952's floor) within 2 % over its band; the
    Allan variances here are rinscov.allan's (an independent implementation
    of the GM formula)."""
    from rinscov.allan import avar_model
    se = SensorErrors(flicker=[1.0, 2.0, 0.5], flicker_band=(10.0, 36000.0))
    terms = se.flicker_terms()
    assert 3 <= len(terms) <= 6
    tau = np.geomspace(10.0, 36000.0, 200)
    for axis, B in enumerate(se.flicker):
        adev = np.sqrt(sum(avar_model(tau, 0.0, sg[axis], T, 0.0) for T, sg in terms))
        assert np.all(np.abs(adev / (0.664 * B) - 1.0) < 0.02)


def test_the_truth_generates_flicker_with_the_flat_allan_deviation():
    """1e5 s of one gyro's data at 1 Hz, flicker band 10-500 s: the overlapping
    Allan deviation lies within three of its own relative sigmas,
    ``1 / sqrt(2 (N / tau - 1))``, of 0.664 B at every tau of the band."""
    from rinscov.allan import allan_deviation
    from rinscov.truth import TruthConfig
    from rinscov.truth.imugen import sensor_data
    B = 0.003 * DEG_PER_H
    imu = ImuErrors("fl", gyro=SensorErrors(flicker=[B, 0.0, 0.0], flicker_band=(10.0, 500.0)))
    T = 1e5
    cfg = TruthConfig(imus=(imu,), latitude=0.5, duration=T, sample_rate=1.0, output_interval=T, seed=5)
    d = sensor_data(cfg)
    b = d["measured_dtheta"][:, 0] - d["dtheta"][:, 0]
    tau, adev, _ = allan_deviation(b, 1.0)
    band = (tau >= 10.0) & (tau <= 500.0)
    rel = 1.0 / np.sqrt(2.0 * (T / tau[band] - 1.0))
    assert np.all(np.abs(adev[band] / (0.664 * B) - 1.0) < 3.0 * rel), adev[band] / (0.664 * B)
    assert np.all(d["measured_dtheta"][:, 1:] == d["dtheta"][:, 1:])      # only the axis with flicker


def test_the_linear_model_integrates_the_flicker_sum():
    """A level strapdown at rest with a flicker gyro x (east): over 60 s the
    tilt variance is that of the integral of the stationary sum, ``sum 2
    sigma_n^2 tau_n^2 (T / tau_n - 1 + exp(-T / tau_n))`` (``sigma_n^2 T^2``
    for ``T << tau_n``), within the Earth-rate and Schuler couplings (< 1e-2
    at 60 s)."""
    B = 0.003 * DEG_PER_H
    imu = ImuErrors("fl", gyro=SensorErrors(flicker=[B, 0.0, 0.0], flicker_band=(10.0, 3600.0)))
    base = load_scenario(model("scenarios", "paper_6pos_imu1.toml"))
    sc = replace(base, imus=(imu,), scheme=None, duration=60.0, initial=replace(base.initial,
                 attitude=np.zeros(3), velocity=np.zeros(3), position=np.zeros(3)))
    T = 60.0
    r = propagate_scenario(sc, times=[0.0, T])
    var = float(np.asarray(r.y_var)[-1, 6])
    want = sum(2 * sg[0] ** 2 * tau ** 2 * (T / tau - 1 + math.exp(-T / tau)) for tau, sg in imu.gyro.flicker_terms())
    assert var == pytest.approx(want, rel=1e-2)
    assert "imu1.gyro_flicker" in budget_scenario(replace(sc, duration=600.0), times=(600.0,)).to_csv()
