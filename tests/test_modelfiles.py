"""Model files: units, strict keys and clear errors."""
import math
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rinscov.earth import ARCSEC, DEG, DEG_PER_H, DEG_PER_SQRT_H, G0
from rinscov.io import ModelFileError, load
from rinscov.io.units import UnitError, parse
from rinscov.schemes import Rotate, Stop, from_psins_rows

from conftest import model


def write(tmp_path, text, name="m.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return str(p)


def test_paper_imu_values_in_si():
    """Paper section 4.1, IMU 1, converted by hand: 0.001 deg/h = 4.848e-9 rad/s,
    0.0005 deg/sqrt(h) = 1.454e-7 rad/sqrt(s), 10 ug = 9.80665e-5 m/s^2."""
    imu = load(model("imu", "paper_imu1.toml"))
    np.testing.assert_allclose(imu.gyro.bias, np.array([0.001, 0.001, 0.0006]) * math.pi / 180 / 3600)
    np.testing.assert_allclose(imu.gyro.white, np.array([0.0005, 0.0005, 0.0003]) * math.pi / 180 / 60)
    np.testing.assert_allclose(imu.accel.bias, 10e-6 * 9.80665)
    np.testing.assert_allclose(imu.accel.scale, 20e-6)
    np.testing.assert_allclose(imu.gyro.misalignment[0, 1], 3 * math.pi / 180 / 3600)
    assert imu.gyro.misalignment[1, 1] == 0.0


@pytest.mark.parametrize("text,kind,si", [
    ("0.001 deg/h", "rate", 0.001 * DEG_PER_H), ("0.0005 deg/sqrt(h)", "arw", 0.0005 * DEG_PER_SQRT_H),
    ("10 ug", "accel", 10e-6 * G0), ("3 arcsec", "angle", 3 * ARCSEC), ("2 ppm", "ratio", 2e-6),
    ("3 deg/s", "rate", 3 * DEG), ("60 s", "time", 60.0), ("1 ug/sqrt(Hz)", "vrw", 1e-6 * G0),
    ("0.0003 °/√h", "arw", 0.0003 * DEG_PER_SQRT_H), ("1.5 h", "time", 5400.0)])
def test_units(text, kind, si):
    assert parse(text, kind) == pytest.approx(si, rel=1e-14)


@pytest.mark.parametrize("text,kind,given", [
    ("0.001 deg/h", "arw", "1 / [time]"),          # deg/h where deg/sqrt(h) is expected
    ("0.0005 deg/sqrt(h)", "rate", "[time] ** 0.5"),
    ("3 arcsec", "ratio", "angle^1"),               # angle where a ratio is expected
    ("2 ppm", "angle", "dimensionless"),
    ("10 ug", "vrw", "[length] / [time] ** 2"),     # bias where a noise density is expected
    ("5 kg", "accel", "[mass]")])
def test_unit_mixups_name_expected_and_given(text, kind, given):
    with pytest.raises(UnitError, match=r"f\.toml: gyro\.x: expected .* got .*") as exc:
        parse(text, kind, "f.toml: gyro.x")
    assert given in str(exc.value)


def test_unit_error_in_file_names_file_and_key(tmp_path):
    p = write(tmp_path, """
        [imu]
        name = "x"
        [gyro]
        arw = "0.0005 deg/h"
        """)
    with pytest.raises(ModelFileError, match=r"m\.toml: gyro\.arw: expected an angle random walk"):
        load(p)


@pytest.mark.parametrize("body,match", [
    ("[scheme]\nname='s'\n[[segment]]\nstop='-5 s'\n", r"segment\[1\]\.stop: a dwell must be positive"),
    ("[scheme]\nname='s'\n[[segment]]\nstop='0 s'\n", r"segment\[1\]\.stop: a dwell must be positive"),
    ("[scheme]\nname='s'\nrate='3 deg/s'\n[[segment]]\nrotate='z'\nangle='90 deg'\n", "declared closed"),
    ("[scheme]\nname='s'\n[[segment]]\nrotate='z'\nangle='90 deg'\nrat='3 deg/s'\n", r"unknown key\(s\) rat"),
    ("[scheme]\nname='s'\nrate='3 deg/s'\n[[segment]]\nrotate='w'\nangle='90 deg'\n", "expected axis"),
    ("[scheme]\nname='s'\n[[segment]]\nstop='derive'\nsymbol='T'\n", r"no \[derive\] table"),
    ("[scheme]\nname='s'\ncolour='red'\n", r"unknown key\(s\) colour"),
    ("[scheme\nname='s'\n", "broken TOML"),
    ("[imu]\nname='i'\nasymmetry_convention='quarter'\n", "asymmetry_convention: expected one of"),
    ("[imu]\nname='i'\n[gyro]\nmisalignment=[['1 arcsec','1 arcsec','1 arcsec'],['0','0','0'],['0','0','0']]\n",
     "zero diagonal"),
    ("[scheme]\nname='s'\n[imu]\nname='i'\n", "exactly one of the tables"),
])
def test_bad_files_get_one_clear_message(tmp_path, body, match):
    with pytest.raises(ModelFileError, match=match):
        load(write(tmp_path, body))


def test_missing_file():
    with pytest.raises(ModelFileError, match="no such file"):
        load("/nonexistent/scheme.toml")


def test_full_difference_convention_is_halved(tmp_path):
    """The paper's k_minus is half the difference of the positive- and
    negative-input scale factors (section 1.1); a file in the
    full-difference convention stores twice that number."""
    half = load(write(tmp_path, "[imu]\nname='h'\n[gyro]\nasymmetry='0.5 ppm'\n", "h.toml"))
    full = load(write(tmp_path, "[imu]\nname='f'\nasymmetry_convention='full-difference'\n"
                                "[gyro]\nasymmetry='0.5 ppm'\n", "f.toml"))
    np.testing.assert_allclose(full.gyro.asym, half.gyro.asym / 2)


def test_psins_rows_match_the_hand_written_scheme(tmp_path):
    """The 6-position scheme written as PSINS rows (axis, angle, rotation
    time, dwell) equals the segment file."""
    rows = [[3, 90, 30, 60], [3, -180, 60, 60], [3, -180, 60, 60], [3, 90, 30, 60], [3, 90, 30, 60],
            [3, 90, 30, 60]]
    s = from_psins_rows(rows)
    ref = load(model("schemes", "six_position.toml"))
    assert len(s.segments) == len(ref.segments)
    for a, b in zip(s.segments, ref.segments):
        assert type(a) is type(b)
        assert a.duration == pytest.approx(b.duration, rel=1e-15)
        if isinstance(a, Rotate):
            assert (a.axis, a.angle) == (b.axis, pytest.approx(b.angle, rel=1e-15))


def test_derived_dwell_in_file():
    """Paper section 2.2: Ts2 = 98.197 s is derived, not written in the file."""
    s = load(model("schemes", "four_position.toml"))
    d = [x.duration for x in s.segments if isinstance(x, Stop) and x.symbol == "Ts2"]
    assert d[0] == d[1] == pytest.approx(60.0 + 2.0 / math.radians(3.0), rel=1e-13)
    assert round(d[0], 3) == 98.197


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-6, 1e3), st.sampled_from(["deg/h", "deg/s", "rad/s", "arcsec/s"]))
def test_rate_parsing_roundtrip(x, unit):
    factor = {"deg/h": DEG_PER_H, "deg/s": DEG, "rad/s": 1.0, "arcsec/s": ARCSEC}[unit]
    assert parse(f"{x!r} {unit}", "rate") == pytest.approx(x * factor, rel=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.text(max_size=12))
def test_garbage_never_escapes_as_another_exception(s):
    try:
        parse(s, "time", "f: k")
    except UnitError:
        pass
