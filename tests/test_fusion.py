"""Fusion selectors of the joint two-RINS schedule (paper section 3)."""
import numpy as np
import pytest

from rinscov.fusion import Selector, WeightedPolicy
from rinscov.io import load
from rinscov.schemes import FusionTable, SchemeError

from conftest import model

JOINT = model("schemes", "joint_six_position.toml")


@pytest.fixture(scope="module")
def schedule():
    return load(JOINT)


def test_one_imu_always_stopped(schedule):
    """Paper section 3.1: with a 90-degree move in Ts/2 and IMU 2 lagging by
    Ts, at every instant at least one IMU is stopped.  Checked on a 1 ms grid
    straight from the two timelines, independently of any selector."""
    sel = Selector(schedule, "hold")
    t = np.arange(0.0, 2 * schedule.period, 1e-3)
    stopped = np.stack([tl.is_stopped(t) for tl in sel.timelines])
    assert np.all(stopped.any(axis=0))
    # and the schedule really interleaves: each IMU moves somewhere
    assert not stopped[0].all() and not stopped[1].all()


def test_paper_policy_split(schedule):
    """Under eqs. 21-22: per cycle each IMU gives Ts at A and C and 3Ts/2 at
    B and D (Ts = 60 s); 12 segments alternate IMU 1 / IMU 2 (eq. 20)."""
    sel = Selector(schedule, "paper")
    Ts = 60.0
    for totals in sel.position_totals():
        assert totals == pytest.approx({"A": Ts, "B": 1.5 * Ts, "C": Ts, "D": 1.5 * Ts}, abs=1e-9)
    order = [int(np.argmax(w)) for _, _, w in sel.pieces]
    assert len(order) == 12 and all(a != b for a, b in zip(order, order[1:]))


@pytest.mark.parametrize("policy", ["paper", "hold", "latest"])
def test_selected_imu_is_stopped_on_a_fine_grid(schedule, policy):
    sel = Selector(schedule, policy)
    t = np.arange(0.0, 3 * schedule.period, 0.01) + 0.005
    k = sel.select(t)
    stopped = np.stack([tl.is_stopped(t) for tl in sel.timelines], axis=1)
    assert np.all(stopped[np.arange(len(t)), k])
    assert np.allclose(sel.weights(t).sum(axis=1), 1.0)


def test_hold_rule_switches_only_when_the_current_imu_starts_moving(schedule):
    sel = Selector(schedule, "hold")
    for _a, b, w in sel.pieces[:-1]:
        k = int(np.argmax(w))
        assert not sel.timelines[k].is_stopped(np.array([b + 1e-6]))[0]
    # the hold rule does not reproduce the paper's split (MISSION: "does not give that split")
    assert sel.position_totals()[0]["A"] != pytest.approx(60.0)


def test_table_selecting_a_rotating_imu_is_refused(schedule):
    bad = FusionTable("bad", ((0, 0.0, 600.0),))
    with pytest.raises(SchemeError, match="IMU 1 is selected .* but rotates"):
        Selector(schedule, bad)
    gap = FusionTable("gap", ((1, 0.0, 60.0), (0, 70.0, 600.0)))
    with pytest.raises(SchemeError, match="tile the cycle"):
        Selector(schedule, gap)


def test_weighted_blend_interface(schedule):
    """A blend puts weight on both IMUs where both are stopped."""
    paper = Selector(schedule, "paper")
    # IMU 1 stopped at B [30, 90) and IMU 2 at A [0, 60): blend on [30, 60)
    pieces = [(0.0, 30.0, [0.0, 1.0]), (30.0, 60.0, [0.5, 0.5])] + \
        [(a, b, w) for a, b, w in paper.pieces if a >= 60.0]
    sel = Selector(schedule, WeightedPolicy("blend", tuple(pieces)))
    assert not sel.is_selection
    np.testing.assert_allclose(sel.weights(np.array([45.0])), [[0.5, 0.5]])
    totals = sel.position_totals()
    assert totals[0]["B"] == pytest.approx(15.0 + 30.0 + 60.0)


def _crossing_schedule():
    """Two IMUs whose stops run across t = 0: rotate 90 deg (30 s), stop 100 s,
    rotate -90 deg (30 s), stop 100 s; T = 260 s; lags 20 s and 50 s."""
    import math

    from rinscov.schemes import JointSchedule, Rotate, Scheme, Stop
    s = Scheme("x", (Rotate("z", math.radians(90), math.radians(3)), Stop(100.0, "B"),
                     Rotate("z", math.radians(-90), math.radians(3)), Stop(100.0, "A")))
    return JointSchedule("crossing", (s, s), (20.0, 50.0))


def test_latest_rule_uses_the_true_start_of_stops_across_t0():
    """By hand: IMU 1 stops at A at 180 s (its cycle starts at 20 s: stop A
    from 20 + 160 = 180 s), IMU 2 at 210 s; over [0, 20) both are still at
    A, and the most recent to stop is IMU 2."""
    sel = Selector(_crossing_schedule(), "latest")
    assert sel.select(np.array([10.0]))[0] == 1
    assert sel.select(np.array([255.0]))[0] == 1
    # no switch at the cycle boundary: the first and last pieces are one stretch
    assert int(np.argmax(sel.pieces[0][2])) == int(np.argmax(sel.pieces[-1][2]))


def test_hold_rule_carries_the_held_imu_across_the_cycle_boundary():
    sel = Selector(_crossing_schedule(), "hold")
    T = sel.period
    # every switch happens when the held IMU starts to move, also at t = 0
    for _a, b, w in sel.pieces:
        k = int(np.argmax(w))
        end = b if b < T else b - T
        assert not sel.timelines[k].is_stopped(np.array([end + 1e-6]))[0] or b == T
    t = np.arange(0.0, 3 * T, 0.5) + 0.25
    k = sel.select(t)
    switches = t[1:][k[1:] != k[:-1]]
    for ts in switches:
        prev = k[np.searchsorted(t, ts) - 1]
        assert not sel.timelines[prev].is_stopped(np.array([ts]))[0]
