"""``rinscov report SCENARIO ...``: a report of scenario files written from
scratch (not in models/), with one command; browser-checked; cached; bad
input refused in one line."""
import json
import os

import pytest

from rinscov.cli.main import main
from rinscov.io import load
from rinscov.linear.propagate import propagate_scenario
from rinscov.report import scenarios as scenario_report

from browser import chromium_path
from conftest import model

SHIP = """
# written from scratch: a frigate with one 6-position RINS, EM-log damped, a fix every 2 h
[scenario]
name = "my-frigate"
description = "a frigate at 12 kn on 100 deg near 40 N, one 6-position RINS, EM-log damped, a 10 m fix every 2 h"
imus = ["{imu1}"]
scheme = "{six}"
latitude = "40 deg"
longitude = "10 deg"
duration = "6 h"
budget_times = ["3 h", "6 h"]

[vehicle]
speed = "12 kn"
heading = "100 deg"

[vertical]
mode = "fixed"

[navigation]
horizontal = "external"

[aids.log]
file = "{log}"

[aiding.position]
sigma = "10 m"
interval = "2 h"
"""

PAIR = """
[scenario]
name = "my-pair"
description = "two RINS on the joint schedule, at rest at 20 S"
imus = ["{imu1}", "{imu2}"]
schedule = "{joint}"
policy = "hold"
latitude = "-20 deg"
duration = "6 h"

[vertical]
mode = "fixed"
"""


def _files(d):
    paths = dict(imu1=model("imu", "paper_imu1.toml"), imu2=model("imu", "paper_imu2.toml"),
                 six=model("schemes", "six_position.toml"), joint=model("schemes", "joint_six_position.toml"),
                 log=model("aids", "em_log.toml"))
    ship, pair = d / "frigate.toml", d / "pair.toml"
    ship.write_text(SHIP.format(**paths))
    pair.write_text(PAIR.format(**paths))
    return str(ship), str(pair)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    d = tmp_path_factory.mktemp("own")
    ship, pair = _files(d)
    out = d / "report"
    assert main(["report", ship, pair, "--compare", "--truth", "--rate", "10", "--out", str(out), "--quiet"]) == 0
    return out, ship, pair


def test_one_command_gives_the_whole_report(built):
    out, ship, pair = built
    summary = json.load(open(out / "tables" / "summary.json"))
    assert [r[0] for r in summary["rows"]] == ["my-frigate", "my-pair"]
    # the summary's numbers are the linear model's, run here directly
    for row, path in zip(summary["rows"], (ship, pair)):
        sc = load(path)
        r = propagate_scenario(sc, times=[0.0, sc.duration], covariance=True)
        assert row[2] == pytest.approx(r.horizontal[-1] / 1852.0, rel=1e-9)
        assert row[4] == pytest.approx(r.horizontal_sigma[-1] / 1852.0, rel=1e-9)
    frigate = summary["rows"][0]
    assert frigate[5] < 0.5 * frigate[4]          # a 10 m fix every 2 h: the aided sigma is far below the free one
    assert summary["rows"][1][5] == "-"           # no aiding
    aided = json.load(open(out / "tables" / "my-frigate_aided.json"))["rows"]
    assert 10 <= len(aided) <= 14 and aided[-1][0] == "6" and aided[-1][1] == pytest.approx(frigate[5])
    assert aided[-1][2] == pytest.approx(frigate[4], rel=1e-6)    # free inertial: the propagation's 1-sigma
    # the truth runs agree with the linear model by the paper report's rule
    for name in ("my-frigate", "my-pair"):
        rows = json.load(open(out / "tables" / f"{name}_agreement.json"))["rows"]
        assert len(rows) == 5 and all(r[7] == "ok" and r[5] <= r[6] for r in rows), rows
    # the claims of both schemes, and the joint schedule's for its policy
    claims = json.load(open(out / "tables" / "my-pair_claims.json"))["rows"]
    assert any("/ IMU 2 / hold" in r[0] for r in claims) and all(r[5] == "ok" for r in claims)
    md = open(out / "report.md").read()
    for fig in ("compare_horizontal.png", "my-frigate_timeline.png", "my-frigate_errors.png", "my-pair_timeline.png",
                "my-pair_errors.png"):
        assert f"]({fig})" in md and os.path.getsize(out / fig) > 5000
    for key in ("my-frigate_budget", "my-frigate_aided", "settings"):
        assert f"**{json.load(open(out / 'tables' / (key + '.json')))['title']}**" in md


def test_unchanged_inputs_reuse_the_cache_and_an_edit_recomputes(built, monkeypatch):
    out, ship, pair = built

    def boom(*a, **k):
        raise AssertionError("recomputed although nothing changed")
    monkeypatch.setattr(scenario_report, "compute", boom)
    args = ["report", ship, pair, "--compare", "--truth", "--rate", "10", "--out", str(out), "--quiet"]
    assert main(args) == 0
    # an option is an input: without --truth the key differs
    assert scenario_report.cache_key([ship, pair], {"truth": False, "rate_hz": 10.0, "compare": True}) != \
        scenario_report.cache_key([ship, pair], {"truth": True, "rate_hz": 10.0, "compare": True})
    # so is every file the scenario names (here the IMU file's content, through a copy)
    d = out.parent / "edited"
    d.mkdir()
    imu = d / "imu.toml"
    imu.write_text(open(model("imu", "paper_imu1.toml")).read())
    text = open(ship).read().replace(model("imu", "paper_imu1.toml"), str(imu))
    (d / "s.toml").write_text(text)
    k0 = scenario_report.cache_key([str(d / "s.toml")], {})
    imu.write_text(imu.read_text() + "\n# edited\n")
    assert scenario_report.cache_key([str(d / "s.toml")], {}) != k0


