"""The moving fast path (cycle maps interpolated in the cycle index) against
the exact step path, on the built-in ships and a noisy-sensor variant."""
from dataclasses import replace

import numpy as np
import pytest

from rinscov import earth
from rinscov import io as modelfiles
from rinscov.linear import propagate
from rinscov.linear.errormodel import ErrorModel, common_period
from rinscov.linear.propagate import PropagationError, UpdateEvent, propagate_scenario

SCENARIOS = "models/scenarios"
# 3 h = 18 cycles of 600 s (more than the 16 the path needs), then a stepped
# tail of 100 s; outputs inside cycles (the ripple) and on cycle ends
TIMES = np.array([0.0, 137.0, 600.0, 3600.0, 7777.5, 10800.0, 10900.0])


def relerr(a, b):
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def ship(name, duration=10900.0):
    return replace(modelfiles.load(f"{SCENARIOS}/{name}.toml"), duration=duration)


def noisy(imu):
    """Bias instability (Gauss-Markov states) and random walks: sensor noise
    driving sensor states, the hardest noise terms to discretise."""
    g = replace(imu.gyro, bias_instability=np.full(3, 3e-4 * earth.DEG_PER_H), correlation_time=1800.0,
                random_walk=np.full(3, 1e-5 * earth.DEG_PER_H / 60.0))
    a = replace(imu.accel, bias_instability=np.full(3, 2e-6 * earth.G0), correlation_time=3600.0,
                random_walk=np.full(3, 1e-8))
    return replace(imu, gyro=g, accel=a)


def both(sc, times=TIMES, **kw):
    rs = propagate_scenario(sc, times=times, method="steps", **kw)
    rf = propagate_scenario(sc, times=times, method="fast", **kw)
    assert rs.method == "steps" and rf.method == "fast"
    return rs, rf


@pytest.mark.parametrize("name", ["ship_joint_undamped"] + [
    pytest.param(n, marks=pytest.mark.slow)
    for n in ("ship_joint_internal", "ship_joint_em_log", "ship_joint_lever_arms", "submarine_joint_dvl")])
def test_moving_fast_path_equals_step_by_step(name):
    """Every built-in moving scenario: deterministic trajectory and full
    covariance at every output equal the step path's to 1e-9 relative (the
    step path itself is converged to ~2e-10 at its 1 s step)."""
    sc = ship(name)
    assert ErrorModel(sc).cycle == 600.0
    rs, rf = both(sc)
    assert relerr(rf.x, rs.x) < 1e-9
    for i in range(1, len(TIMES)):
        assert relerr(rf.P[i], rs.P[i]) < 1e-9, TIMES[i]


@pytest.mark.slow
def test_sensor_noise_states_on_the_moving_path():
    """Gauss-Markov and random-walk sensor states (noise into sensor states,
    Q with all blocks) on the joint ship."""
    sc = ship("ship_joint_undamped")
    sc = replace(sc, imus=tuple(noisy(i) for i in sc.imus))
    rs, rf = both(sc)
    assert relerr(rf.x, rs.x) < 1e-9
    assert relerr(rf.P[-1], rs.P[-1]) < 1e-9 and relerr(rf.P[3], rs.P[3]) < 1e-9


def test_updates_inside_cycles_on_the_moving_path():
    """Update events at in-cycle offsets (one only in its own cycle) run once,
    at their time, and both paths agree after them."""
    calls = []

    def fix(t, x, P):
        calls.append(t)
        x, P = x.copy(), P.copy()
        x[6:9] = 0.0
        P[6:9, :] = 0.0
        P[:, 6:9] = 0.0
        return x, P
    ev = [UpdateEvent(1234.5, fix, "fix"), UpdateEvent(5000.0, fix, "fix")]
    sc = ship("ship_joint_undamped")
    rs, rf = both(sc, updates=ev)
    assert calls == [1234.5, 5000.0] * 2
    assert relerr(rf.x, rs.x) < 1e-9 and relerr(rf.P[-1], rs.P[-1]) < 1e-9


def test_a_rocking_ship_at_rest():
    """Sea-state motion without way: the cycle maps do not change at all (the
    interpolant is exact) and the path still equals the step path."""
    sc = ship("ship_joint_undamped")
    sc = replace(sc, vehicle=replace(sc.vehicle, speed=0.0))
    assert not ErrorModel(sc).periodic and ErrorModel(sc).cycle == 600.0
    rs, rf = both(sc)
    assert relerr(rf.x, rs.x) < 1e-9 and relerr(rf.P[-1], rs.P[-1]) < 1e-9


