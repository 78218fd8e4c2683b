"""Mounting errors of a joint schedule's IMUs: the hand-over at every fusion switch.

The navigation resolves each IMU's data into b with the nominal mounting;
IMU k's base is turned by mu_k.  While the navigation uses IMU k it sees
``d omega_b = [omega_ib_b x] mu_k`` and ``d f_b = [f_b x] mu_k``: an
attitude error mu_k more in the velocity equation (``f_n x mu``), taken on
and off at every switch.  Closed form at rest, level, heading north: at a
switch onto IMU 2 the rate of the velocity error steps by ``f_n x mu_2 = g
(-mu_N, mu_E, 0)`` (and back at the switch off), in the linear model and in
the truth, whose navigator does the hand-over with the nominal mounting.
"""
from dataclasses import replace

import numpy as np
import pytest

from rinscov.earth import ARCSEC
from rinscov.imu import ImuErrors
from rinscov.io.scenariofiles import load_scenario
from rinscov.linear.budget import budget_scenario
from rinscov.linear.errormodel import ErrorModel
from rinscov.linear.propagate import propagate_scenario
from rinscov.scenario import Scenario, ScenarioError
from rinscov.simulation import truth_of_scenario

from conftest import model

MU2 = (10 * ARCSEC, -5 * ARCSEC, 20 * ARCSEC)


def _joint(hours, errors=False, mu=MU2):
    sc = load_scenario(model("scenarios", "paper_joint.toml"))
    imus = sc.imus if errors else (ImuErrors("zero 1"), ImuErrors("zero 2"))
    return replace(sc, imus=imus, mounting=((0.0, 0.0, 0.0), mu), duration=hours * 3600.0)


def _slope_step(t, v, ts, h=5.0):
    """Slope of v (n,) just after ts minus just before, from 1 s samples (least squares over h s)."""
    def slope(a, b):
        m = (t >= a) & (t <= b)
        return np.polyfit(t[m], v[m], 1)[0]
    return slope(ts + 0.5, ts + h) - slope(ts - h, ts - 0.5)


def test_the_step_at_each_switch_is_the_closed_form_in_both_models():
    sc = _joint(0.2)
    g = float(np.linalg.norm(ErrorModel(sc).trajectory.rates(np.zeros(1))[2][0]))
    want = g * np.array([-MU2[1], MU2[0]])            # d/dt (dv_E, dv_N) steps by g (-mu_N, mu_E)
    T = truth_of_scenario(sc, sample_rate=100.0, noise=False, output_interval=1.0)
    t = T["t"]
    lin = propagate_scenario(sc, times=t, covariance=False, method="steps").y
    # the paper policy uses IMU 2 over [0, 60) s, IMU 1 over [60, 90) s, IMU 2 again from 90 s
    for ts, sign in ((60.0, -1.0), (90.0, 1.0), (150.0, -1.0)):
        for y in (T["y"], lin):
            step = np.array([_slope_step(t, y[:, 3], ts), _slope_step(t, y[:, 4], ts)])
            assert step == pytest.approx(sign * want, rel=2e-3), (ts, step, want)


@pytest.mark.slow
def test_linear_model_against_truth_with_mounting_and_imu_errors():
    """The paper's IMU errors and a 10 / -5 / 20 arcsec mounting error of
    IMU 2, 6 h at 100 Hz: within the paper scenarios' rule (1 % of the
    largest error or 10 m / 0.05 arcsec)."""
    sc = _joint(6.0, errors=True)
    T = truth_of_scenario(sc, sample_rate=100.0, noise=False, output_interval=60.0)
    lin = propagate_scenario(sc, times=T["t"], covariance=False, method="steps").y
    for i, atol in ((0, 10.0), (1, 10.0), (6, 0.05 * ARCSEC), (7, 0.05 * ARCSEC), (8, 0.05 * ARCSEC)):
        big = np.max(np.abs(T["y"][:, i]))
        assert np.max(np.abs(T["y"][:, i] - lin[:, i])) <= max(0.01 * big, atol), i


