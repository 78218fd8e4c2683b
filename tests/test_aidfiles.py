"""Velocity-log files ([log]) and the scenario sections that use them
([navigation], [aids.log]): values in SI, strict keys, clear errors."""
import math
import os
import shutil
import textwrap

import numpy as np
import pytest

from rinscov import io as rio
from rinscov.aids import VelocityLog
from rinscov.damping import DampingPhase, ExternalDamping, InternalNetwork, Navigation
from rinscov.io import ModelFileError, builtin, kind_name, kind_of, load
from rinscov.io.aidfiles import load_log
from rinscov.io.scenariofiles import load_scenario

from conftest import MODELS, model

KN = 1852.0 / 3600.0          # m/s per knot (international nautical mile)
DEG = math.pi / 180.0
EM = model("aids", "em_log.toml")
DVL = model("aids", "dvl.toml")
IMU1 = model("imu", "paper_imu1.toml")
SIX = model("schemes", "six_position.toml")


def write(tmp_path, text, name="m.toml"):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return str(p)


def same_log(a, b):
    for f in ("name", "measures", "scale", "current_sigma", "current_time", "description"):
        assert getattr(a, f) == getattr(b, f), f
    for f in ("misalignment", "bias", "noise"):
        np.testing.assert_array_equal(getattr(a, f), getattr(b, f))


# ====================================================================== built-in logs
def test_em_log_values_in_si():
    """models/aids/em_log.toml converted by hand: 0.5 % = 0.005, 0.2 deg = 3.490659e-3 rad,
    0.05 kn = 0.0257222 m/s, 0.1 kn = 0.0514444 m/s, 0.5 kn = 0.257222 m/s, 3 h = 10800 s."""
    log = load(EM)
    assert isinstance(log, VelocityLog) and kind_name(log) == "log" and kind_of(EM) == "log"
    assert log.name == "em-log" and log.measures == "water" and log.has_current
    assert log.scale == pytest.approx(0.005, rel=1e-12)
    np.testing.assert_allclose(log.misalignment, [0.0, 0.0, 3.490659e-3], rtol=1e-6, atol=0)
    np.testing.assert_allclose(log.bias, [0.0257222, 0.0514444, 0.0], rtol=1e-6, atol=0)
    np.testing.assert_allclose(log.bias, [0.05 * KN, 0.1 * KN, 0.0], rtol=1e-14, atol=0)
    assert log.current_sigma == pytest.approx(0.257222, rel=1e-6)
    assert log.current_sigma == pytest.approx(0.5 * KN, rel=1e-14)
    assert log.current_time == 10800.0
    np.testing.assert_array_equal(log.noise, [0.05, 0.05, 0.05])
    np.testing.assert_allclose(log.constants, [0.005, 0, 0, 0.2 * DEG, 0.05 * KN, 0.1 * KN, 0], rtol=1e-14, atol=0)


def test_dvl_values_in_si():
    """models/aids/dvl.toml: 0.3 % = 0.003, 0.05 deg = 8.726646e-4 rad on every axis,
    2 mm/s = 0.002 m/s on every axis, ground-relative (no current)."""
    log = load(DVL)
    assert isinstance(log, VelocityLog) and log.name == "dvl-bottom-track"
    assert log.measures == "ground" and not log.has_current and log.current_sigma == 0.0
    assert log.scale == pytest.approx(0.003, rel=1e-12)
    np.testing.assert_allclose(log.misalignment, [8.726646e-4] * 3, rtol=1e-6, atol=0)
    np.testing.assert_allclose(log.bias, [0.002] * 3, rtol=1e-14, atol=0)
    np.testing.assert_allclose(log.noise, [0.01, 0.01, 0.004], rtol=1e-14, atol=0)


