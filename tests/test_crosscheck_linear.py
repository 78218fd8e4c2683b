"""The linear model against the nonlinear truth simulator (issue 4 item 5).

Two independently written computations of the same errors: the psi-angle
linear model (rinscov.linear.propagate) and the full strapdown mechanisation with
errors injected in the rotating IMU frame (rinscov.truth).  Deterministic
errors only (the paper's stated values, no noise).  Tolerance of the issue:
position within 1 % of the error or 10 m, attitude within 1 % or 0.05 arcsec.
CI runs 12 h at 10 Hz; the full 72 h at 100 Hz is `scripts/bench_truth.py
--linear`.
"""
import numpy as np
import pytest

from rinscov.earth import ARCSEC
from rinscov.io import load
from rinscov.linear.propagate import propagate_scenario
from rinscov.simulation import config_from_scenario
from rinscov.truth.crosscheck import cross_check

from conftest import model

SCENARIOS = ["paper_4pos_imu1", "paper_6pos_imu1", "paper_6pos_imu2", "paper_joint", "paper_joint_hold",
             "paper_section_2_2_4pos", "paper_section_2_2_6pos"]
HOURS = 12.0


@pytest.mark.parametrize("name", SCENARIOS)
def test_linear_model_matches_truth(name):
    sc = load(model("scenarios", name + ".toml"))
    cfg = config_from_scenario(sc, sample_rate=10.0, noise=False, duration=HOURS * 3600.0, output_interval=60.0)
    t = np.arange(0.0, cfg.duration + 1e-9, 600.0)
    lin = propagate_scenario(sc, times=t, covariance=False)
    cc = cross_check(cfg, t, lin.y[:, :2], lin.y[:, 6:9], rtol=0.01, position_atol=10.0,
                     attitude_atol=0.05 * ARCSEC)
    assert cc.ok, cc.table()
    # and the errors are large enough for the 1 % test to mean something
    assert np.max(np.abs(lin.y[:, 0])) > 100.0


def test_tilted_vehicle_at_rest_matches_truth():
    """A moored ship with a list and trim (pitch 5 deg, roll -3 deg, heading
    30 deg): the mean attitude enters both models through C_nb."""
    from dataclasses import replace

    from rinscov.earth import DEG
    sc = load(model("scenarios", "paper_6pos_imu1.toml"))
    sc = replace(sc, vehicle=replace(sc.vehicle, heading=30 * DEG, pitch=5 * DEG, roll=-3 * DEG))
    cfg = config_from_scenario(sc, sample_rate=10.0, noise=False, duration=6 * 3600.0, output_interval=60.0)
    assert cfg.motion.pitch == 5 * DEG and cfg.motion.roll == -3 * DEG
    t = np.arange(0.0, cfg.duration + 1e-9, 600.0)
    lin = propagate_scenario(sc, times=t, covariance=False)
    level = propagate_scenario(load(model("scenarios", "paper_6pos_imu1.toml")), times=t, covariance=False)
    assert np.max(np.abs(lin.y[:, :2] - level.y[:, :2])) > 10.0     # the tilt matters
    cc = cross_check(cfg, t, lin.y[:, :2], lin.y[:, 6:9], rtol=0.01, position_atol=10.0,
                     attitude_atol=0.05 * ARCSEC)
    assert cc.ok, cc.table()


@pytest.mark.parametrize("name", ["paper_6pos_imu1", "paper_joint"])
def test_damped_vertical_channel_matches_truth(name):
    """The damped depth/baro loop (time constant 100 s, zeta 0.707) in both
    models: horizontal errors as above, and the vertical position and velocity
    errors within 1 % of their largest value or 1 cm, 1 mm/s."""
    from dataclasses import replace

    from rinscov.scenario import VerticalChannel
    sc = replace(load(model("scenarios", name + ".toml")), vertical=VerticalChannel("damped", 100.0))
    cfg = config_from_scenario(sc, sample_rate=10.0, noise=False, duration=6 * 3600.0, output_interval=60.0)
    assert cfg.vertical == "damped" and cfg.vertical_time_constant == 100.0
    t = np.arange(0.0, cfg.duration + 1e-9, 600.0)
    lin = propagate_scenario(sc, times=t, covariance=False)
    cc = cross_check(cfg, t, lin.y[:, :2], lin.y[:, 6:9], rtol=0.01, position_atol=10.0,
                     attitude_atol=0.05 * ARCSEC)
    assert cc.ok, cc.table()
    from rinscov.truth.simulate import simulate
    tr = simulate(cfg)
    idx = np.searchsorted(tr.time, t)
    for truth, linear, atol in ((tr.position_error[idx, 2], lin.y[:, 2], 0.01),
                                (tr.velocity_error[idx, 2], lin.y[:, 5], 0.001)):
        assert np.max(np.abs(linear)) > 10 * atol          # the vertical error is there to compare
        assert np.max(np.abs(truth - linear)) < max(0.01 * np.max(np.abs(linear)), atol)
