"""What the commands print (issue 14 item 4): progress bars only on a
terminal, every requested time, round-off as 0, headers in words with
units, the explanations under the tables (docs/cli.md)."""
import csv
import fcntl
import importlib
import io
import json
import math
import os
import re
import struct
import subprocess
import sys
import termios

import numpy as np
import pytest

from rinscov.cli import main

from conftest import model

ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1",
       "PYTHONPATH": os.pathsep.join(p for p in (os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                                 os.environ.get("PYTHONPATH")) if p)}
SIX = model("scenarios", "paper_6pos_imu1.toml")


def run_cli(*args, stderr=subprocess.PIPE):
    """``python -m rinscov ARGS`` in a fresh process (stdout a pipe)."""
    return subprocess.run([sys.executable, "-m", "rinscov", *args], stdout=subprocess.PIPE, stderr=stderr,
                          env=ENV, timeout=120)


# ------------------------------------------------------------ progress bars
def test_no_progress_bar_updates_into_a_redirected_stderr():
    """stderr a pipe: not one bar redraw (carriage return), not even the
    bar's name; the table still goes to stdout."""
    r = run_cli("propagate", SIX, "--times", "10min,30min")
    assert r.returncode == 0, r.stderr
    assert b"\r" not in r.stderr and b"propagate:" not in r.stderr and b"%|" not in r.stderr
    assert b"paper-6pos-imu1" in r.stdout


def test_progress_bar_on_a_terminal_and_quiet_there():
    """stderr a terminal (a pseudo-terminal): the bar is drawn; with
    --quiet it is not."""
    def stderr_on_a_terminal(*args):
        master, slave = os.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # tqdm draws nothing in 0 columns
        proc = subprocess.Popen([sys.executable, "-m", "rinscov", *args], stdout=subprocess.PIPE, stderr=slave,
                                env=ENV)
        os.close(slave)
        chunks = []
        while True:                     # read while it runs: the terminal's buffer is not kept after it ends
            try:
                data = os.read(master, 65536)
            except OSError:             # EIO: every writer has closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        os.close(master)
        proc.communicate(timeout=120)
        assert proc.returncode == 0
        return b"".join(chunks)
    err = stderr_on_a_terminal("propagate", SIX, "--times", "10min,30min")
    assert b"propagate:" in err and b"\r" in err
    assert b"propagate:" not in stderr_on_a_terminal("propagate", SIX, "--times", "10min,30min", "--quiet")


def test_report_stages_draw_no_bar_when_stderr_is_not_a_terminal(capsys):
    from rinscov.report.paper import _Stages
    stages = _Stages(["a", "b"], enabled=True)         # capsys: stderr is not a terminal
    assert stages.bar is None
    stages.step("a")
    stages.close()
    assert capsys.readouterr().err == ""


# ------------------------------------------------------------ reading tables
def table(out, after=None):
    """(headers, rows) of the first text table in ``out`` (after the first
    line that contains ``after``, if given).  The columns are the dash runs
    of the rule line; the header lines are the lines just above it whose
    text lies inside those columns (a title crosses the gaps between them);
    each header is its column's header lines joined, each row the cells of
    a line below the rule."""
    lines = out.splitlines()
    start = 0 if after is None else next(i for i, ln in enumerate(lines) if after in ln)
    rule = next(i for i in range(start, len(lines)) if lines[i].strip() and set(lines[i].strip()) <= {"-", " "}
                and "  " in lines[i].strip() + "  " and lines[i].strip().startswith("-"))
    spans, col = [], None
    for i, ch in enumerate(lines[rule] + " "):
        if ch == "-" and col is None:
            col = i
        elif ch != "-" and col is not None:
            spans.append((col, i))
            col = None
    inside = set().union(*(range(lo, hi) for lo, hi in spans))

    def in_columns(ln):
        return ln.strip() and " = " not in ln and all(ch == " " or i in inside for i, ch in enumerate(ln))
    k = rule
    while k > 0 and in_columns(lines[k - 1]):
        k -= 1
    head_lines = lines[k:rule]
    headers = [" ".join(" ".join(ln[lo:hi] for ln in head_lines).split()) for lo, hi in spans]
    rows = []
    for ln in lines[rule + 1:]:
        if not ln.strip() or set(ln.strip()) == {"-"}:
            continue
        if not all(ch == " " or i in inside for i, ch in enumerate(ln)):      # a note under the table
            break
        rows.append([ln[lo:hi].strip() for lo, hi in spans])
    return headers, rows


