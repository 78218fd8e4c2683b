"""The closed-loop error-state filter on the nonlinear truth.

What is checked, and against what:

* the navigator's reset and the sensor compensation (the filter's two
  actuators) against their definitions: a reset by the current error leaves
  none; compensating a bias equals a run without it;
* the filter's own covariance against ``rinscov kalman`` (the analysis,
  whose optimal update is filterpy's; here the filter's own Joseph update);
* the real filter's true errors against its covariance over a seeded Monte
  Carlo: NEES and NIS inside their chi-square bands at every update, the
  Monte Carlo RMS inside the band of the predicted sigma, before and after
  each fix (the paper's joint scheme with fixes; Bar-Shalom et al. 2001,
  sec. 5.4);
* a mismatched filter: the consider analysis predicts the Monte Carlo RMS
  (the filter's own covariance does not), and an overconfident filter fails
  NEES, so the consistency test can fail.

Each test makes many band checks at once (one per update, before and after
it): a 95 % band per check would fail a correct filter now and then (12
checks: 46 % of seeds).  The checks of one test are therefore made at the
family-wise 95 % level (Bonferroni: ``alpha = 0.05 / checks`` each); the
failing cases fail by far more than that.
"""
from dataclasses import replace

import numpy as np
import pytest

from rinscov.closedloop import ClosedLoop, ClosedLoopError, monte_carlo_aided
from rinscov.io.scenariofiles import load_scenario
from rinscov.linear.kalman import kalman_scenario
from rinscov.scenario import Aiding, FilterModel, Measurement, with_duration
from rinscov.simulation import config_from_scenario
from rinscov.truth.simulate import TruthRun

from conftest import model

HOUR = 3600.0
RUNS = 40


def _paper(hours=6.0, interval=HOUR, sigma=10.0, filter_sigma=None, fm=None):
    sc = load_scenario(model("scenarios", "paper_joint_fixes.toml"))
    aid = Aiding((Measurement("position", sigma, interval, filter_sigma=filter_sigma),),
                 filter=fm if fm is not None else FilterModel())
    return replace(sc, duration=hours * HOUR, aiding=aid)


def _cfg(sc, rate=10.0):
    return config_from_scenario(sc, sample_rate=rate, seed=3, output_interval=600.0)


def test_reset_by_the_current_error_leaves_none():
    sc = _paper(hours=1.0)
    run = TruthRun(config_from_scenario(sc, sample_rate=10.0, seed=1, output_interval=600.0).replace(
        vertical="free", initial_attitude_error=(1e-4, -2e-4, 3e-4), initial_velocity_error=(0.1, -0.2, 0.05)))
    run.advance(3000 * 10)
    e = run.errors()
    assert np.hypot(e[1], e[2]) > 10.0 and np.max(np.abs(e[7:10])) > 1e-5      # something to remove
    run.correct(e[7:10], e[4:7], e[10], e[11], e[3])
    after = run.errors()
    # the attitude reset is exact to second order in phi (~1e-8 rad here): far below
    assert np.max(np.abs(after[1:7])) < 1e-9 and np.max(np.abs(after[7:10])) < 1e-12


def test_compensating_a_bias_equals_a_run_without_it():
    sc = _paper(hours=1.0)
    cfg = config_from_scenario(sc, sample_rate=10.0, seed=1, output_interval=600.0, noise=False)
    a = TruthRun(cfg)
    g = cfg.imus[0].gyro
    a.compensate(0, "gyro", bias=g.bias, scale=g.scale, asym=g.asym, misalignment=g.misalignment)
    a.advance(cfg.n_samples)
    imu0 = replace(cfg.imus[0], gyro=replace(g, bias=np.zeros(3), scale=np.zeros(3), asym=np.zeros(3),
                                             misalignment=np.zeros((3, 3))))
    b = TruthRun(cfg.replace(imus=(imu0,) + cfg.imus[1:]))
    b.advance(cfg.n_samples)
    assert np.max(np.abs(a.out[:, 1:] - b.out[:, 1:])) < 1e-12