def test_builtin_logs_are_listed_and_copied_and_load_the_same(tmp_path):
    rows = {rel: (kind, name) for rel, kind, name in builtin.listing()}
    assert rows["aids/em_log.toml"] == ("log", "em-log")
    assert rows["aids/dvl.toml"] == ("log", "dvl-bottom-track")
    assert os.path.samefile(builtin.path("aids", "em_log.toml"), EM)
    written = builtin.copy_to(tmp_path / "mine")
    assert str(tmp_path / "mine" / "aids" / "dvl.toml") in written
    for name in ("em_log.toml", "dvl.toml"):
        same_log(load(tmp_path / "mine" / "aids" / name), load(model("aids", name)))


def test_loader_reads_given_data_without_the_file():
    import tomllib
    with open(EM, "rb") as fh:
        data = tomllib.load(fh)
    same_log(load_log("elsewhere.toml", data), load(EM))


def test_omitted_errors_are_zero_and_scale_takes_ppm_and_plain_numbers(tmp_path):
    log = load(write(tmp_path, '[log]\nname = "l"\nmeasures = "ground"\nscale = "2000 ppm"\n'))
    assert log.scale == pytest.approx(0.002, rel=1e-12)
    for f in ("misalignment", "bias", "noise"):
        np.testing.assert_array_equal(getattr(log, f), np.zeros(3))
    assert load(write(tmp_path, '[log]\nname = "l"\nmeasures = "water"\nscale = -0.004\n')).scale == -0.004
    log = load(write(tmp_path, '[log]\nname = "l"\nmeasures = "water"\nnoise = "0.1 kn/sqrt(Hz)"\n'))
    np.testing.assert_allclose(log.noise, 0.1 * KN, rtol=1e-14)


LOG = '[log]\nname = "l"\nmeasures = "water"\n'


@pytest.mark.parametrize("text,match", [
    (LOG + 'scal = "0.5 %"\n', r"m\.toml: log: unknown key\(s\) scal; allowed: .*scale"),
    (LOG + '[gyro]\nbias = "1 deg/h"\n', r"m\.toml: unknown key\(s\) gyro; allowed: log"),
    ('[log]\nmeasures = "water"\n', r"m\.toml: log: missing key\(s\) name"),
    ('[log]\nname = "l"\n', r"m\.toml: log: missing key\(s\) measures"),
    ('[log]\nname = 5\nmeasures = "water"\n', r"m\.toml: log\.name: expected a string"),
    ('[log]\nname = "l"\nmeasures = "air"\n', r"log\.measures: expected one of 'water', 'ground' .*got 'air'"),
    ('[log]\nname = "l"\nmeasures = 1\n', r"log\.measures: expected a string"),
    (LOG + 'description = ["x"]\n', r"log\.description: expected a string"),
    ('[log]\nname = "l"\nmeasures = "ground"\ncurrent_sigma = "0.3 kn"\n',
     r"log\.current_sigma: a ground-relative log .* sees no sea current"),
    ('[log]\nname = "l"\nmeasures = "ground"\ncurrent_time = "3 h"\n',
     r"log\.current_time: a ground-relative log .* sees no sea current"),
    (LOG + 'scale = "0.5 deg"\n', r"log\.scale: expected a dimensionless ratio such as '2 ppm'"),
    (LOG + 'scale = "60 %"\n', r"log\.scale: .*\|scale\| must be below 0\.5"),
    (LOG + 'scale = true\n', r"log\.scale: expected a dimensionless ratio"),
    (LOG + 'misalignment = "0.2 m"\n', r"log\.misalignment: expected an angle"),
    (LOG + 'misalignment = ["0 deg", "0.2 deg"]\n', r"log\.misalignment: expected 3 values"),
    (LOG + 'misalignment = 0.2\n', r"log\.misalignment: expected an angle with its unit"),
    (LOG + 'misalignment = ["0 deg", "0 deg", "6 deg"]\n', r"log\.misalignment: .*must be small \(< 0\.1 rad\)"),
    (LOG + 'bias = "0.02 m/s**2"\n', r"log\.bias: expected a speed such as '10 kn'"),
    (LOG + 'bias = ["0 m/s", "0.02", "0 m/s"]\n',
     r"log\.bias\[1\]: expected a speed .* got '0\.02' of dimension dimensionless"),
    (LOG + 'current_sigma = "0.3 m"\n', r"log\.current_sigma: expected a speed"),
    (LOG + 'current_sigma = "-0.3 kn"\n', r"log\.current_sigma: a noise density or sigma must not be negative"),
    (LOG + 'current_time = "3 m"\n', r"log\.current_time: expected a time"),
    (LOG + 'current_time = "0 h"\n', r"log\.current_time: a correlation time must be positive"),
    (LOG + 'noise = "0.05 m/s"\n',
     r"log\.noise: expected a velocity white-noise density such as '0\.05 m/s/sqrt\(Hz\)' "
     r"\(dimension \[length\] / \[time\] \*\* 0\.5\), got '0\.05 m/s' of dimension \[length\] / \[time\]$"),
    (LOG + 'noise = "0.05 m/s/sqrt(h)"\n', r"log\.noise: expected a velocity white-noise density .*\*\* 1\.5"),
    (LOG + 'noise = ["0.05 m/s/sqrt(Hz)", "-0.05 m/s/sqrt(Hz)", "0 m/s/sqrt(Hz)"]\n',
     r"log\.noise: a noise density or sigma must not be negative"),
    (LOG + 'noise = "nan m/s/sqrt(Hz)"\n', r"log\.noise: .*not (a )?finite"),
])
def test_bad_log_files_get_one_clear_message(tmp_path, text, match):
    p = write(tmp_path, text)
    with pytest.raises(ModelFileError, match=match) as exc:
        load(p)
    assert str(exc.value).startswith(p + ": ")