MACHINE_NAME = re.compile(r"\b(pos|vel|att)_[A-Za-z]+\b|_nmi\b|_sigma\b")


# ------------------------------------------------------------ propagate
def test_propagate_prints_a_row_for_every_requested_time(capsys):
    """--times with three times: three rows, at those times (the table
    used to show only the rows nearest to 1 h, 24 h and the end)."""
    assert main(["propagate", SIX, "--times", "10min,20min,30min", "--quiet"]) == 0
    out = capsys.readouterr().out
    headers, rows = table(out, "time")
    assert [r[0] for r in rows] == ["0.17", "0.33", "0.50"]
    assert headers == ["time [h]", "east position error [m]", "north position error [m]",
                       "horizontal position error [n mile]", "horizontal 1-sigma [n mile]",
                       "CEP50 [n mile]", "CEP95 [n mile]",
                       "east velocity error [m/s]", "north velocity error [m/s]", "heading error [arcsec]"]
    assert "3 requested output times" in out
    assert not MACHINE_NAME.search(out)


def test_propagate_without_times_says_which_rows_it_shows(capsys):
    assert main(["propagate", SIX, "--no-covariance", "--quiet"]) == 0
    out = capsys.readouterr().out
    headers, rows = table(out, "time")
    assert [r[0] for r in rows] == ["1.00", "24.00", "72.00"]
    assert "shown at 1 h, 24 h and the end" in out and "horizontal 1-sigma [n mile]" not in headers


# ------------------------------------------------------------ round-off
def test_round_off_rule():
    from rinscov.display import ROUND_OFF, round_off, unit_floor
    assert list(round_off([1.2e-17, -3e-15, 100.0])) == [0.0, 0.0, 100.0]          # relative to the largest
    assert list(round_off([2e-8, 100.0])) == [2e-8, 100.0]                         # 2e-10 of it: kept
    assert list(round_off([1.2e-17, -3e-17], floor=unit_floor("m"))) == [0.0, 0.0]   # noise throughout
    assert list(round_off([1.2e-17, -3e-17])) == [1.2e-17, -3e-17]                 # no floor: its own scale
    assert str(round_off([-0.0])[0]) == "0.0"
    assert round_off([5e-11], scale=1.0)[0] == 0.0 and round_off([2 * ROUND_OFF], scale=1.0)[0] != 0.0
    assert unit_floor("m/s") == 1e-12 and unit_floor("rad") == 1e-12
    assert unit_floor("n mile") == pytest.approx(1e-9 / 1852.0) and unit_floor("arcsec") == pytest.approx(
        1e-12 / (math.pi / 180 / 3600))


def _budget_with_round_off():
    """A budget whose second source leaves 1.2e-17 m east (round-off next to
    100 m) and whose north errors are round-off throughout."""
    from rinscov.linear.budget import BudgetResult
    det = np.zeros((2, 1, 9))
    det[0, 0, 0], det[1, 0, 0] = 100.0, 1.2e-17
    det[:, 0, 1] = [3.4e-17, -2.5e-17]
    var = np.zeros((2, 1, 9))
    var[0, 0, 0] = 25.0
    return BudgetResult("round-off", np.array([3600.0]), ("imu1.gyro_bias_x", "imu1.accel_scale_x"), det, var,
                        det.sum(axis=0), var.sum(axis=0))


def test_budget_prints_round_off_as_zero_but_files_keep_it():
    b = _budget_with_round_off()
    for text in (b.to_text(), b.to_markdown()):
        assert "e-17" not in text and "-0 " not in text
    assert "100" in b.to_text() and "east position error [m]" in b.to_markdown()
    rows = list(csv.DictReader(io.StringIO(b.to_csv(level="term"))))
    assert float(rows[1]["pos_E"]) == 1.2e-17 and float(rows[0]["pos_N"]) == 3.4e-17
    doc = json.loads(b.to_json(level="term"))
    assert doc["rows"][1]["pos_E"] == 1.2e-17


def test_budget_headers_in_words(capsys):
    assert main(["budget", SIX, "--times", "1h"]) == 0
    out = capsys.readouterr().out
    headers, rows = table(out, "t = 3600 s")
    assert headers[0] == "source"
    assert [h.replace("deterministic | 1-sigma", "").strip() for h in headers[1:]] == [
        "east position error [m]", "north position error [m]", "horizontal position error [n mile]",
        "heading error [arcsec]"]
    assert all(h.endswith("deterministic | 1-sigma") for h in headers[1:])
    assert rows[-1][0] == "total" and not MACHINE_NAME.search(out)