def test_filter_covariance_is_the_analysis():
    sc = _paper(hours=4.0)
    fr = ClosedLoop(sc, _cfg(sc)).run()
    kr = kalman_scenario(sc)
    assert len(fr.time) == 4 and fr.rejected == 0
    for k, t in enumerate(fr.time):
        rec = kr._update_at(t)
        for P, ref in ((fr.P_prior[k], rec.prior_horizontal), (fr.P_post[k], rec.post_horizontal)):
            assert np.sqrt(P[6, 6] + P[7, 7]) == pytest.approx(ref, rel=1e-9)
    # the truth's record holds the error just after each fix
    i = np.searchsorted(fr.truth.time, fr.time)
    assert np.allclose(fr.truth.position_error[i, :2], fr.error_post[:, 6:8], atol=1e-9)


@pytest.fixture(scope="module")
def optimal_mc():
    sc = _paper()
    return sc, monte_carlo_aided(sc, _cfg(sc), RUNS, seed=5, workers=1)


def _alpha(mc, groups):
    """Per-check significance for a family-wise 5 % over ``groups`` x updates checks."""
    return 0.05 / (groups * len(mc.time))


def test_real_filter_is_consistent(optimal_mc):
    sc, mc = optimal_mc
    assert mc.n_runs == RUNS and len(mc.time) == 6
    a = _alpha(mc, 5)
    # a fixed vertical channel: dv_U and dr_U are not states with a variance
    assert list(mc.nav_index()) == [0, 1, 2, 3, 4, 6, 7]
    kr = kalman_scenario(sc)
    for side in ("prior", "post"):
        b = mc.nees(side, alpha=a)
        assert np.all(b.inside), (side, b.value, b.lower[0], b.upper[0])
        pred = np.array([np.diag(getattr(kr._update_at(t), f"{side}_var")[:2]) for t in mc.time])
        h = mc.horizontal_rms(side, predicted=pred, alpha=a)
        assert np.all(h.inside), (side, h.value, h.lower, h.upper)
    assert np.all(mc.nis_band(alpha=a).inside)
    # the fixes do something: after them the error is about the fix sigma, before them ten times more
    assert np.all(mc.horizontal_rms("post").value < 20.0) and np.all(mc.horizontal_rms("prior").value > 100.0)


def test_overconfident_filter_fails_the_consistency_test():
    """The same runs with a filter that believes its fixes to 2 m when they
    are good to 10 m: its post-fix NEES leaves its band at every fix.  Its
    NIS does not: the innovation is dominated by the prior error of ~150 m,
    which the filter has right."""
    sc = _paper(filter_sigma=2.0)
    mc = monte_carlo_aided(sc, _cfg(sc), 20, seed=5, workers=1)
    a = _alpha(mc, 2)
    # the two horizontal position states are 5x larger than it believes: NEES ~ 5 + 2 x 25 = 55 of 7
    assert np.all(mc.nees("post", alpha=a).value > 2 * mc.nees("post", alpha=a).upper)
    assert np.all(mc.nis_band(alpha=a).inside)


@pytest.mark.parametrize("fm", [FilterModel(ignores=("asym",)), FilterModel(sigma_scale=0.3)],
                         ids=["ignores-asymmetry", "sigmas-x0.3"])
def test_consider_analysis_predicts_the_mismatched_filter(fm):
    sc = _paper(fm=fm)
    mc = monte_carlo_aided(sc, _cfg(sc), RUNS, seed=7, workers=1)
    kr = kalman_scenario(sc)
    assert kr.consider
    a = _alpha(mc, 2)
    true_var = {}
    for side in ("prior", "post"):
        true_var[side] = np.array([getattr(kr._update_at(t), f"{side}_var")[:2] for t in mc.time])
        h = mc.horizontal_rms(side, predicted=np.array([np.diag(v) for v in true_var[side]]), alpha=a)
        assert np.all(h.inside), (side, h.value, h.lower, h.upper)
    if fm.sigma_scale != 1.0:
        # the filter's own belief is far from the truth, and NEES says so
        own = np.sqrt(mc.P_prior[0, :, 6, 6] + mc.P_prior[0, :, 7, 7])
        assert np.all(own < 0.5 * np.sqrt(true_var["prior"].sum(axis=1)))
        assert np.all(mc.nees("prior").value > mc.nees("prior").upper)


