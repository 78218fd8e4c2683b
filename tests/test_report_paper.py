"""The paper report (the main job): builds, renders in a browser, and its
Markdown twin holds the same tables."""
import html as html_text
import json
import os
import re

import pytest

from rinscov.report import aided, paper, ship

from browser import chromium_path
from conftest import ROOT, SUITE_SHIP_TRUTH_HOURS

# The report build (~90 s) is the slowest fixture: make test runs it, make
# test-floors (library floors, not the report's numbers) does not; one test
# process builds it for these tests and test_wheel.py (pytest-xdist --dist loadgroup).
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("paper_report")]


@pytest.fixture(scope="module")
def report(paper_report):
    return paper_report


def test_headline_and_reproduction(report):
    d, _ = report
    head = json.load(open(os.path.join(d, "tables", "headline.json")))
    rows = {r[0]: r for r in head["rows"]}
    # the paper's numbers stand beside ours
    assert rows["joint, policy paper"][1] == 0.7 and rows["6-position, IMU 1"][1] == 2.3
    # the joint scheme beats a single RINS by a clear margin (docs/reproduction.md)
    assert rows["6-position, IMU 1"][2] > 3 * rows["joint, policy paper"][2]
    rep = json.load(open(os.path.join(d, "tables", "reproduction.json")))
    assert len(rep["rows"]) == 10          # 5 scenarios x 2 asymmetry readings
    eq = json.load(open(os.path.join(d, "tables", "equations.json")))
    assert [r[0] for r in eq["rows"]] == ["(12)", "(13)", "(16)", "(17)", "(18)", "(21)", "(22)"]
    assert all(r[4] == "equal" for r in eq["rows"])


def test_headline_says_plainly_what_is_not_reproduced(report):
    """Before any figure: the paper's 2.3 / 0.7 is not reproduced at the files'
    30.5 deg N, with rinscov's numbers; and the cases the text cites are rows
    of the sensitivity table."""
    d, html = report
    page = open(html).read()
    head = html_text.unescape(page[:page.index("<img")])
    assert "Not reproduced at the paper's settings" in head and "30.5 deg N" in head
    rows = {r[0]: r for r in json.load(open(os.path.join(d, "tables", "headline.json")))["rows"]}
    assert f"gives {rows['6-position, IMU 1'][2]:.1f} n mile for one RINS" in head
    assert f"and {rows['joint, policy paper'][2]:.1f} n mile for the joint scheme" in head
    sens = {r[0]: r for r in json.load(open(os.path.join(d, "tables", "sensitivity.json")))["rows"]}
    for case in ("latitude 10", "full-difference, latitude 18"):
        assert case in sens
        assert f"{sens[case][1]:.1f} / {sens[case][3]:.2f} n mile" in head
    # one RINS reaches the paper's 2.3 n mile near 18 deg with a full difference (docs/reproduction.md)
    assert abs(sens["full-difference, latitude 18"][1] - 2.3) < 0.1


def test_linear_and_truth_agree_over_72h(report):
    d, _ = report
    agr = json.load(open(os.path.join(d, "tables", "agreement.json")))
    assert len(agr["rows"]) == 25           # 5 scenarios x 5 quantities
    for r in agr["rows"]:
        assert r[5] <= r[6] and r[7] == "ok", r


def test_ship_section(report):
    """The joint scheme on a ship: every built-in marine scenario agrees with
    the truth by the paper scenarios' rule (the suite's runs are shorter than
    the committed report's 72 h), and the single-vs-joint table holds the
    three damping modes of the same ship."""
    d, html = report
    agr = json.load(open(os.path.join(d, "tables", "ship_agreement.json")))
    assert len(agr["rows"]) == 30           # 6 scenarios x 5 quantities
    assert f"{SUITE_SHIP_TRUTH_HOURS:g} h" in agr["title"]      # the suite's shorter truth runs
    for r in agr["rows"]:
        assert r[5] <= r[6] and r[7] == "ok", r
    cmp_ = json.load(open(os.path.join(d, "tables", "ship_comparison.json")))
    assert [r[0] for r in cmp_["rows"]] == ["undamped", "internal damping", "EM-log damping"]
    for r in cmp_["rows"]:
        assert r[3] == pytest.approx(r[1] / r[2]) and r[6] == pytest.approx(r[4] / r[5])
    assert "The joint scheme on a ship" in open(html).read()
    md = open(os.path.join(d, "report.md")).read()
    for fig in ("ship_single_vs_joint.png", "ship_linear_vs_truth.png"):
        assert f"]({fig})" in md and os.path.getsize(os.path.join(d, fig)) > 10_000


def test_committed_report_holds_the_72h_ship_comparison():
    """reports/paper as committed (make report): the ships against the 72 h
    truth at 25 Hz (three-sample), every row within the rule."""
    agr = json.load(open(os.path.join(ROOT, "reports", "paper", "tables", "ship_agreement.json")))
    assert "72 h" in agr["title"] and f"{ship.TRUTH_RATE_HZ:g} Hz, {ship.TRUTH_ALGORITHM}" in agr["title"]
    assert len(agr["rows"]) == 30
    for r in agr["rows"]:
        assert r[5] <= r[6] and r[7] == "ok", r
    assert {r[0] for r in agr["rows"]} == set(ship.TRUTH_SCENARIOS)