def test_a_log_file_is_not_another_kind(tmp_path):
    p = write(tmp_path, LOG + '[imu]\nname = "i"\n')
    with pytest.raises(ModelFileError, match=r"expected exactly one of the tables .*\[log\]; found \[imu\], \[log\]"):
        load(p)
    with pytest.raises(ModelFileError, match=r"m\.toml: unknown key\(s\) imu; allowed: log"):
        load_log(p)
    imu = write(tmp_path, '[imu]\nname = "i"\n', "i.toml")
    with pytest.raises(ModelFileError, match=r"i\.toml: is a \[imu\] file, expected a \[log\] file"):
        load_log(imu)
    with pytest.raises(ModelFileError, match=r"em_log\.toml: is a \[log\] file, expected a \[scenario\] file"):
        load_scenario(EM)


# ====================================================================== scenario sections
def head(extra="", duration="6 h"):
    return textwrap.dedent(f"""\
        [scenario]
        name = "t"
        imu = "{IMU1}"
        scheme = "{SIX}"
        latitude = "30 deg"
        duration = "{duration}"
        """) + textwrap.dedent(extra)


AIDS_EM = f'[aids.log]\nfile = "{EM}"\n'


def test_no_navigation_section_is_undamped_without_a_log(tmp_path):
    sc = load_scenario(write(tmp_path, head(), "s.toml"))
    assert sc.navigation == Navigation() and sc.navigation.undamped and sc.log is None


def test_short_form_is_one_phase_from_zero(tmp_path):
    sc = load_scenario(write(tmp_path, head('[navigation]\nhorizontal = "external"\n' + AIDS_EM), "s.toml"))
    assert sc.navigation.phases == (DampingPhase(0.0, "external"),)
    assert sc.navigation.internal == InternalNetwork() and sc.navigation.external == ExternalDamping()
    same_log(sc.log, load(EM))


