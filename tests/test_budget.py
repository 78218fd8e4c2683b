"""Error budgets: additivity, levels, rendering, the reproduction table."""
import csv
import io
import json
import math
from dataclasses import replace

import numpy as np
import pytest

from rinscov import earth
from rinscov import io as modelfiles
from rinscov.linear.budget import budget_scenario, reproduction_markdown, reproduction_table, with_asymmetry_convention
from rinscov.scenario import InitialErrors, Scenario

MODELS = "models"


@pytest.fixture(scope="module")
def joint_budget():
    """Joint scheme over 12 h with every kind of source: the 60 constants of
    both IMUs, ARW, VRW, Gauss-Markov and random walks, initial errors."""
    imu1 = modelfiles.load(f"{MODELS}/imu/paper_imu1.toml")
    imu2 = modelfiles.load(f"{MODELS}/imu/paper_imu2.toml")
    imu1 = replace(imu1, gyro=replace(imu1.gyro, bias_instability=np.full(3, 2e-4 * earth.DEG_PER_H),
                                      random_walk=np.full(3, 1e-12)))
    sched = modelfiles.load(f"{MODELS}/schemes/joint_six_position.toml")
    sc = Scenario("joint", (imu1, imu2), schedule=sched, latitude=math.radians(30), duration=43200.0,
                  initial=InitialErrors(attitude=[5e-6, 5e-6, 3e-5], velocity=0.01, position=[3.0, 4.0, 0.0]),
                  budget_times=(3600.0, 43200.0))
    return budget_scenario(sc)


def test_variances_and_deterministic_contributions_add_up(joint_budget):
    """Per-source variances (one covariance pass per noise source, plus the
    initial values through Phi) add up to the independently propagated total
    covariance; signed contributions add up to the deterministic error."""
    b = joint_budget
    ev, ed = b.additivity_error()
    assert ev < 1e-9 and ed < 1e-9
    assert b.total_var[-1, 0] > 0 and np.all(b.var >= -1e-30)


def test_sources_and_levels(joint_budget):
    b = joint_budget
    assert "imu1.gyro_bias_x" in b.sources and "imu2.accel_mis_zy" in b.sources
    assert {"imu1.arw", "imu1.vrw", "imu2.arw", "imu1.gyro_random_walk",
            "imu1.gyro_bias_instability", "initial.psi_U", "initial.dr_E"} <= set(b.sources)
    assert "initial.dv_U" not in b.sources        # fixed height: nothing to report
    for level in ("kind", "type"):
        names, det, var = b.grouped(level)
        np.testing.assert_allclose(det.sum(axis=0), b.det.sum(axis=0), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(var.sum(axis=0), b.var.sum(axis=0), rtol=1e-12)
    kinds = b.grouped("kind")[0]
    assert {"imu1.gyro_bias", "imu1.gyro_mis", "imu1.gyro_bias_instability", "initial.attitude",
            "initial.position"} <= set(kinds)
    assert {"gyro_bias", "arw", "initial.velocity"} <= set(b.grouped("type")[0])
    with pytest.raises(ValueError, match="level"):
        b.grouped("imu")


def test_horizontal_quantities(joint_budget):
    rows = joint_budget.table("kind")
    tot = [r for r in rows if r["source"] == "total"][-1]
    assert tot["pos_H"] == pytest.approx(math.hypot(tot["pos_E"], tot["pos_N"]))
    assert tot["pos_H_nmi"] == pytest.approx(tot["pos_H"] / 1852.0)
    assert tot["pos_H_sigma"] == pytest.approx(math.hypot(tot["pos_E_sigma"], tot["pos_N_sigma"]))


def test_renderings(joint_budget):
    b = joint_budget
    text = b.to_text()
    assert "imu2.gyro_bias" in text and "total" in text and "t = 43200 s" in text
    md = b.to_markdown()
    assert md.count("| **total** |") == 2
    rows = list(csv.DictReader(io.StringIO(b.to_csv(level="term"))))
    assert len(rows) == 2 * (len(b.sources) + 1)
    assert float(rows[0]["time_s"]) == 3600.0
    doc = json.loads(b.to_json())
    assert doc["quantities"]["att_U"] == "arcsec" and doc["times_s"] == [3600.0, 43200.0]


def test_asymmetry_convention_and_reproduction_rows():
    """The full-difference reading halves every asymmetric scale factor;
    the single-RINS error then drops (the asym-rotation coupling of paper
    eq. 18 is the largest term), the joint scheme is unchanged (stopped IMUs
    see no rotation rate)."""
    six = modelfiles.load(f"{MODELS}/scenarios/paper_6pos_imu1.toml")
    joint = modelfiles.load(f"{MODELS}/scenarios/paper_joint.toml")
    full = with_asymmetry_convention(six, "full-difference")
    np.testing.assert_allclose(full.imus[0].gyro.asym, six.imus[0].gyro.asym / 2)
    with pytest.raises(ValueError, match="convention"):
        with_asymmetry_convention(six, "third")
    short = {"six": replace(six, duration=7200.0), "joint": replace(joint, duration=7200.0)}
    rows = reproduction_table(short, latitudes_deg=(30.0,), time=7200.0)
    assert len(rows) == 4
    r = {(x["scenario"], x["convention"]): x for x in rows}
    assert r[("six", "full-difference")]["det_nmi"] < r[("six", "half-difference")]["det_nmi"]
    assert r[("joint", "full-difference")]["det_nmi"] == pytest.approx(r[("joint", "half-difference")]["det_nmi"],
                                                                       rel=0.05)
    assert all(x["max_det_nmi"] >= x["det_nmi"] - 1e-12 and x["sigma_nmi"] > 0 for x in rows)
    md = reproduction_markdown(rows)
    assert "L = 30 deg" in md and "full-difference" in md