def test_integrals_print_round_off_as_zero_json_keeps_it(capsys):
    """The six-position scheme's horizontal bias integrals cancel: the
    quadrature of the closed form leaves ~1e-14 s of 600 s, printed as 0;
    the JSON keeps the computed values."""
    six = model("schemes", "six_position.toml")
    assert main(["integrals", six, "--json"]) == 0
    recs = {(r["term"], r["mode"]): r for r in json.loads(capsys.readouterr().out)["rows"]}
    assert 0 < abs(recs[("gyro_bias_x", "rest")]["integral"][1]) < 1e-12
    assert main(["integrals", six]) == 0
    out = capsys.readouterr().out
    row = next(ln for ln in out.splitlines() if ln.startswith("gyro_bias_x "))
    assert "[ 0.0000e+00,  0.0000e+00,  0.0000e+00]" in row
    numbers = [float(x) for x in re.findall(r"-?\d\.\d{4}e[+-]\d\d", out)]
    assert numbers and all(x == 0.0 or abs(x) > 1e-10 for x in numbers)


# ------------------------------------------------------------ integrals
def test_integrals_headers_have_units_and_a_line_explains_the_modes(capsys):
    assert main(["integrals", model("schemes", "joint_six_position.toml"), "--imu",
                 model("imu", "paper_imu1.toml")]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    for title, unit in (("bias terms", "[s]"), ("gyro scale factor", "[rad]"), ("accelerometer scale", "[m/s]")):
        headers, rows = table(out, title)
        assert headers[:3] == ["error term", "mode", f"cycle integral [x, y, z] {unit}"]
        assert all("[" in h for h in headers[2:]) and rows
    mode_lines = [ln for ln in lines if ln.startswith("mode: ")]
    assert len(mode_lines) == 2                     # one under each IMU's table
    for word in ("rest = ", "earth = ", "coupling = ", "Earth rate", "rotation"):
        assert word in mode_lines[0]
    assert lines[-1] == mode_lines[-1]


# ------------------------------------------------------------ check, kalman, loops, design
def test_check_headers(capsys):
    assert main(["check", model("schemes", "six_position.toml")]) == 0
    headers, rows = table(capsys.readouterr().out)
    assert headers == ["scheme or schedule", "mode", "claim: term cancelled", "residual [-]", "tolerance [-]",
                       "result"]
    assert rows and all(r[-1] == "ok" for r in rows)


def test_kalman_headers_have_units(capsys):
    assert main(["kalman", model("scenarios", "paper_joint_fixes.toml"), "--quiet", "--times", "1h,24h"]) == 0
    out = capsys.readouterr().out
    headers, rows = table(out, "time")
    assert headers == ["time [h]", "unaided [m]", "aided [m]", "aided [n mile]", "peak aided up to then [m]",
                       "heading 1-sigma [arcsec]", "horizontal velocity 1-sigma [m/s]"]
    assert len(rows) == 2 and not MACHINE_NAME.search(out)


def test_design_tables_have_units(capsys):
    assert main(["design", "fusion", model("schemes", "joint_six_position.toml")]) == 0
    out = capsys.readouterr().out
    headers, rows = table(out, "interval")
    assert headers == ["interval [s]", "weight of IMU 1 [-]", "weight of IMU 2 [-]"] and len(rows) == 16
    headers, rows = table(out, "criterion")
    assert headers == ["criterion", "unit", "design", "paper", "hold"]
    residual = next(r for r in rows if r[0] == "residual")
    assert residual[2:] == ["0", "0", "0"]              # ~1e-14 s of a 600 s cycle: round-off
    assert main(["design", "dwell", model("schemes", "four_position.toml")]) == 0
    assert "design - derivation = 0 s" in capsys.readouterr().out


# ------------------------------------------------------------ modes
def _wgs84_schuler(lat):
    """w_s = sqrt(g / sqrt(R_M R_N)) at height 0 from the WGS-84 constants
    (Somigliana normal gravity), written out here independently."""
    a, f = 6378137.0, 1.0 / 298.257223563
    e2 = f * (2.0 - f)
    s2 = math.sin(lat) ** 2
    rn = a / math.sqrt(1.0 - e2 * s2)
    rm = a * (1.0 - e2) / (1.0 - e2 * s2) ** 1.5
    ge, gp, b = 9.7803253359, 9.8321849378, a * (1.0 - f)
    k = (b * gp - a * ge) / (a * ge)
    g = ge * (1.0 + k * s2) / math.sqrt(1.0 - e2 * s2)
    return math.sqrt(g / math.sqrt(rm * rn))


@pytest.mark.parametrize("lat_deg", [45.0, 30.5])
def test_modes_sentence_numbers_are_the_foucault_split(capsys, lat_deg):
    """The eigen Schuler period differs from the textbook one because the
    Earth rate's vertical component Omega sin L splits the Schuler pair into
    w_F +- Omega sin L, w_F = sqrt(w_s^2 + (Omega sin L)^2): the printed
    numbers against that, computed here."""
    assert main(["modes", "--lat", str(lat_deg)]) == 0
    out = capsys.readouterr().out
    sentence = " ".join(out[out.index("Foucault coupling:"):].split("\n(")[0].split())
    lat = math.radians(lat_deg)
    ws, wz = _wgs84_schuler(lat), 7.292115e-5 * math.sin(lat)
    wf = math.sqrt(ws ** 2 + wz ** 2)
    per = lambda w: 2 * math.pi / w / 60.0                # noqa: E731  (min)
    m = re.search(r"Omega sin L = (\S+) rad/s .*?\((\S+) and (\S+) min; first order: w_s \+- Omega sin L, "
                  r"(\S+) and (\S+) min\).*?2 pi / w_F = (\S+) min.*? is (\S+) min shorter.*?2 pi / w_s = (\S+) min "
                  r"\(w_s = (\S+) rad/s\)", sentence)
    assert m, sentence
    vals = [float(x) for x in m.groups()]
    assert vals[0] == pytest.approx(wz, rel=1e-4)
    # w+- = w_F +- Omega sin L holds for R_M = R_N; R_M < R_N widens the split by ~1e-3 of Omega sin L
    assert vals[1] == pytest.approx(per(wf + wz), abs=4e-3) and vals[2] == pytest.approx(per(wf - wz), abs=4e-3)
    assert vals[3] == pytest.approx(per(ws + wz), abs=1e-3) and vals[4] == pytest.approx(per(ws - wz), abs=1e-3)
    assert vals[5] == pytest.approx(per(wf), abs=1e-3) and vals[7] == pytest.approx(per(ws), abs=1e-3)
    assert vals[6] == pytest.approx(per(ws) - per(wf), abs=2e-3) and vals[6] > 0
    assert vals[8] == pytest.approx(ws, rel=1e-5)
    # and they are the table's: the eigen Schuler, Schuler+ and Schuler- rows
    rows = {r[0]: r for r in table(out, "mode")[1]}
    assert float(rows["Schuler"][1].split()[0]) == pytest.approx(vals[5], abs=6e-4)
    assert float(rows["Schuler+"][1].split()[0]) == pytest.approx(vals[1], abs=6e-4)
    assert float(rows["Schuler"][4].split()[0]) == pytest.approx(vals[7], abs=6e-4)


def test_modes_harmonic_table_headers_and_round_off(capsys):
    assert main(["modes", model("schemes", "six_position.toml")]) == 0
    out = capsys.readouterr().out
    headers, rows = table(out, "response to")
    assert headers == ["harmonic n", "period [s]", "largest gain, gyro [m per rad/s]",
                       "largest gain, accel [m per m/s^2]", "position amplitude [m per deg/h]",
                       "position amplitude [m per ug]"]
    assert "horizontal 0, vertical (z bias) 1" in out        # the cycle mean of a horizontal bias: round-off


# ------------------------------------------------------------ Monte Carlo
def _mc_rows(out):
    headers, rows = table(out, "final error")
    return headers, {r[0]: [float(x) for x in r[1:]] for r in rows}


def test_monte_carlo_summary_mean_sigma_rms_and_linear_sigma(capsys, tmp_path):
    """Mean, standard deviation (about the mean, 1/N) and RMS (about zero)
    of the final errors over the runs, each as labelled (checked against the
    saved runs), RMS^2 = mean^2 + std^2, and the linear model's 1-sigma of
    the same scenario (a cheap fast-path propagation)."""
    from dataclasses import replace

    from rinscov.io.scenariofiles import load_scenario
    from rinscov.linear.propagate import propagate_scenario
    from rinscov.truth.results import MonteCarloResult
    nc = tmp_path / "mc.nc"
    assert main(["simulate", SIX, "--duration", "1h", "--rate", "10", "--monte-carlo", "4", "--quiet",
                 "--output", str(nc)]) == 0
    out = capsys.readouterr().out
    headers, rows = _mc_rows(out)
    assert headers == ["final error over the runs", "mean", "standard deviation", "RMS", "linear model 1-sigma"]
    x = MonteCarloResult.load(nc).final
    east = x[:, 0]
    mean, std, rms, lin = rows["east position error [m]"]
    assert mean == pytest.approx(east.mean(), abs=0.051) and std == pytest.approx(east.std(), abs=0.051)
    assert rms == pytest.approx(math.sqrt(np.mean(east ** 2)), abs=0.051)
    assert rms == pytest.approx(math.hypot(mean, std), abs=0.1)
    hz = np.hypot(x[:, 0], x[:, 1])
    assert rows["horizontal position error [m]"][2] == pytest.approx(math.sqrt(np.mean(hz ** 2)), abs=0.051)
    sc = load_scenario(SIX)
    ref = propagate_scenario(replace(sc, duration=3600.0), times=[3600.0], keep_covariance=False)
    assert lin == pytest.approx(math.sqrt(ref.y_var[-1, 0]), abs=0.051)
    assert rows["horizontal position error [m]"][3] == pytest.approx(ref.horizontal_sigma[-1], abs=0.051)
    assert "1-sigma" not in " ".join(headers[1:4])          # mean, std, RMS: no sigma mislabelled
    assert "sqrt(mean^2 + standard deviation^2)" in out and "RMS, not the standard deviation" in out
    # CEP50 / CEP95 of the runs (their median and 95th percentile) and of the linear error ellipse
    from rinscov.cep import cep
    m = re.search(r"CEP50 / CEP95 \[m\]: ([\d.]+) / ([\d.]+) over the runs.*; ([\d.]+) / ([\d.]+) from the linear",
                  out)
    assert m, out
    assert float(m.group(1)) == pytest.approx(np.quantile(hz, 0.5), abs=0.051)
    assert float(m.group(2)) == pytest.approx(np.quantile(hz, 0.95), abs=0.051)
    P = [[ref.y_var[-1, 0], ref.y_cov_EN[-1]], [ref.y_cov_EN[-1], ref.y_var[-1, 1]]]
    assert float(m.group(3)) == pytest.approx(cep(P, 0.5), abs=0.051)
    assert float(m.group(4)) == pytest.approx(cep(P, 0.95), abs=0.051)


def test_monte_carlo_summary_names_the_command_when_linear_is_not_cheap(capsys, monkeypatch):
    climain = importlib.import_module("rinscov.cli.main")
    monkeypatch.setattr(climain, "LINEAR_CHEAP_OPERATIONS", 0.0)
    assert main(["simulate", SIX, "--duration", "1h", "--rate", "10", "--monte-carlo", "2", "--quiet"]) == 0
    out = capsys.readouterr().out
    headers, _ = _mc_rows(out)
    assert headers == ["final error over the runs", "mean", "standard deviation", "RMS"]
    assert "not computed here" in out
    cmd = re.search(r"'rinscov (propagate \S+ --times \S+)' prints it", out).group(1).split()
    assert main(cmd + ["--quiet"]) == 0                      # the command it names works
    assert "1 requested output times" in capsys.readouterr().out


def test_simulate_single_run_headers(capsys):
    assert main(["simulate", SIX, "--duration", "2h", "--rate", "10", "--quiet"]) == 0
    out = capsys.readouterr().out
    headers, rows = table(out, "time")
    assert headers == ["time [h]", "east position error [m]", "north position error [m]",
                       "horizontal position error [n mile]"]
    assert [r[0] for r in rows] == ["1.00", "2.00"]


def test_durations_are_printed_in_the_unit_a_reader_expects(capsys):
    from rinscov.display import duration_text
    assert [duration_text(s) for s in (30.0, 60.0, 600.0, 3600.0, 5400.0, 259200.0)] == \
        ["30 s", "1 min", "10 min", "1 h", "1.5 h", "72 h"]
    assert main(["simulate", SIX, "--duration", "60s", "--rate", "10", "--quiet"]) == 0
    assert ": 1 min at 10 Hz" in capsys.readouterr().out


def test_scheduler_addresses_with_paths_are_accepted():
    climain = importlib.import_module("rinscov.cli.main")
    for ok in ("tcp://host:8786", "inproc://192.0.2.2/12008/1", "host:8786"):
        assert climain._scheduler(ok) == ok
    for bad in ("host", "tcp://", "inproc://", "ftp://h:1"):
        with pytest.raises(Exception, match="scheduler address"):
            climain._scheduler(bad)