def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys):
    assert main(["report", model("imu", "paper_imu1.toml"), "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert "paper_imu1.toml" in err and "scenario files" in err and "Traceback" not in err
    assert main(["report", "paper", "--truth"]) == 2
    assert "--truth" in capsys.readouterr().err
    ship, _ = _files(tmp_path)
    assert main(["report", ship, "--truth", "--rate", "-5", "--out", str(tmp_path / "r")]) == 2
    assert "--rate" in capsys.readouterr().err
    assert not os.path.exists(tmp_path / "r" / "index.html")


@pytest.mark.skipif(chromium_path() is None, reason="Debian's chromium is not installed "
                    "(apt-get install chromium); .ci/run installs it")
def test_report_renders_in_headless_chromium(built):
    from browser import inspect_page
    out, _, _ = built
    r = inspect_page(str(out / "index.html"))
    assert r["console_errors"] == []
    assert r["images"] == 5 and r["images_ok"]
    assert {"summary", "my-frigate_claims", "my-frigate_budget", "my-frigate_aided", "my-frigate_agreement",
            "my-pair_claims", "settings"} <= set(r["ids"])
    assert "Scenario my-frigate" in r["text"] and "Scenario my-pair" in r["text"]


def test_plot_writes_a_figure_of_a_scenario_or_a_result(tmp_path, capsys, monkeypatch):
    ship, pair = _files(tmp_path)
    out = tmp_path / "s.png"
    assert main(["plot", pair, "--out", str(out)]) == 0 and out.stat().st_size > 5000
    run, mc = tmp_path / "run.nc", tmp_path / "mc.mat"
    assert main(["simulate", pair, "--duration", "1h", "--rate", "10", "--output", str(run), "--quiet"]) == 0
    assert main(["simulate", pair, "--duration", "1h", "--rate", "10", "--monte-carlo", "3", "--workers", "1",
                 "--output", str(mc), "--quiet"]) == 0
    for f in (run, mc):
        png = tmp_path / (f.name + ".png")
        assert main(["plot", str(f), "--out", str(png)]) == 0 and png.stat().st_size > 5000
    capsys.readouterr()
    # refused in one line, exit 2: no display for a window, not a PNG, not a scenario, no such file
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    for args, words in ((["plot", pair], "--out FILE.png"), (["plot", pair, "--out", "x.pdf"], ".png"),
                        (["plot", model("imu", "paper_imu1.toml"), "--out", str(tmp_path / "i.png")], "scenario"),
                        (["plot", str(tmp_path / "none.nc"), "--out", str(tmp_path / "n.png")], "no such file")):
        assert main(args) == 2
        err = capsys.readouterr().err
        assert words in err and "Traceback" not in err and err.count("\n") == 1, err


def test_every_figure_of_a_scenario_report_passes_the_figure_check(tmp_path):
    """The objective check (rinscov.report.figurecheck) on every figure a
    scenario report writes: single and joint scenarios, aiding, truth, the
    comparison."""
    import warnings

    from rinscov.report import figurecheck
    ship, pair = _files(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        path = scenario_report.build([ship, pair], out_dir=str(tmp_path / "r"), truth=True, rate=10.0, compare=True,
                                     progress=False)
    problems = [str(w.message) for w in caught if issubclass(w.category, figurecheck.FigureCheckWarning)]
    assert os.path.exists(path) and len([f for f in os.listdir(tmp_path / "r") if f.endswith(".png")]) == 5
    assert problems == [], "\n".join(problems)


def test_claims_left_over_in_physical_units(built):
    """The left-over column: the uncancelled cycle integral times the IMU's
    value over the cycle, in deg/h or ug (a z-bias integral of T seconds with
    0.01 deg/h is 0.01 deg/h; an x accelerometer integral of T with 10 ug,
    10 ug); the built-in schemes cancel what they claim, so it is round-off."""
    from rinscov.earth import DEG_PER_H, G0
    assert scenario_report._left_over([0.0, 0.0, 600.0], (2,), 0.01 * DEG_PER_H, 600.0, "gyro") == "0.01 deg/h"
    assert scenario_report._left_over([600.0, 5.0, 0.0], (0,), 10e-6 * G0, 600.0, "accel") == "10 ug"
    out, _, _ = built
    for name in ("my-frigate", "my-pair"):
        for r in json.load(open(out / "tables" / f"{name}_claims.json"))["rows"]:
            value, unit = r[6].split()
            assert unit == ("deg/h" if r[2].startswith("gyro") else "ug") and float(value) < 1e-9, r