def test_timeline_and_designs(tmp_path):
    sc = load_scenario(write(tmp_path, head("""
        [[navigation.phases]]
        start = "0 h"
        horizontal = "undamped"
        [[navigation.phases]]
        start = "2 h"
        horizontal = "external"
        [[navigation.phases]]
        start = "270 min"
        horizontal = "internal"
        [navigation.internal]
        damping = 0.7
        lag_time = "2 min"
        [navigation.external]
        damping = "50 %"
        period = "84.4 min"
        """ + AIDS_EM), "s.toml"))
    nav = sc.navigation
    assert nav.phases == (DampingPhase(0.0, "undamped"), DampingPhase(7200.0, "external"),
                          DampingPhase(16200.0, "internal"))
    assert nav.internal == InternalNetwork(damping=0.7, lag_time=120.0)
    assert nav.external == ExternalDamping(damping=0.5, period=5064.0)
    assert sc.log.name == "em-log"


def test_a_log_without_damping_is_kept(tmp_path):
    sc = load_scenario(write(tmp_path, head(f'[aids.log]\nfile = "{DVL}"\n'), "s.toml"))
    assert sc.navigation.undamped and sc.log.measures == "ground"


def test_log_file_is_resolved_relative_to_the_scenario_file(tmp_path):
    """As in a copy of the built-in models: scenarios/x.toml names ../aids/em_log.toml."""
    (tmp_path / "aids").mkdir()
    (tmp_path / "scenarios").mkdir()
    shutil.copyfile(EM, tmp_path / "aids" / "em_log.toml")
    p = write(tmp_path / "scenarios", head('[navigation]\nhorizontal = "external"\n'
                                           '[aids.log]\nfile = "../aids/em_log.toml"\n'), "x.toml")
    other = tmp_path / "elsewhere"
    other.mkdir()
    cwd = os.getcwd()
    try:
        os.chdir(other)
        sc = load_scenario(p)
    finally:
        os.chdir(cwd)
    same_log(sc.log, load(EM))


PH = '[[navigation.phases]]\nstart = "{}"\nhorizontal = "{}"\n'


def phases(*pairs):
    return "".join(PH.format(s, m) for s, m in pairs)


