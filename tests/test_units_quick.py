"""The pint-free reading of simple quantities (rinscov.io.units._quick)
against pint itself: the same SI value, within 2 ulp (the rounding of a
unit conversion of a few operations, whose order pint's own releases
change: '0.0007 deg/sqrt(h)' is 2.0362174606600515e-07 rad/sqrt(s) with
pint 0.22 and 2.036217460660051e-07 with 0.25, which this parser matches
exactly), for every quantity string of the built-in model files and of
generated ones; the same refusals (a wrong dimension falls through to
pint's error)."""
import glob
import math
import os
import tomllib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rinscov.io import units

MODELS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "models")


def _strings():
    out = set()

    def walk(x):
        if isinstance(x, str):
            out.add(x)
        elif isinstance(x, list):
            for y in x:
                walk(y)
        elif isinstance(x, dict):
            for y in x.values():
                walk(y)
    for f in glob.glob(os.path.join(MODELS, "*", "*.toml")):
        with open(f, "rb") as fh:
            walk(tomllib.load(fh))
    return sorted(out)


def _pint(text):
    return float(units._registry().Quantity(units._normalise(text)).to_base_units().magnitude)


def test_every_builtin_quantity_reads_as_pint_reads_it():
    n = 0
    for text in _strings():
        for kind in units.KINDS:
            q = units._quick(units._normalise(text), kind)
            if q is None:
                continue
            n += 1
            p = _pint(text)
            assert abs(q - p) <= 2 * math.ulp(p), (text, kind, q, p)
    assert n > 80                 # the built-in files are read without pint


@pytest.mark.parametrize("kind", sorted(units.KINDS))
def test_the_examples_of_every_kind_read_without_pint(kind):
    example = units.KINDS[kind][3]
    q = units._quick(units._normalise(example), kind)
    assert q is not None and q == pytest.approx(_pint(example), rel=4.5e-16, abs=0)


@pytest.mark.parametrize("text, kind", [("3 deg/h", "arw"), ("0.01 deg/sqrt(h)", "rate"), ("10 ug", "ratio"),
                                        ("1 m", "time"), ("2 m*s", "length"), ("1 deg", "ratio")])
def test_other_dimensions_fall_through_to_pint(text, kind):
    assert units._quick(units._normalise(text), kind) is None
    with pytest.raises(units.UnitError):
        units.parse(text, kind, "f: k")


def test_units_it_does_not_know_go_to_pint():
    assert units._quick(units._normalise("3 inch"), "length") is None
    assert units.parse("3 inch", "length") == pytest.approx(0.0762, rel=1e-14)


_SIMPLE = [("deg/h", "rate"), ("deg/sqrt(h)", "arw"), ("deg/h/sqrt(h)", "rrw"), ("ug", "accel"), ("mg", "accel"),
           ("ug/sqrt(Hz)", "vrw"), ("ug/sqrt(h)", "arw_accel"), ("m/s/sqrt(Hz)", "speed_noise"), ("kn", "speed"),
           ("m/s", "speed"), ("mm", "length"), ("km", "length"), ("arcsec", "angle"), ("mrad", "angle"),
           ("deg/s**2", "angular_accel"), ("min", "time"), ("h", "time"), ("ppm", "ratio"), ("%", "ratio")]


ROUNDING = 8 * 2.0 ** -53
"""Both sides multiply the number by up to three unit factors, each a
rounded product or quotient (``ug/sqrt(h)``: 1e-6 x 9.80665 / 60), in their
own order: up to four roundings each, so they may differ by eight half-ulps
(with pint 0.22, the declared floor, 137.125 ug/sqrt(h) differs by about
4.5e-16, just over the four half-ulps this test allowed before)."""


@settings(max_examples=300, deadline=None, derandomize=True)
@given(st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False), st.sampled_from(_SIMPLE))
def test_generated_quantities_agree_with_pint(x, unit):
    text = f"{x!r} {unit[0]}"
    q = units._quick(units._normalise(text), unit[1])
    assert q is not None
    assert q == pytest.approx(_pint(text), rel=ROUNDING, abs=1e-300)


def test_the_case_that_found_the_rounding_bound():
    text = "137.125 ug/sqrt(h)"
    q = units._quick(units._normalise(text), "arw_accel")
    assert q == pytest.approx(_pint(text), rel=ROUNDING, abs=0)


@pytest.mark.parametrize("command", ["integrals", "check"])
def test_integrals_and_check_import_neither_pint_nor_scipy(command):
    """Their start-up is the import of numpy and rinscov (scripts/bench.py
    startup prints the wall time): pint (0.4 s with its registry) and scipy
    (0.35 s) stay out for the built-in files."""
    import subprocess
    import sys
    code = ("import sys, io, contextlib\n"
            "from rinscov.cli.main import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            f"    rc = main([{command!r}, {os.path.join(MODELS, 'schemes', 'six_position.toml')!r}])\n"
            "print(rc, sorted(m for m in ('pint', 'scipy') if m in sys.modules))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["0", "[]"], out