def test_gate_rejects_what_it_should():
    """A filter that believes its sensors three times better than they are,
    with a 99 % gate: the fix sets whose NIS exceeds chi2_2(0.99) = 9.21
    are rejected and leave the covariance and the error as they were."""
    sc = _paper(fm=FilterModel(sigma_scale=0.3))
    fr = ClosedLoop(sc, _cfg(sc), gate=0.99).run(seed_sequence=np.random.SeedSequence(0))
    assert np.array_equal(~fr.accepted, fr.nis > 9.2103)
    assert 0 < fr.rejected < len(fr.time)
    for k in np.flatnonzero(~fr.accepted):
        assert np.array_equal(fr.P_post[k], fr.P_prior[k]) and np.array_equal(fr.var_post[k], fr.var_prior[k])
        assert np.array_equal(fr.error_post[k], fr.error_prior[k])


def test_refuses_what_it_cannot_run():
    ship = load_scenario(model("scenarios", "ship_joint_internal.toml"))
    ship = replace(ship, aiding=Aiding((Measurement("position", 10.0, 6 * HOUR),)))
    with pytest.raises(ClosedLoopError, match="damping-loop"):
        ClosedLoop(ship, config_from_scenario(ship, sample_rate=10.0))
    sc = _paper()
    with pytest.raises(ClosedLoopError, match="probability"):
        ClosedLoop(sc, _cfg(sc), gate=1.5)
    odd = replace(sc, aiding=Aiding((Measurement("position", 10.0, 1234.56),)))
    with pytest.raises(ClosedLoopError, match="inside a sample interval"):
        ClosedLoop(odd, config_from_scenario(odd, sample_rate=1.0, output_interval=600.0))


def _marine(name, hours, interval):
    sc = with_duration(load_scenario(model("scenarios", f"{name}.toml")), hours * HOUR)
    m = sc.aiding.measurements[0]
    return replace(sc, aiding=replace(sc.aiding, measurements=(replace(m, interval=interval),)))


@pytest.mark.slow
@pytest.mark.parametrize("name, hours, interval", [("ship_joint_em_log_fixes", 6.0, HOUR),
                                                   ("submarine_joint_dvl", 0.5, 5.0)],
                         ids=["em-log-ship-fixes", "dvl-submarine"])
def test_real_filter_at_sea_is_consistent(name, hours, interval):
    """The EM-log damped ship with fixes (the filter also estimates the
    log's scale, alignment, bias and the sea current, and resets them) and
    the submarine on its DVL every 5 s (360 updates): the real filter's
    errors against its covariance, as for the paper's scheme."""
    sc = _marine(name, hours, interval)
    mc = monte_carlo_aided(sc, _cfg(sc), RUNS, seed=11, workers=2)
    assert any(s.startswith("log.") for s in mc.states)
    a = _alpha(mc, 5)
    for side in ("prior", "post"):
        assert np.all(mc.nees(side, alpha=a).inside), (side, mc.nees(side).value)
        assert np.all(mc.horizontal_rms(side, alpha=a).inside), side
    assert np.all(mc.nis_band(alpha=a).inside)
    # the log's errors (those the log file gives a sigma) are estimated: the filter's variance of
    # them only shrinks, and some clearly (the states it resets in the truth's log)
    logs = [i for i, s in enumerate(mc.states) if s.startswith("log.") and mc.var_prior[0, 0, i] > 0]
    assert np.all(mc.var_post[0, -1, logs] <= mc.var_prior[0, 0, logs] * (1 + 1e-12))
    assert any(mc.var_post[0, -1, i] < 0.9 * mc.var_prior[0, 0, i] for i in logs)


