"""Scenario files: loading, units, strict keys, clear errors."""
import glob
import math
import os

import numpy as np
import pytest

from rinscov import earth
from rinscov import io as modelfiles
from rinscov.io.builtin import PAPER_SCENARIOS, paper_scenarios
from rinscov.io.modelfiles import ModelFileError
from rinscov.io.scenariofiles import load_scenario
from rinscov.scenario import Scenario

SCEN = "models/scenarios"


def write(tmp_path, text, name="s.toml"):
    p = tmp_path / name
    p.write_text(text)
    return str(p)


def head(extra="", imu='imu = "{m}/imu/paper_imu1.toml"', scheme='scheme = "{m}/schemes/six_position.toml"'):
    m = os.path.abspath("models")
    return ("[scenario]\nname = \"t\"\n" + imu.format(m=m) + "\n" + scheme.format(m=m) + "\n" + extra)


def test_every_scenario_file_loads():
    files = sorted(glob.glob(f"{SCEN}/*.toml"))
    assert len(files) >= 7
    for f in files:
        sc = modelfiles.load(f)          # modelfiles delegates [scenario] files here
        assert isinstance(sc, Scenario)


def test_paper_joint_values():
    sc = load_scenario(f"{SCEN}/paper_joint.toml")
    assert sc.kind == "joint" and sc.n_imu == 2 and sc.policy == "paper"
    assert sc.latitude == pytest.approx(math.radians(30.5))
    assert sc.duration == 259200.0 and sc.step == 1.0 and sc.output_step == 60.0
    assert sc.budget_times == (3600.0, 86400.0, 259200.0)
    assert sc.vertical.mode == "fixed" and sc.vehicle.static
    assert load_scenario(f"{SCEN}/paper_joint_hold.toml").policy == "hold"
    assert set(paper_scenarios()) == {label for sec, label, _ in PAPER_SCENARIOS.values() if sec == "4.1"}
    assert len(paper_scenarios()) == 5 and len(paper_scenarios(section="2.2")) == 2
    assert load_scenario(f"{SCEN}/paper_section_2_2_6pos.toml").imus[0].name == "paper-2.2"


def test_vehicle_vertical_initial_tables(tmp_path):
    p = write(tmp_path, head('latitude = "45 deg"\n') + """
[vehicle]
speed = "10 kn"
heading = "90 deg"
roll_amplitude = "5 deg"
roll_period = "10 s"

[vertical]
mode = "damped"
time_constant = "200 s"
damping = 0.8

[initial]
attitude = ["10 arcsec", "10 arcsec", "1 arcmin"]
velocity = "0.01 m/s"
position = "10 m"
""")
    sc = load_scenario(p)
    assert sc.vehicle.speed == pytest.approx(10 * 1852 / 3600)
    assert sc.vehicle.heading == pytest.approx(math.pi / 2)
    assert sc.vehicle.roll_amplitude == pytest.approx(math.radians(5)) and not sc.vehicle.static
    assert sc.vertical.mode == "damped" and sc.vertical.time_constant == 200.0 and sc.vertical.damping == 0.8
    assert sc.vertical.order == 2
    third = load_scenario(write(tmp_path, head() + '\n[vertical]\nmode = "damped"\norder = 3\n'))
    assert third.vertical.order == 3 and third.vertical.k3 == pytest.approx(1e-6)
    np.testing.assert_allclose(sc.initial.attitude, np.array([10, 10, 60]) * earth.ARCSEC)
    np.testing.assert_allclose(sc.initial.position, 10.0)


@pytest.mark.parametrize("text, match", [
    (head('latitud = "30 deg"\n'), r"s\.toml: scenario: unknown key\(s\) latitud"),
    (head('latitude = "30 m"\n'), r"scenario\.latitude: expected an angle"),
    (head('duration = 72\n'), r"scenario\.duration: expected a time"),
    (head('policy = "paper"\n'), r"scenario\.policy: a fusion policy needs a schedule"),
    (head(imu='imu = "nowhere.toml"'), r"scenario\.imu: no such file 'nowhere\.toml'"),
    (head(imu='imu = "{m}/schemes/six_position.toml"'), r"is a \[scheme\] file, expected \[imu\]"),
    (head(scheme='schedule = "{m}/schemes/joint_six_position.toml"'), r"members but 1 IMU sets"),
    (head("\n[vehicle]\nspeed = \"-3 m/s\"\n"), r"vehicle\.speed: vehicle speed must lie in \[0, 340\] m/s"),
    (head("\n[vertical]\nmode = \"baro\"\n"), r"vertical\.mode: vertical channel mode must be one of"),
    (head("\n[vertical]\nmode = \"baro\"\norder = 3\n"), r"vertical\.mode: vertical channel mode must be one of"),
    (head("\n[vertical]\nmode = \"damped\"\norder = 4\n"), r"vertical\.order: expected the integer 2 or 3"),
    (head("\n[vertical]\nmode = \"damped\"\norder = true\n"), r"vertical\.order: expected the integer 2 or 3"),
    (head("\n[vertical]\nmode = \"free\"\norder = 3\n"), r"vertical\.order: a loop order applies to mode = "),
    (head("\n[vertical]\norder = 2\n"), r"vertical\.order: .* the mode is 'fixed'"),
    (head("\n[initial]\nattitude = \"1 m\"\n"), r"initial\.attitude: expected an angle"),
    (head("\n[wind]\nspeed = \"1 m/s\"\n"), r"unknown key\(s\) wind"),
    ("[scenario]\nname = \"t\"\n", r"exactly one of imu"),
])
def test_errors_name_file_and_key(tmp_path, text, match):
    p = write(tmp_path, text)
    with pytest.raises(ModelFileError, match=match):
        load_scenario(p)


def test_relative_paths_resolve_against_the_scenario_file(tmp_path):
    d = tmp_path / "deep"
    d.mkdir()
    rel_imu = os.path.relpath(os.path.abspath("models/imu/paper_imu2.toml"), d)
    p = write(d, f'[scenario]\nname = "r"\nimu = "{rel_imu}"\n')
    sc = load_scenario(p)
    assert sc.kind == "strapdown" and sc.imus[0].name == "paper-4.1-imu2"
