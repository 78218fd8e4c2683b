"""The CLI and the CI gate: exit codes, formats, clear errors."""
import glob
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from rinscov.cli import main

from conftest import MODELS, model

SCHEMES = sorted(glob.glob(os.path.join(MODELS, "schemes", "*.toml")))


def test_gate_passes_on_all_builtin_schemes(capsys, tmp_path):
    junit = tmp_path / "gate.xml"
    assert main(["check", *SCHEMES, "--junit", str(junit)]) == 0
    out = capsys.readouterr().out
    assert " 0 failed" in out
    root = ET.parse(junit).getroot()
    suites = root.findall("testsuite")
    assert len(suites) == len(SCHEMES)
    assert sum(int(s.get("failures")) for s in suites) == 0
    assert sum(int(s.get("tests")) for s in suites) > 100


def test_gate_fails_on_a_false_claim(tmp_path, capsys):
    """Paper eq. 18: the 6-position scheme leaves 4 pi k33^- on the vertical,
    so a claim that it cancels the asymmetric z scale-factor coupling fails."""
    text = open(model("schemes", "six_position.toml")).read()
    text = text.replace('coupling = ["gyro_scale_z"', 'coupling = ["gyro_asym_z", "gyro_scale_z"')
    p = tmp_path / "six_false.toml"
    p.write_text(text)
    junit = tmp_path / "gate.xml"
    assert main(["check", str(p), "--json", "--junit", str(junit)]) == 1
    rep = json.loads(capsys.readouterr().out)
    bad = [c for c in rep["claims"] if not c["passed"]]
    assert [c["claim"] for c in bad] == ["gyro_asym_z"]
    # residual = |4 pi k| / (total |angle| = 4 pi) per unit k = 1
    assert bad[0]["residual"] == pytest.approx(1.0, rel=1e-12)
    assert ET.parse(junit).getroot().find(".//failure") is not None


