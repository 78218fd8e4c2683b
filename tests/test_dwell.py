"""Derived dwell times (paper section 2.2: the classic 4-position scheme)."""
import math

import pytest

from rinscov.earth import DEG
from rinscov.io import load
from rinscov.modulation import derive_dwells, term_integrals
from rinscov.schemes import Rotate, Scheme, SchemeError, Stop

from conftest import model


def test_four_position_ts2_from_file():
    """Paper section 2.2: A +180 -> C (Ts1), +90 -> D (Ts2), -180 -> B (Ts1),
    -90 -> A (Ts2).  With F(phi) = [sin phi, -cos phi], a rotation from a to b
    at rate w adds sign * (F(b) - F(a)) / w to int C_bp e_x dt (horizontal
    part), a stop at phi adds Ts [cos phi, sin phi]:
      stops     C: Ts1 [-1, 0], D: Ts2 [0, -1], B: Ts1 [0, 1], A: Ts2 [1, 0]
      rotations 0->180: [0, 2]/w, 180->270: [-1, -1]/w,
                270->90 (back): [-2, 0]/w, 90->0 (back): [1, 1]/w.
    Sum: [Ts2 - Ts1 - 2/w, Ts1 - Ts2 + 2/w] = 0, so Ts2 = Ts1 + 2/w
    = 60 + 2 / (3 deg/s in rad/s) = 60 + 120/pi = 98.19718634... s."""
    s = load(model("schemes", "four_position.toml"))
    expected = 60.0 + 2.0 / (3.0 * DEG)
    assert expected == pytest.approx(60.0 + 120.0 / math.pi, rel=1e-15)
    assert expected == pytest.approx(98.19718634, abs=1e-8)
    stops = {seg.symbol: seg.duration for seg in s.segments if isinstance(seg, Stop)}
    assert stops["Ts1"] == 60.0
    assert stops["Ts2"] == pytest.approx(expected, abs=1e-9)
    # and the derived dwell does null the horizontal bias integral
    I = term_integrals(s, terms=("gyro_bias_x", "gyro_bias_y"))
    assert max(abs(I["gyro_bias_x"][:2]).max(), abs(I["gyro_bias_y"][:2]).max()) < 1e-11


def _four(ts2=math.nan):
    w = 3 * DEG
    return Scheme("four", (Rotate("z", math.pi, w), Stop(60.0, symbol="Ts1"),
                           Rotate("z", math.pi / 2, w), Stop(ts2, symbol="Ts2"),
                           Rotate("z", -math.pi, w), Stop(60.0, symbol="Ts1"),
                           Rotate("z", -math.pi / 2, w), Stop(ts2, symbol="Ts2")))


def test_derive_dwells_direct():
    d = derive_dwells(_four(), ["gyro_bias_x@horizontal", "gyro_bias_y@horizontal"])
    assert d == {"Ts2": pytest.approx(60.0 + 120.0 / math.pi, abs=1e-9)}


def test_impossible_dwell_raises_scheme_error():
    """+90 then -90 about z with a fixed 60 s stop at B and a free stop Ts at
    A: int C_bp e_x dt = [Ts + 2/w, 60 + 2/w] can never vanish."""
    w = 3 * DEG
    s = Scheme("bad", (Rotate("z", math.pi / 2, w), Stop(60.0, label="B"),
                       Rotate("z", -math.pi / 2, w), Stop(math.nan, label="A", symbol="Ts")))
    with pytest.raises(SchemeError, match="no positive dwells Ts null"):
        derive_dwells(s, ["gyro_bias_x@horizontal"])


def test_dwells_only_for_bias_terms():
    with pytest.raises(ValueError, match="only be derived to null bias terms"):
        derive_dwells(_four(), ["gyro_scale_z"])
