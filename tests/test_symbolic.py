"""Symbolic integrals: the paper's printed results (eqs. 12-22) recomputed
from the scheme files, and the symbolic tables against the numeric closed
form."""
import math

import numpy as np
import pytest
import sympy as sp

from rinscov import modulation as md
from rinscov import symbolic as sy
from rinscov.earth import DEG
from rinscov.io import load
from rinscov.schemes import Rotate, Scheme, SchemeError, Stop

from conftest import model

PAPER_SCHEMES = tuple(load(model("schemes", f + ".toml")) for f in ("continuous", "six_position", "joint_six_position"))


@pytest.fixture(scope="module")
def equations():
    return {eq: (desc, c, p) for eq, desc, c, p in sy.paper_equations(*PAPER_SCHEMES)}


def _check(equations, eq):
    desc, computed, printed = equations[eq]
    assert sp.simplify(computed - printed) == sp.zeros(3, 1), (eq, desc, computed, printed)


def test_equation_list_is_ordered():
    assert [e[0] for e in sy.paper_equations(*PAPER_SCHEMES)] == [12, 13, 16, 17, 18, 21, 22]


def test_eq12_strapdown(equations):
    """Eq. 12: strapdown over 2 pi / omega: eps * 2 pi / omega on every axis."""
    _check(equations, 12)


def test_eq13_continuous_rotation(equations):
    """Eq. 13: continuous rotation about z: [0, 0, 2 pi eps_z / omega]."""
    _check(equations, 13)


def test_eq16_six_position_stops(equations):
    """Eq. 16: the six stops of the 6-position scheme: [0, 0, 6 Ts eps_z]."""
    _check(equations, 16)


def test_eq17_six_position_rotations(equations):
    """Eq. 17: its rotations (720 deg in all): [0, 0, 4 pi eps_z / omega]."""
    _check(equations, 17)


def test_eq18_six_position_coupling(equations):
    """Eq. 18: rotation coupling of dK + dA: [0, 0, 4 pi k33^-]."""
    _check(equations, 18)
    assert equations[18][1][2].free_symbols == {sp.Symbol("k33_minus", real=True)}


def test_eq21_joint_imu1(equations):
    """Eq. 21: joint scheme, paper split, IMU 1: [0, 0, 5 Ts eps_z]."""
    _check(equations, 21)


def test_eq22_joint_imu2(equations):
    """Eq. 22: joint scheme, paper split, IMU 2: [0, 0, 5 Ts eps_z]."""
    _check(equations, 22)


def test_a_wrong_printed_result_is_caught(equations):
    desc, computed, _ = equations[17]
    wrong = sp.Matrix([0, 0, 2 * sp.pi * sy.error_symbol("gyro_bias_z") / sy.OMEGA])
    assert sp.simplify(computed - wrong) != sp.zeros(3, 1)


def test_four_position_dwell_symbolically():
    """Section 2.2: solving the horizontal bias integral for Ts2 gives
    Ts2 = Ts1 + 2/omega (the numeric derivation is in test_dwell.py)."""
    table = sy.symbolic_table(load(model("schemes", "four_position.toml")))
    Ts1, Ts2 = sp.Symbol("Ts1", positive=True), sp.Symbol("Ts2", positive=True)
    ex = sy.error_symbol("gyro_bias_x")
    sol = sp.solve(table["gyro_bias_x"][0] / ex, Ts2)
    assert len(sol) == 1 and sp.simplify(sol[0] - (Ts1 + 2 / sy.OMEGA)) == 0


@pytest.mark.parametrize("name", ["six_position", "four_position", "eight_position",
                                  "continuous_reversing", "dual_axis_16"])
def test_symbolic_table_matches_numeric_closed_form(name):
    """Substituting the file's numbers into the symbolic table gives the
    numeric integrals (bias in rest mode, gyro terms in coupling mode)."""
    s = load(model("schemes", f"{name}.toml"))
    table = sy.symbolic_table(s)
    rate = next(seg.rate for seg in s.segments if isinstance(seg, Rotate))
    subs = {sy.OMEGA: rate}
    for seg in s.segments:
        if isinstance(seg, Stop):
            subs[sp.Symbol(seg.symbol, positive=True) if seg.symbol else sy.T_S] = seg.duration
    rest = md.term_integrals(s)
    coup = md.term_integrals(s, mode="coupling")
    for term, vec in table.items():
        sym = sy.error_symbol(term)
        num = np.array([float(x) for x in vec.subs(subs).subs(sym, 1)])
        ref = rest[term] if "_bias_" in term else coup[term]
        np.testing.assert_allclose(num, ref, atol=1e-9, rtol=1e-12, err_msg=term)
    assert not any(k.startswith("accel_") and "_bias_" not in k for k in table)


def test_symbolize_rejects_accelerating_rotations():
    s = Scheme("acc", (Rotate("z", math.pi, 3 * DEG, accel=1 * DEG), Rotate("z", -math.pi, 3 * DEG)))
    with pytest.raises(SchemeError, match="constant-rate"):
        sy.symbolize(s)


def test_error_symbols_follow_the_paper():
    assert str(sy.error_symbol("gyro_asym_z")) == "k33_minus"
    assert str(sy.error_symbol("gyro_scale_x")) == "k11_plus"
    assert str(sy.error_symbol("gyro_mis_xy")) == "k12"
    assert str(sy.error_symbol("accel_mis_zy")) == "a32"
    assert str(sy.error_symbol("gyro_bias_z")) == "eps_z"
    assert str(sy.error_symbol("accel_bias_x")) == "nabla_x"


def test_stop_symbols_named_unnamed_and_given():
    w = 3 * DEG
    s = Scheme("mix", (Rotate("z", math.pi, w), Stop(60.0, symbol="Ta"), Rotate("z", -math.pi, w),
                       Stop(60.0), Stop(30.0)))
    segs = sy.symbolize(s)
    assert [str(x.duration) for x in segs if x.kind == "stop"] == ["Ta", "T_s1", "T_s2"]
    segs = sy.symbolize(s, stops={30.0: sy.T_S / 2})
    assert [str(x.duration) for x in segs if x.kind == "stop"] == ["Ta", "T_s", "T_s/2"]
    assert sp.simplify(sy.period(segs) - (sp.Symbol("Ta", positive=True) + 3 * sy.T_S / 2
                                          + 2 * sp.pi / sy.OMEGA)) == 0