@pytest.mark.parametrize("extra,match", [
    ('[navigation]\nhorizontal = "external"\n',
     r"s\.toml: navigation\.horizontal: external damping needs a velocity log .*\[aids\.log\] file"),
    (phases(("0 h", "undamped"), ("2 h", "external")),
     r"s\.toml: navigation\.phases\[2\]\.horizontal: external damping needs a velocity log"),
    (phases(("0 h", "undamped"), ("6 h", "internal")),
     r"s\.toml: navigation\.phases\[2\]\.start: .*a navigation phase starts at 21600 s, not before the end "
     r"of the run \(21600 s\)"),
    (phases(("0 h", "undamped"), ("3 h", "internal"), ("7 h", "undamped")),
     r"s\.toml: navigation\.phases\[3\]\.start: .*starts at 25200 s"),
    (phases(("0 h", "undamped"), ("3 h", "internal"), ("2 h", "undamped")),
     r"s\.toml: navigation\.phases: navigation phase starts must increase: 7200 s follows 10800 s"),
    (phases(("0 h", "undamped"), ("0 s", "internal")), r"s\.toml: navigation\.phases: .*must increase"),
    (phases(("1 h", "internal")), r"s\.toml: navigation\.phases: the first navigation phase must start at 0 s"),
    (phases(("-1 h", "internal")), r"s\.toml: navigation\.phases\[1\]\.start: a damping phase start must be a "
                                   r"time >= 0 s"),
    (phases(("0 h", "damped")), r"s\.toml: navigation\.phases\[1\]\.horizontal: horizontal damping mode must be "
                                r"one of undamped, internal, external, got 'damped'"),
    (phases(("0", "internal")),
     r"navigation\.phases\[1\]\.start: expected a time .* got '0' of dimension dimensionless"),
    ('[[navigation.phases]]\nhorizontal = "internal"\n', r"navigation\.phases\[1\]: missing key\(s\) start"),
    ('[[navigation.phases]]\nstart = "0 h"\nhorizontal = "internal"\nend = "1 h"\n',
     r"navigation\.phases\[1\]: unknown key\(s\) end; allowed: azimuth, horizontal, start"),
    ('[navigation.phases]\nstart = "0 h"\nhorizontal = "internal"\n',
     r"navigation\.phases: expected one or more \[\[navigation\.phases\]\] tables"),
    ('[navigation]\nphases = []\n', r"navigation\.phases: expected one or more \[\[navigation\.phases\]\] tables"),
    ('[navigation]\nhorizontal = "internal"\n' + phases(("0 h", "internal")),
     r"s\.toml: navigation: give exactly one of horizontal = .* or \[\[navigation\.phases\]\] .*, not both"),
    ('[navigation.internal]\nlag_time = "100 s"\n', r"s\.toml: navigation: give exactly one of horizontal"),
    ('[navigation]\nhorizontal = "damped"\n', r"s\.toml: navigation\.horizontal: horizontal damping mode must be"),
    ('[navigation]\nhorizontal = 1\n', r"s\.toml: navigation\.horizontal: expected a string"),
    ('[navigation]\nhorizontal = "internal"\nvertical = "fixed"\n',
     r"s\.toml: navigation: unknown key\(s\) vertical; allowed: azimuth, azimuth_loop, external, horizontal, "
     r"internal, phases"),
    ('[navigation]\nhorizontal = "internal"\n[navigation.internal]\nlag_time = "2000 s"\n',
     r"s\.toml: navigation\.internal\.lag_time: internal damping: no network with damping ratio 0\.5 for "
     r"lag_time 2000 s; the largest lag time is 310\.4 s: give a lag_time at most that, or a smaller "
     r"damping ratio$"),
    ('[navigation]\nhorizontal = "undamped"\n[navigation.internal]\nlag_time = "2000 s"\n',
     r"s\.toml: navigation\.internal\.lag_time: internal damping: no network"),
    ('[navigation]\nhorizontal = "internal"\n[navigation.internal]\ndamping = -0.5\n',
     r"s\.toml: navigation\.internal\.damping: expected a positive damping ratio, got -0\.5"),
    ('[navigation]\nhorizontal = "internal"\n[navigation.internal]\nlag_time = "0 s"\n',
     r"s\.toml: navigation\.internal\.lag_time: expected a positive time, got '0 s'"),
    ('[navigation]\nhorizontal = "internal"\n[navigation.internal]\ndamping = 2\n',
     r"s\.toml: navigation\.internal\.damping: internal damping ratio must be below 1\.5, got 2"),
    ('[navigation]\nhorizontal = "internal"\n[navigation.internal]\nlag_time = "100 m"\n',
     r"navigation\.internal\.lag_time: expected a time such as '60 s'"),
    ('[navigation]\nhorizontal = "internal"\n[navigation.internal]\nlag = "100 s"\n',
     r"navigation\.internal: unknown key\(s\) lag; allowed: damping, lag_time"),
    ('[navigation]\nhorizontal = "undamped"\n[navigation.external]\nperiod = "84.4 m"\n',
     r"navigation\.external\.period: expected a time such as '60 s' \(dimension \[time\]\), got '84\.4 m'"),
    ('[navigation]\nhorizontal = "undamped"\n[navigation.external]\ndamping = 6\n',
     r"navigation\.external\.damping: external damping ratio must be below 5"),
    ('[navigation]\nhorizontal = "undamped"\n[navigation.external]\nlag_time = "100 s"\n',
     r"navigation\.external: unknown key\(s\) lag_time; allowed: damping, period"),
    ('[navigation]\nhorizontal = "undamped"\nexternal = 5\n', r"navigation\.external: expected a table"),
    ('[aids.log]\nfile = "nowhere.toml"\n', r"s\.toml: aids\.log\.file: no such file 'nowhere\.toml'"),
    (f'[aids.log]\nfile = "{IMU1}"\n', r"s\.toml: aids\.log\.file: .* is a \[imu\] file, expected \[log\]"),
    ('[aids.log]\nfile = 5\n', r"s\.toml: aids\.log\.file: expected a file name"),
    ('[aids.log]\nfile = "s.toml"\n', r"s\.toml: aids\.log\.file: 's\.toml' is this file itself"),
    ('[aids.log]\nname = "em"\n', r"s\.toml: aids\.log: unknown key\(s\) name; allowed: file"),
    ('[aids.log]\n', r"s\.toml: aids\.log: missing key\(s\) file"),
    (f'[aids]\nlog = "{EM}"\n', r"s\.toml: aids\.log: expected a table"),
    (f'[aids.dvl]\nfile = "{DVL}"\n', r"s\.toml: aids: unknown key\(s\) dvl; allowed: log"),
    ('[aids]\n', r"s\.toml: aids: missing key\(s\) log"),
    ('[damping]\nhorizontal = "internal"\n', r"s\.toml: unknown key\(s\) damping; allowed: .*aids.*navigation"),
])
def test_bad_scenario_sections_name_file_and_key(tmp_path, extra, match):
    p = write(tmp_path, head(extra), "s.toml")
    with pytest.raises(ModelFileError, match=match) as exc:
        load_scenario(p)
    assert str(exc.value).startswith(p + ": ")