def test_short_linear_model_against_truth():
    sc = _joint(1.0, errors=True)
    T = truth_of_scenario(sc, sample_rate=10.0, noise=False, output_interval=60.0)
    lin = propagate_scenario(sc, times=T["t"], covariance=False, method="steps").y
    free = propagate_scenario(replace(sc, mounting=()), times=T["t"], covariance=False, method="steps").y
    moved = np.max(np.hypot(lin[:, 0] - free[:, 0], lin[:, 1] - free[:, 1]))
    assert moved > 20.0                                 # the mounting error matters here ...
    assert np.max(np.abs(T["y"][:, :2] - lin[:, :2])) < 0.01 * moved   # ... and both models carry it


def test_budget_lists_the_mounting_and_the_covariance_grows_with_it():
    sc = _joint(24.0, errors=True)
    b = budget_scenario(sc, times=(86400.0,))
    assert any("imu2.mounting" in str(r) for r in b.to_csv().splitlines())
    s0 = propagate_scenario(replace(sc, mounting=()), times=[86400.0]).horizontal_sigma[-1]
    s1 = propagate_scenario(sc, times=[86400.0]).horizontal_sigma[-1]
    assert s1 > s0
    assert [n for n in ErrorModel(sc).states if ".mount_" in n] == [f"imu{k}.mount_{a}" for k in (1, 2)
                                                                   for a in "xyz"]


def test_mounting_files_and_their_errors(tmp_path, capsys):
    from rinscov.cli.main import main
    base = open(model("scenarios", "paper_joint.toml")).read().replace('"../', '"' + model("") + '/')
    ok = tmp_path / "ok.toml"
    ok.write_text(base + '\n[mounting]\nimu2 = ["10 arcsec", "-5 arcsec", "20 arcsec"]\n')
    sc = load_scenario(ok)
    assert sc.mount_error(1) == pytest.approx(np.array(MU2)) and not np.any(sc.mount_error(0))
    cases = {
        '[mounting]\nimu3 = ["1 arcsec", "0 arcsec", "0 arcsec"]\n': "mounting.imu3: the scenario has 2 IMUs",
        '[mounting]\nimu2 = ["1 arcsec", "0 arcsec"]\n': "mounting.imu2: expected 3 angles",
        '[mounting]\nimu2 = ["2 deg", "0 arcsec", "0 arcsec"]\n': "mounting.imu2: scenario",
        '[mounting]\nimu2 = ["1 m", "0 arcsec", "0 arcsec"]\n': "mounting.imu2",
    }
    for extra, want in cases.items():
        p = tmp_path / "bad.toml"
        p.write_text(base + "\n" + extra)
        assert main(["validate", str(p)]) == 2
        err = capsys.readouterr().err
        assert want in err and str(p) in err, err
    single = open(model("scenarios", "paper_6pos_imu1.toml")).read().replace('"../', '"' + model("") + '/')
    p = tmp_path / "single.toml"
    p.write_text(single + '\n[mounting]\nimu1 = ["1 arcsec", "0 arcsec", "0 arcsec"]\n')
    assert main(["validate", str(p)]) == 2
    assert "a mounting error needs a joint schedule" in capsys.readouterr().err
    with pytest.raises(ScenarioError, match="joint schedule"):
        Scenario("s", imus=(ImuErrors("a"),), mounting=((1e-5, 0.0, 0.0),))


def test_the_1_sigma_square_is_quadratic_in_the_mounting_sigma():
    """The mounting states are independent of sigma e: P(e) = P(0) + e^2 P_1,
    so the tolerance section's closed form for the alignment that reaches a
    level holds: sigma at 10 arcsec from sigma at 0 and 60 arcsec (to 1e-9),
    and a propagation at the alignment it gives for a level returns that level."""
    from rinscov.report import tolerances
    joint = tolerances._load(tolerances.JOINT)
    s0, s10, s60 = (tolerances._sigma(joint, "paper", e * ARCSEC) for e in (0.0, 10.0, 60.0))
    assert s10 == pytest.approx(np.sqrt(s0 ** 2 + (10.0 / 60.0) ** 2 * (s60 ** 2 - s0 ** 2)), rel=1e-9)
    e = tolerances.alignment_for(2.0, s0, s60, 60.0)
    assert tolerances._sigma(joint, "paper", e * ARCSEC) == pytest.approx(2.0, rel=1e-9)
    assert tolerances.alignment_for(0.5 * s0, s0, s60, 60.0) is None
