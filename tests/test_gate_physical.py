"""The CI gate in physical units (rinscov check --imu).

A two-position scheme about z with unequal stops leaves a gyro x-bias
uncancelled: over the cycle (stop t1 at 0 deg, a 180 deg turn at rate w,
stop t2 at 180 deg, the turn back) int C_bp dt has the x component t1 - t2
(each turn integrates cos over [0, pi] to 0) and the y component 4 / w
(each turn integrates sin over [0, pi] to 2 / w, the turn back through the
same half plane), so the constant error left is b sqrt((t1 - t2)^2 + (4 /
w)^2) / T.  The tolerance
in deg/h decides; the 72 h position column is the linear model's, linear in
the IMU's value.
"""
import numpy as np
import pytest

from rinscov import gate
from rinscov.cli.main import main
from rinscov.earth import DEG, DEG_PER_H
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.io import load

from conftest import model

T1, T2, RATE = 100.0, 60.0, 10.0           # s, s, deg/s: each half turn 18 s


def _scheme(tmp_path, tolerance='drift_tolerance = "0.0005 deg/h"'):
    text = f"""[scheme]
name = "two-position-unequal"
rate = "{RATE} deg/s"
[[segment]]
stop = "{T1} s"
[[segment]]
rotate = "z"
angle = "180 deg"
[[segment]]
stop = "{T2} s"
[[segment]]
rotate = "z"
angle = "-180 deg"
[cancels]
rest = ["gyro_bias_x"]
tolerance = 0.5
{tolerance}
"""
    p = tmp_path / "two.toml"
    p.write_text(text)
    return str(p)


def _imu(tmp_path, bias_deg_h):
    p = tmp_path / "imu.toml"
    p.write_text(f'[imu]\nname = "x"\n[gyro]\nbias = ["{bias_deg_h} deg/h", "0 deg/h", "0 deg/h"]\n')
    return str(p)


def test_left_over_is_the_closed_form(tmp_path):
    path = _scheme(tmp_path)
    T = T1 + T2 + 2 * 180.0 / RATE
    b = 0.01 * DEG_PER_H
    imu = ImuErrors("x", gyro=SensorErrors(bias=[b, 0.0, 0.0]))
    rep = gate.check_files([path], imus=[imu], position=False)
    (row,) = rep.rows
    w = RATE * DEG
    assert row.equivalent == pytest.approx(b * np.hypot(T1 - T2, 4.0 / w) / T, rel=1e-9)
    assert row.equivalent_tolerance == pytest.approx(0.0005 * DEG_PER_H)
    assert not row.passed                          # 0.01 x 46.1 / 196 = 0.0024 deg/h > 0.0005 deg/h


def test_the_tolerance_in_deg_h_decides_the_exit_status(tmp_path, capsys):
    path = _scheme(tmp_path)
    assert main(["check", path, "--imu", _imu(tmp_path, 0.01)]) == 1
    out = capsys.readouterr().out
    assert "2.352e-03 deg/h" in out and "FAIL" in out
    assert main(["check", path, "--imu", _imu(tmp_path, 0.002)]) == 0          # 4.7e-4 deg/h
    assert main(["check", path]) == 0                 # the dimensionless claim (tolerance 0.5) alone passes


def test_position_column_is_linear_in_the_value_and_zero_without_it(tmp_path):
    path = _scheme(tmp_path, tolerance="")
    p = {}
    for b in (0.0, 0.001, 0.002):
        imu = ImuErrors("x", gyro=SensorErrors(bias=[b * DEG_PER_H, 0.0, 0.0]))
        p[b] = gate.check_files([path], imus=[imu]).rows[0].position
    assert p[0.0] == 0.0 and p[0.001] > 10.0
    assert p[0.002] == pytest.approx(2 * p[0.001], rel=1e-9)


def test_position_tolerance_and_per_imu_files_of_a_schedule(tmp_path, capsys):
    joint = model("schemes", "joint_six_position.toml")
    imu1, imu2 = model("imu", "paper_imu1.toml"), model("imu", "paper_imu2.toml")
    rep = gate.check_files([joint], lat_deg=30.5, imus=[load(imu1), load(imu2)], position=False)
    assert rep.passed and all(r.equivalent is not None for r in rep.rows)
    assert main(["check", joint, "--imu", imu1, "--imu", imu2, "--imu", imu1]) == 2
    assert "give one --imu for all or one per IMU, not 3" in capsys.readouterr().out


def test_physical_tolerances_need_units_of_their_kind(tmp_path, capsys):
    path = _scheme(tmp_path, tolerance='drift_tolerance = "0.0005 deg/sqrt(h)"')
    assert main(["check", path]) == 2
    out = capsys.readouterr().out                   # the gate reports a bad file as an error row
    assert "cancels.drift_tolerance" in out and path in out
    path = _scheme(tmp_path, tolerance='position_tolerance = "-5 m"')
    assert main(["check", path]) == 2
    assert "cancels.position_tolerance: expected a positive quantity" in capsys.readouterr().out


def test_integrals_print_the_constant_error(capsys):
    """integrals --imu: a z-axis scheme leaves the z-gyro bias unmodulated, so
    its constant error over the cycle is the IMU's z-bias itself (paper
    IMU 1: 0.0006 deg/h); the x- and y-biases are cancelled (0)."""
    import json
    assert main(["integrals", model("schemes", "four_position.toml"), "--imu", model("imu", "paper_imu1.toml"),
                 "--mode", "rest", "--json"]) == 0
    rows = {r["term"]: r for r in json.loads(capsys.readouterr().out)["rows"]}
    z = rows["gyro_bias_z"]
    assert z["constant_error_unit"] == "rad/s"
    assert z["constant_error"][2] == pytest.approx(0.0006 * DEG_PER_H, rel=1e-12)
    assert max(abs(v) for v in rows["gyro_bias_x"]["constant_error"]) < 1e-20
    assert main(["integrals", model("schemes", "four_position.toml"), "--imu", model("imu", "paper_imu1.toml"),
                 "--mode", "rest"]) == 0
    assert "6.0000e-04]" in capsys.readouterr().out


def test_a_scenario_file_is_checked_with_its_imus_and_latitude():
    """check on a scenario: its schedule, its IMU files and its latitude, the
    same rows as the schedule file with those IMUs at that latitude."""
    from rinscov.io import load as load_file
    sc = load_file(model("scenarios", "paper_joint.toml"))
    a = gate.check_files([model("scenarios", "paper_joint.toml")], position=False)
    b = gate.check_files([model("schemes", "joint_six_position.toml")], lat_deg=sc.latitude / DEG,
                         imus=list(sc.imus), position=False)
    assert a.passed and a.scenario_files == 1 and len(a.rows) == len(b.rows) > 0
    for r, q in zip(a.rows, b.rows):
        assert (r.claim, r.mode) == (q.claim, q.mode) and r.equivalent == pytest.approx(q.equivalent, abs=1e-30)