@pytest.mark.parametrize("body,match", [
    ("[scheme\n", "broken TOML"),
    ("[scheme]\nname='s'\n[[segment]]\nstop='-1 s'\n", "a dwell must be positive"),
    ("[scheme]\nname='s'\n[[segment]]\nstop='5 deg/h'\n", "expected a time"),
    ("[scheme]\nname='s'\nrate='3 deg/s'\n[[segment]]\nrotate='z'\nangle='90 deg'\n", "declared closed"),
])
def test_bad_file_exit_2_one_message_no_traceback(tmp_path, body, match):
    p = tmp_path / "bad.toml"
    p.write_text(body)
    r = subprocess.run([sys.executable, "-m", "rinscov.cli", "check", str(p), model("schemes", "six_position.toml")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert match in r.stdout + r.stderr
    assert "Traceback" not in r.stdout + r.stderr


def test_integrals_json_and_from_another_directory(tmp_path):
    """Run from a foreign directory: only the file path matters."""
    r = subprocess.run([sys.executable, "-m", "rinscov.cli", "integrals", model("schemes", "six_position.toml"),
                        "--json", "--mode", "coupling"], capture_output=True, text=True, cwd=str(tmp_path))
    assert r.returncode == 0, r.stderr
    rows = {x["term"]: x for x in json.loads(r.stdout)["rows"]}
    import math
    # eq. 18: [0, 0, 4 pi k33^-] per unit k33^-
    assert rows["gyro_asym_z"]["integral"][2] == pytest.approx(4 * math.pi, rel=1e-13)


def test_integrals_symbolic_prints_paper_symbols(capsys):
    assert main(["integrals", model("schemes", "six_position.toml"), "--symbolic"]) == 0
    out = capsys.readouterr().out
    assert "4*pi*k33_minus" in out and "6*T_s*eps_z + 4*pi*eps_z/omega" in out
    assert main(["integrals", model("schemes", "joint_six_position.toml"), "--symbolic"]) == 0
    assert out.count("gyro_bias_x      [0, 0, 0]") >= 1
    assert "5*T_s*eps_z" in capsys.readouterr().out


def test_check_rejects_an_imu_file(capsys):
    assert main(["check", model("imu", "paper_imu1.toml")]) == 2


def test_scheduler_without_dask_names_the_extra(monkeypatch, capsys):
    import importlib.util
    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    assert main(["simulate", model("scenarios", "paper_joint.toml"), "--monte-carlo", "2",
                 "--scheduler", "tcp://localhost:8786"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--scheduler" in err[0] and "rinscov[cluster]" in err[0]


# ------------------------------------------------------------ loops
def test_loops_defaults_print_every_mode_with_units(capsys):
    """Without a scenario: latitude 30.5 deg and the default designs (zeta 0.5,
    tau2 100 s, external at the Schuler period); steady errors of
    rinscov/linear/loops.py: 1 ug -> tilt -b/g = -0.2065 arcsec, 0.01 deg/h ->
    -R eps = -0.3087 m/s (R = 6367.7 km), position growing at 1111 m/h."""
    assert main(["loops"]) == 0
    out = capsys.readouterr().out
    assert "latitude 30.5 deg" in out
    for head in ("pole [rad/s]", "damping ratio [-]", "natural period [min]", "time constant [min]",
                 "tilt [arcsec]", "velocity [m/s]", "position [m]", "position rate [m/h]"):
        assert head in out
    poles = out.split("\n\n")[1]
    rows = {ln.split()[0]: ln for ln in poles.splitlines() if ln.split()[:1] in (["undamped"], ["internal"],
                                                                                ["external"])}
    assert set(rows) == {"undamped", "internal", "external"}
    assert "84.44" in rows["undamped"] and "0.0000" in rows["undamped"]
    assert "0.5000" in rows["internal"] and "0.5000" in rows["external"]
    assert out.count("-0.2065") == 3          # accel-bias tilt, one row per mode
    assert out.count("-0.3087") == 3 and out.count("-1111") == 3
    assert "(the log is not used in this mode)" in out


def test_loops_options_change_the_designs(capsys):
    """--period 60 min: external natural period 60 min, k2 = 1 - (84.44/60)^2 < 0;
    the log error then leaves a velocity error -k2/(1-k2) r (loops docstring)."""
    assert main(["loops", "--mode", "external", "--damping", "0.7", "--period", "60 min", "--latitude", "45"]) == 0
    out = capsys.readouterr().out
    assert "internal" not in out.split("\n\n")[1]
    assert "natural period 60.00 min" in out and "damping ratio 0.7" in out
    import math

    from rinscov.damping import schuler_frequency
    ws = schuler_frequency(math.radians(45.0))
    k2 = 1 - (2 * math.pi / 3600.0 / ws) ** 2
    row = [ln for ln in out.splitlines() if "log error 0.1 m/s" in ln][0]
    assert f"{-k2 / (1 - k2) * 0.1:.4g}" in row


def test_loops_scenario_and_plot(tmp_path, capsys):
    png = tmp_path / "loops.png"
    assert main(["loops", model("scenarios", "paper_joint.toml"), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "scenario" in out and f"written: {png}" in out
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20000
    assert [p.name for p in tmp_path.iterdir()] == ["loops.png"]      # no temporary file left


def test_commands_say_once_which_sections_they_do_not_use(tmp_path, capsys):
    """No section of a scenario file is silently ignored: propagate runs
    unaided and says so for [aiding], as simulate --free-inertial does, and
    simulate over a run that ends before the first fix; kalman and simulate
    use it and are quiet about it; a log with no external phase is named as
    unused."""
    fixes = model("scenarios", "paper_joint_fixes.toml")
    assert main(["propagate", fixes, "--times", "1h", "--no-covariance", "--quiet"]) == 0
    err = capsys.readouterr().err
    assert err.count("[aiding] is not used by 'propagate'") == 1
    assert main(["simulate", fixes, "--duration", "10 min", "--rate", "10", "--quiet", "--free-inertial"]) == 0
    assert capsys.readouterr().err.count("[aiding] is not used by 'simulate'") == 1
    assert main(["simulate", fixes, "--duration", "10 min", "--rate", "10", "--quiet"]) == 0
    assert capsys.readouterr().err.count("no [aiding] update falls inside the 600 s run") == 1
    text = open(model("scenarios", "ship_joint_em_log.toml")).read().replace(
        'horizontal = "external"', 'horizontal = "undamped"').replace(
        '"../aids/', '"' + os.path.join(MODELS, "aids") + '/').replace('"../', '"' + MODELS + '/')
    p = tmp_path / "log_unused.toml"
    p.write_text(text)
    assert main(["validate", str(p)]) == 0
    capsys.readouterr()
    assert main(["budget", str(p), "--times", "10min"]) == 0      # the message, not the numbers: short
    err = capsys.readouterr().err
    assert err.count("[aids.log] is not used: no [navigation] phase is external") == 1
    assert "[aiding]" not in err


def test_modes_of_a_damped_scenario_show_the_damped_loop(capsys):
    """`rinscov modes` of an EM-log damped ship: the damped Schuler pair with
    the designed damping ratio 0.5 (the Foucault split shares it: 0.4995 and
    0.4999 measured, see test_damping for the bound)."""
    assert main(["modes", model("scenarios", "ship_joint_em_log.toml")]) == 0
    out = capsys.readouterr().out
    assert "with the scenario's damping" in out
    rows = [line.split() for line in out.splitlines() if line.strip().startswith("external")]
    ratios = [float(r[3]) for r in rows if r[2] != "real"]
    assert len(ratios) == 3 and sum(1 for z in ratios if abs(z - 0.5) < 0.005) == 2