def test_outages_and_the_gate_from_a_file(tmp_path):
    text = open(model("scenarios", "paper_joint_fixes.toml")).read().replace('"../', '"' + model("") + '/')
    text = text.replace('duration = "72 h"', 'duration = "12 h"').replace('interval = "12 h"', 'interval = "1 h"')
    text = text.replace("[aiding.position]", "[aiding]\ngate = \"99.9 %\"\n\n[aiding.position]")
    text += 'outages = [["3.5 h", "6 h"], ["8.5 h", "9 h"]]\n'
    p = tmp_path / "outage.toml"
    p.write_text(text)
    sc = load_scenario(p)
    assert sc.aiding.gate == pytest.approx(0.999)
    times = sc.aiding.measurements[0].times(sc.duration) / HOUR
    assert list(times) == [1, 2, 3, 7, 8, 10, 11, 12]      # both ends of an outage are inside it
    # the analysis and the real filter see the same fixes
    kr = kalman_scenario(sc, unaided=False)
    fr = ClosedLoop(sc, _cfg(sc)).run()
    assert [u.time for u in kr.updates] == list(fr.time) == list(times * HOUR)
    assert fr.metadata["gate"] == pytest.approx(0.999)


def test_simulate_runs_the_filter(tmp_path, capsys):
    from rinscov.cli.main import main
    fixes = model("scenarios", "paper_joint_fixes.toml")
    assert main(["simulate", fixes, "--duration", "24h", "--rate", "5", "--quiet", "--monte-carlo", "8",
                 "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "closed-loop Kalman filter (69 psi states) on position every 12 h; 8 Monte Carlo runs" in out
    assert "NEES: mean over the runs" in out and "95 % band" in out and "gate: none" in out
    lines = [ln.split() for ln in out.splitlines() if ln.strip().startswith(("12 h", "24 h"))]
    assert len(lines) == 2
    # a mismatched filter: the analysis' prediction of the true error beside the filter's own belief
    p = tmp_path / "consider.toml"
    p.write_text(open(fixes).read().replace('"../', '"' + model("") + '/') + "\n[aiding.filter]\nsigma_scale = 0.3\n")
    assert main(["simulate", str(p), "--duration", "24h", "--rate", "5", "--quiet", "--monte-carlo", "4",
                 "--workers", "1"]) == 0
    out = capsys.readouterr().out
    assert "(RMS: the band of the analysis's 1-sigma)" in out and "'rinscov kalman' predicts" not in out
    rows = [ln.split() for ln in out.splitlines() if ln.strip().startswith(("12 h", "24 h"))]
    kr = kalman_scenario(load_scenario(p), unaided=False)
    # tokens: "12", "h", then RMS / filter / analysis before, the same after, NEES before and after, NIS
    assert float(rows[0][4]) == pytest.approx(kr._update_at(12 * HOUR).prior_horizontal, abs=0.06)
    assert float(rows[0][3]) < 0.5 * float(rows[0][4])          # the filter believes far less error


def test_simulate_refuses_what_the_filter_cannot_run(tmp_path, capsys):
    from rinscov.cli.main import main
    text = open(model("scenarios", "ship_joint_internal.toml")).read().replace(
        '"../aids/', '"' + model("aids") + '/').replace('"../', '"' + model("") + '/')
    p = tmp_path / "internal_fixes.toml"
    p.write_text(text + '\n[aiding.position]\nsigma = "10 m"\ninterval = "6 h"\n')
    assert main(["simulate", str(p), "--rate", "5", "--duration", "6h", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "damping-loop states" in err and "--free-inertial" in err and str(p) in err
    assert main(["simulate", str(p), "--rate", "5", "--duration", "1h", "--quiet", "--free-inertial"]) == 0


def test_reset_on_fix_in_the_analysis_and_the_real_filter():
    """reset = true: the position is set to the fix.  In the analysis the
    post-fix position variance is the fix's, sigma^2 per axis, exactly, and
    every other output keeps its prior variance (K = H^T (H H^T)^-1 touches
    only the measured states); the real filter's Monte Carlo agrees with it,
    and errs more before the next fix than the Kalman filter, which also
    corrects heading and velocity."""
    sc = _paper()
    sc = replace(sc, aiding=replace(sc.aiding, measurements=(replace(sc.aiding.measurements[0], reset=True),)))
    kr = kalman_scenario(sc, unaided=False)
    for u in kr.updates:
        assert u.post_var[:2] == pytest.approx([100.0, 100.0], rel=1e-9)
        assert u.post_var[3:] == pytest.approx(u.prior_var[3:], rel=1e-12)
    # the psi-form reset gain (psi moves by -M dr_hat) against the phi form, where it is H^+ alone
    phi = kalman_scenario(sc, unaided=False, formulation="phi")
    for a, b in zip(kr.updates, phi.updates):
        assert a.prior_var == pytest.approx(b.prior_var, rel=1e-8) and a.post_var == pytest.approx(b.post_var, rel=1e-8)
    mc = monte_carlo_aided(sc, _cfg(sc), RUNS, seed=13, workers=1)
    a = _alpha(mc, 3)
    for side in ("prior", "post"):
        pred = np.array([np.diag(getattr(kr._update_at(t), f"{side}_var")[:2]) for t in mc.time])
        assert np.all(mc.horizontal_rms(side, predicted=pred, alpha=a).inside), side
    assert np.all(mc.nees("prior", alpha=a).inside)
    optimal = kalman_scenario(_paper(), unaided=False)
    assert kr._update_at(6 * HOUR).prior_horizontal > 1.2 * optimal._update_at(6 * HOUR).prior_horizontal


def test_a_reset_and_a_filtered_measurement_at_the_same_time_are_refused():
    from rinscov.linear.kalman import KalmanError
    sc = _paper()
    fix = sc.aiding.measurements[0]
    both = replace(sc, aiding=replace(sc.aiding, measurements=(fix, replace(fix, reset=True, interval=2 * HOUR))))
    with pytest.raises(KalmanError, match="reset and a filtered measurement fall at the same time, 7200 s"):
        kalman_scenario(both)
    with pytest.raises(Exception, match="cannot reset"):
        Measurement("velocity_log", 0.01, 5.0, reset=True)


def test_time_to_reach_a_level_after_a_fix():
    """The first crossing after the last fix of the analysis' horizontal
    1-sigma curve, interpolated: the curve there equals the level, and is
    below it everywhere from the fix to that time."""
    kr = kalman_scenario(_paper(hours=6.0), unaided=False)
    t0 = kr.updates[-2].time                                 # the 5 h fix: one hour to the next
    h = kr.horizontal_sigma
    for level in (50.0, 100.0, 150.0):
        dt = kr.time_to_reach(level, after=t0)
        assert dt is not None and 0 < dt < HOUR
        assert np.interp(t0 + dt, kr.time, h) == pytest.approx(level, rel=1e-9)
        inside = (kr.time > t0 + 1e-6) & (kr.time < t0 + dt - 1e-6)
        assert np.all(h[inside] < level)
    assert kr.time_to_reach(1e6, after=t0) is None           # not before the next fix
    assert kr.time_to_reach(1.0, after=t0) is None           # already above just after the fix


def test_largest_error_over_the_mission(optimal_mc):
    _, mc = optimal_mc
    peak = mc.largest_horizontal()
    E = mc.runs.errors
    assert peak.shape == (RUNS,)
    assert np.all(peak >= np.max(np.hypot(E[:, :, 0], E[:, :, 1]), axis=1))
    assert np.all(peak >= np.hypot(mc.error_prior[:, :, 6], mc.error_prior[:, :, 7]).max(axis=1))