def test_when_the_path_does_not_apply(monkeypatch):
    """Incommensurate periods: no cycle, auto steps and fast is refused; too
    few cycles, or an interpolation check that fails: auto steps, fast is
    refused with the reason."""
    assert common_period([600.0, 20.0, 8.0, 10.0]) == 600.0
    assert common_period([60.0, 25.0]) == 300.0
    assert common_period([600.0, 7.0 * np.pi]) is None
    sc = ship("ship_joint_undamped")
    odd = replace(sc, vehicle=replace(sc.vehicle, roll_period=7.0 * np.pi))
    assert ErrorModel(odd).cycle is None
    t = np.array([0.0, 600.0])
    assert propagate_scenario(odd, times=t).method == "steps"
    with pytest.raises(PropagationError, match="repeats"):
        propagate_scenario(odd, times=t, method="fast")
    short = np.array([0.0, 3000.0])            # 5 cycles: no gain
    assert propagate_scenario(sc, times=short).method == "steps"
    with pytest.raises(PropagationError, match="does not apply"):
        propagate_scenario(sc, times=short, method="fast")
    monkeypatch.setattr(propagate, "CYCLIC_TOL", 0.0)      # no interpolant passes the check
    assert propagate_scenario(sc, times=TIMES, covariance=False).method == "steps"


def test_cycle_maps_kept_for_the_same_model():
    """A second run of the same model (a Kalman analysis's unaided run)
    reuses the fitted cycle maps: the same numbers bit for bit, and a changed
    noise density is a different model (no reuse)."""
    propagate._CYCLE_MAPS.clear()
    sc = ship("ship_joint_undamped")
    first = propagate_scenario(sc, times=TIMES, method="fast")
    assert len(propagate._CYCLE_MAPS) == 1
    again = propagate_scenario(sc, times=TIMES, method="fast")
    assert len(propagate._CYCLE_MAPS) == 1
    assert np.array_equal(first.x, again.x) and np.array_equal(first.P, again.P)
    imu = sc.imus[0]
    louder = replace(sc, imus=(replace(imu, gyro=replace(imu.gyro, white=2.0 * imu.gyro.white)),) + sc.imus[1:])
    other = propagate_scenario(louder, times=TIMES, method="fast")
    assert len(propagate._CYCLE_MAPS) == 2
    assert other.P[-1, 0, 0] > first.P[-1, 0, 0]


@pytest.mark.slow
def test_damping_mode_switches_on_the_moving_path():
    """A damping timeline on the ship (undamped, internally damped from
    4.5 h, undamped again from 8 h 100 s, inside a cycle, as when
    manoeuvring): the stretches between switches are fitted on their own,
    the cycle with the switch inside is stepped, and the run equals the step
    path (switch transients included)."""
    from rinscov.damping import DampingPhase
    sc = ship("ship_joint_internal", duration=12 * 3600.0)
    phases = (DampingPhase(0.0, "undamped"), DampingPhase(4.5 * 3600.0, "internal"),
              DampingPhase(8 * 3600.0 + 100.0, "undamped"))
    sc = replace(sc, navigation=replace(sc.navigation, phases=phases))
    model = ErrorModel(sc)
    assert not model.periodic and model.cycle == 600.0
    assert propagate._stretches(model, 600.0, 72) == [(0, 27, False), (27, 48, False), (48, 49, True),
                                                       (49, 72, False)]
    t = np.array([0.0, 137.0, 4.5 * 3600.0, 8 * 3600.0 + 100.0, 9 * 3600.0 + 77.0, 12 * 3600.0])
    rs, rf = both(sc, times=t)
    assert relerr(rf.x, rs.x) < 1e-9
    for i in range(1, len(t)):
        assert relerr(rf.P[i], rs.P[i]) < 1e-9, t[i]
    free = propagate_scenario(replace(sc, navigation=replace(sc.navigation, phases=phases[:1])), times=t,
                              covariance=False)          # undamped throughout
    assert np.max(np.abs(free.y[:, :2] - rf.y[:, :2])) > 10.0      # the switches change the answer