def test_a_bad_log_named_by_a_scenario_names_the_log_file(tmp_path):
    bad = write(tmp_path, LOG + 'noise = "0.05 m/s"\n', "bad_log.toml")
    p = write(tmp_path, head(f'[aids.log]\nfile = "{bad}"\n'), "s.toml")
    with pytest.raises(ModelFileError, match=r"bad_log\.toml: log\.noise: expected a velocity white-noise density"):
        load_scenario(p)


def test_validate_accepts_a_damped_scenario_and_the_logs(tmp_path, capsys):
    from rinscov.cli import main
    p = write(tmp_path, head(phases(("0 h", "undamped"), ("1 h", "internal"), ("2 h", "external")) + AIDS_EM),
              "s.toml")
    assert main(["validate", p, EM, DVL]) == 0
    out = capsys.readouterr().out
    assert "VelocityLog 'em-log'" in out and "VelocityLog 'dvl-bottom-track'" in out and "Scenario 't'" in out


def test_models_folder_is_the_package_folder():
    assert os.path.samefile(MODELS, builtin.models_dir()) and rio.kind_of(DVL) == "log"


def test_azimuth_damping_keys(tmp_path):
    """`azimuth` per phase (or in the short form), the design in
    [navigation.azimuth_loop]; only external phases may damp the azimuth."""
    from rinscov.io.scenariofiles import load_scenario
    text = head('[navigation]\nhorizontal = "external"\nazimuth = "damped"\n'
                '[navigation.azimuth_loop]\ntime_constant = "3 h"\n' + AIDS_EM)
    sc = load_scenario(write(tmp_path, text, "a.toml"))
    assert sc.navigation.phases[0].azimuth == "damped" and sc.navigation.azimuth.time_constant == 10800.0
    text = head('[[navigation.phases]]\nstart = "0 h"\nhorizontal = "external"\n'
                '[[navigation.phases]]\nstart = "1 h"\nhorizontal = "external"\nazimuth = "damped"\n' + AIDS_EM)
    sc = load_scenario(write(tmp_path, text, "b.toml"))
    assert [p.azimuth for p in sc.navigation.phases] == ["undamped", "damped"]
    bad = head('[navigation]\nhorizontal = "internal"\nazimuth = "damped"\n')
    with pytest.raises(ModelFileError, match=r"c\.toml: navigation\.azimuth: azimuth damping needs the "
                                             r"reference velocity"):
        load_scenario(write(tmp_path, bad, "c.toml"))
    bad = head('[[navigation.phases]]\nstart = "0 h"\nhorizontal = "internal"\nazimuth = "on"\n')
    with pytest.raises(ModelFileError, match=r"d\.toml: navigation\.phases\[1\]\.azimuth: azimuth damping mode "
                                             r"must be one of undamped, damped"):
        load_scenario(write(tmp_path, bad, "d.toml"))
