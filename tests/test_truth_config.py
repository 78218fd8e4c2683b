"""Configuration of truth runs: bad input gives clear errors."""
import math

import numpy as np
import pytest

from rinscov.imu import ImuErrors
from rinscov.schemes import JointSchedule, Rotate, Scheme, Stop
from rinscov.truth import Motion, TruthConfig, TruthConfigError
from rinscov.truth.config import to_jsonable

Z = ImuErrors("z")


def six():
    return Scheme("s", (Rotate("z", math.pi / 2, math.radians(3.0)), Stop(60.0), Rotate("z", -math.pi / 2,
                                                                                      math.radians(3.0)), Stop(60.0)))


@pytest.mark.parametrize("kw, match", [
    (dict(imus=()), "one or more ImuErrors"),
    (dict(imus=(Z, Z)), "takes one IMU"),
    (dict(vertical="baro"), "vertical must be one of"),
    (dict(vertical="damped", vertical_time_constant=0.0), "vertical_time_constant must be a positive"),
    (dict(algorithm="four-sample"), "algorithm must be one of"),
    (dict(duration=10.005), "whole number of samples"),
    (dict(output_interval=0.015), "whole number of samples"),
    (dict(duration=10.0, output_interval=3.0), "whole number of output intervals"),
    (dict(latitude=math.radians(89.5)), "latitude"),
    (dict(sample_rate=-1.0), "positive"),
    (dict(seed=-3), "seed"),
    (dict(seed=True), "seed"),
    (dict(noise=1), "noise must be True or False"),
    (dict(quadrature_nodes=0), "quadrature_nodes"),
    (dict(motion="rest"), "motion must be a Motion"),
    (dict(scheme="six"), "scheme must be"),
    (dict(initial_attitude_error=(1.0, 2.0)), "initial_attitude_error"),
])
def test_bad_configurations(kw, match):
    base = dict(imus=(Z,), duration=10.0, sample_rate=10.0, output_interval=1.0)
    base.update(kw)
    with pytest.raises(TruthConfigError, match=match):
        TruthConfig(**base)


def test_motion_validation_and_joint_membership():
    with pytest.raises(TruthConfigError, match="speed"):
        Motion(speed=-1.0)
    with pytest.raises(TruthConfigError, match="period"):
        Motion(roll_period=0.0)
    with pytest.raises(TruthConfigError, match="85 deg"):
        Motion(pitch=1.0, pitch_amplitude=0.6)
    j = JointSchedule("j", (six(), six()), (0.0, 60.0))
    with pytest.raises(TruthConfigError, match="2 members but 1"):
        TruthConfig(imus=(Z,), scheme=j)
    cfg = TruthConfig(imus=(Z, Z), scheme=j, policy="hold", duration=10.0, sample_rate=10.0, output_interval=1.0)
    assert cfg.kind == "joint" and cfg.n_samples == 100 and cfg.output_every == 10
    d = to_jsonable(cfg)
    assert d["scheme"]["type"] == "JointSchedule" and d["imus"][0]["gyro"]["bias"] == [0.0, 0.0, 0.0]
    assert to_jsonable(float("inf")) == "inf" and to_jsonable(np.random.SeedSequence(5))["entropy"] == "5"


def test_from_scenario_reads_attributes():
    class V:
        speed, heading = 5.0, 0.3
        yaw_amplitude = pitch_amplitude = roll_amplitude = 0.0
        yaw_period = pitch_period = roll_period = 10.0
        yaw_phase = pitch_phase = roll_phase = 0.0

    class I:
        attitude, velocity, position = np.zeros(3), np.zeros(3), np.array([1.0, 2.0, 0.0])

    class S:
        imus, scheme, schedule, policy = (Z,), six(), None, "paper"
        latitude, longitude, height, duration = 0.5, 0.1, 0.0, 600.0
        vehicle, vertical, initial = V(), type("VC", (), {"mode": "fixed"})(), I()

    cfg = TruthConfig.from_scenario(S(), sample_rate=10.0, seed=3)
    assert cfg.motion.speed == 5.0 and cfg.initial_position_error == (1.0, 2.0, 0.0) and cfg.seed == 3
    S.vertical = type("VC", (), {"mode": "damped", "time_constant": 200.0, "damping": 0.5})()
    cfg = TruthConfig.from_scenario(S())
    assert (cfg.vertical, cfg.vertical_time_constant, cfg.vertical_damping) == ("damped", 200.0, 0.5)
    S.vertical = type("VC", (), {"mode": "baro"})()
    with pytest.raises(TruthConfigError, match="baro"):
        TruthConfig.from_scenario(S())