def test_committed_report_holds_the_real_filter_table():
    """reports/paper as committed: the real filter's Monte Carlo (100 runs per
    row) against the analysis, every fix interval, the mismatched filter and
    the two at sea; each row passes its family-wise 95 % test (every RMS,
    NEES and NIS band at 0.05 / (5 K), aided.familywise)."""
    tab = json.load(open(os.path.join(ROOT, "reports", "paper", "tables", "aided.json")))
    assert f"{aided.RUNS} Monte Carlo runs" in tab["title"] and len(tab["rows"]) == len(aided.INTERVALS_H) + 1
    assert "ignores asym" in tab["rows"][-1][0]
    for r in tab["rows"]:
        assert r[-1] == "yes", r
    sea = json.load(open(os.path.join(ROOT, "reports", "paper", "tables", "aided_marine.json")))
    assert [r[0] for r in sea["rows"]] == [m[0] + ".toml" for m in aided.MARINE]
    for r in sea["rows"]:
        assert r[4] > 0 and r[-1] == "yes", r
        mean, lo, hi = (float(x) for x in re.findall(r"\d+\.\d+", r[9]))
        assert lo <= mean <= hi, r


def test_committed_report_holds_the_mounting_and_turntable_tolerances():
    """reports/paper as committed: the joint scheme's 72 h 1-sigma grows with
    IMU 2's mounting error in every policy, and at each policy's closed-form
    limit it equals the single RINS's (recomputed here by a propagation, to
    0.5 %: the title's rounding); likewise the encoder and tilt limits of
    the turntable table; and the 72 h truth check holds its rule."""
    from rinscov.design import design_fusion
    from rinscov.earth import ARCSEC
    from rinscov.report import tolerances
    tab = json.load(open(os.path.join(ROOT, "reports", "paper", "tables", "tolerances.json")))
    assert [r[0] for r in tab["rows"]] == list(tolerances.POLICIES) + [tolerances.OPTIMAL]
    single = float(re.search(r"one 6-position RINS: ([\d.]+) n mile", tab["title"]).group(1))
    joint = tolerances._load(tolerances.JOINT)
    pol = {p: p for p in tolerances.POLICIES}
    pol[tolerances.OPTIMAL] = design_fusion(joint.schedule, objective="noise", imus=joint.imus).policy
    for r in tab["rows"]:
        vals = r[1:1 + len(tolerances.ERRORS_ARCSEC)]
        assert all(b >= a for a, b in zip(vals, vals[1:])), r
        assert tolerances._sigma(joint, pol[r[0]], r[-1] * ARCSEC) == pytest.approx(single, rel=5e-3)
    tt = json.load(open(os.path.join(ROOT, "reports", "paper", "tables", "tolerances_turntable.json")))
    for r in tt["rows"][:1] + tt["rows"][-1:]:
        assert r[2] > r[1] and r[5] > r[1], r
        for k, make in ((3, tolerances.encoder), (6, tolerances.tilt)):
            if r[k] != tolerances.BEYOND:
                assert tolerances._sigma(joint, pol[r[0]], 0.0, make(r[k] * ARCSEC)) == pytest.approx(
                    1.1 * r[1], rel=1e-6)
        assert tolerances._sigma(joint, pol[r[0]], 0.0, tolerances.tilt(r[7] * ARCSEC)) == pytest.approx(
            single, rel=5e-3)
        assert r[4] == tolerances.BEYOND          # the encoder never costs the joint scheme its advantage
    page = open(os.path.join(ROOT, "reports", "paper", "report.md")).read()
    assert "within the 1 % / 10 m / 0.05 arcsec rule" in page


def test_markdown_holds_every_table(report):
    d, html = report
    md = open(os.path.join(d, "report.md")).read()
    page = open(html).read()
    ids = re.findall(r'<table id="([^"]+)"', page)
    assert "headline" in ids and len(ids) >= 8
    for key in ids:
        title = json.load(open(os.path.join(d, "tables", key + ".json")))["title"]
        assert f"**{title}**" in md


def test_warm_run_reuses_the_cache(report, monkeypatch):
    """Unchanged inputs: nothing is recomputed or re-rendered."""
    d, html = report

    def boom(*a, **k):
        raise AssertionError("recomputed although the inputs did not change")
    monkeypatch.setattr(paper, "compute", boom)
    monkeypatch.setattr(paper, "render", boom)
    assert paper.build("paper", out_dir=d, use_cache=True, progress=False) == html


@pytest.mark.skipif(chromium_path() is None, reason="Debian's chromium is not installed "
                    "(apt-get install chromium); .ci/run installs it")
def test_report_renders_in_headless_chromium(report):
    from browser import inspect_page
    _, html = report
    r = inspect_page(html)
    assert r["console_errors"] == []
    assert r["images"] >= 15 and r["images_ok"]
    assert "headline" in r["ids"] and "2.3" in r["text"] and "0.7" in r["text"]
