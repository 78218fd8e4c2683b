"""Cross-checks of the truth simulator against other formulations.

* the harness :func:`cross_check` accepts its own truth and rejects a
  prediction 2 % off;
* pyins (python-ins, an independently written strapdown mechanisation, NED,
  forward-right-down body axes) navigating the same corrupted increments
  gives the same position errors within 0.5 % (CI: 6 h at 10 Hz; the
  benchmark runs 24 h);
* linearity: the residual ``x(2s) - 2 x(s)`` scales as ``s^2`` (ratio 4).
"""
import math

import numpy as np
import pytest

from rinscov.earth import ARCSEC, DEG, DEG_PER_H, G0
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.schemes import Rotate, Scheme, Stop
from rinscov.truth import Motion, TruthConfig, cross_check, simulate
from rinscov.truth.crosscheck import linearity

from pyins_reference import compare_with_pyins

LAT = 30.0 * DEG


def six():
    r = math.radians(3.0)
    segs = []
    for ang in (90, -180, -180, 90, 90, 90):
        segs += [Rotate("z", math.radians(ang), r), Stop(60.0)]
    return Scheme("six", tuple(segs))


def paper_imu(k=1.0):
    g = SensorErrors(bias=np.array([0.001, 0.001, 0.0006]) * DEG_PER_H, scale=2e-6, asym=5e-7,
                     misalignment=3 * ARCSEC, white=1e-7)
    a = SensorErrors(bias=10e-6 * G0, scale=20e-6, asym=5e-7, misalignment=2 * ARCSEC)
    return ImuErrors("paper", gyro=g, accel=a).scaled(k)


def test_cross_check_harness():
    cfg = TruthConfig(imus=(paper_imu(100.0),), scheme=six(), latitude=LAT, duration=3600.0, sample_rate=10.0,
                      output_interval=60.0)
    truth = simulate(cfg.replace(noise=False))
    t = truth.time[::5]
    pos = truth.position_error[::5, :2]
    att = truth.attitude_error[::5]
    same = cross_check(cfg, t, pos, att, truth=truth)
    assert same.ok and np.all(same.position_difference == 0) and "pos E" in same.table()
    off = cross_check(cfg, t, 1.02 * pos, att, truth=truth, position_atol=1e-3)
    assert not off.ok and not np.all(off.position_ok) and np.all(off.attitude_ok)
    # the harness runs the truth itself (without noise) when none is given
    again = cross_check(cfg, t, pos, att)
    assert again.ok and np.array_equal(again.truth.states, truth.states)
    with pytest.raises(ValueError, match="expected time"):
        cross_check(cfg, t, pos[:, :1], att, truth=truth)
    with pytest.raises(ValueError, match="leave the run"):
        cross_check(cfg, t + 1e4, pos, att, truth=truth)


def test_agrees_with_pyins_on_constant_biases():
    pytest.importorskip("pyins")
    imu = ImuErrors("b", gyro=SensorErrors(bias=np.array([0.01, -0.007, 0.005]) * DEG_PER_H),
                    accel=SensorErrors(bias=[1e-4, -5e-5, 2e-5]))
    cfg = TruthConfig(imus=(imu,), latitude=LAT, longitude=0.3, duration=6 * 3600.0, sample_rate=10.0,
                      output_interval=60.0, motion=Motion.rest(heading=0.5, pitch=0.02, roll=-0.03))
    cmp = compare_with_pyins(cfg)
    assert cmp.max_error > 1000.0              # km-level errors: a real test of the dynamics
    assert cmp.relative < 0.005
    with pytest.raises(ValueError, match="strapdown"):
        compare_with_pyins(cfg.replace(scheme=six()))


def test_linearisation_residual_scales_as_the_square():
    cfg = TruthConfig(imus=(paper_imu(),), scheme=six(), latitude=LAT, duration=3600.0, sample_rate=10.0,
                      output_interval=60.0)
    lin = linearity(cfg, scale=300.0)
    for i in (0, 1, 3, 4, 6, 7, 8):            # horizontal position and velocity, attitude
        assert lin.ratio[i] == pytest.approx(4.0, rel=0.05)
        assert lin.relative[i] < 0.05
    assert lin.states.shape[0] == 3
