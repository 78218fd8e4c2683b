import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(ROOT, "models")


def model(*parts):
    """Absolute path of a file under models/."""
    return os.path.join(MODELS, *parts)


@pytest.fixture(scope="session")
def paper_report(tmp_path_factory):
    """(folder, index.html) of the paper report, built once per test session
    (the report tests and the installed-wheel test share it)."""
    from rinscov.report import aided, paper, ship
    d = tmp_path_factory.mktemp("paper")
    # the ships' truth runs over 6 h here (the committed report's are 72 h: test_report_paper.py checks
    # its tables): 6 x 45 s of CPU would otherwise be most of the suite's longest test process; likewise
    # the real filter's Monte Carlo with fewer runs
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(ship, "TRUTH_HOURS", SUITE_SHIP_TRUTH_HOURS)
        mp.setattr(aided, "RUNS", SUITE_AIDED_RUNS)
        mp.setattr(aided, "RATE_CHECK", 10.0)
        mp.setattr(aided, "MARINE", SUITE_AIDED_MARINE)
        html = paper.build("paper", out_dir=str(d), use_cache=True, progress=False)
    return str(d), html


SUITE_SHIP_TRUTH_HOURS = 6.0
SUITE_AIDED_RUNS = 10
SUITE_AIDED_MARINE = (("ship_joint_em_log_fixes", 3.0, 3600.0), ("submarine_joint_dvl", 0.1, None))


@pytest.fixture(scope="session")
def short_paper_results():
    """Real :func:`rinscov.report.paper.compute` results with the truth runs,
    the Monte Carlo and the latitude sweep made small (same types and
    structure, shorter arrays: truth runs 6 h at 2 Hz, the ships' 1 h at
    2 Hz), computed once per test session."""
    import functools

    from rinscov import simulation
    from rinscov.linear import budget
    from rinscov.report import aided, paper, ship
    from rinscov.truth import montecarlo
    truth = simulation.truth_of_scenario

    def short_truth(sc, sample_rate=10.0, duration=None, **kw):      # 6 h at 2 Hz
        return truth(sc, sample_rate=2.0, duration=duration or 6 * paper.HOUR, **kw)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(paper, "MC_RUNS", 3)
        mp.setattr(paper, "MC_HOURS", 1.0)
        mp.setattr(paper, "MC_RATE_HZ", 2.0)
        mp.setattr(montecarlo, "monte_carlo", functools.partial(montecarlo.monte_carlo, workers=1))
        mp.setattr(budget, "reproduction_table", functools.partial(budget.reproduction_table, latitudes_deg=(30.0,)))
        mp.setattr(simulation, "truth_of_scenario", short_truth)
        mp.setattr(paper, "TRUTH_HOURS", 6.0)          # the paper scenarios' truth runs: 6 h at 2 Hz
        mp.setattr(paper, "TRUTH_RATE_HZ", 2.0)
        mp.setattr(ship, "TRUTH_HOURS", 1.0)         # the ships' truth runs: 1 h at 2 Hz, here
        mp.setattr(ship, "TRUTH_RATE_HZ", 2.0)
        mp.setattr(aided, "RUNS", 3)               # the real filter: 3 runs per interval, rate check at 10 Hz
        mp.setattr(aided, "RATE_CHECK", 10.0)
        mp.setattr(aided, "MARINE", (("ship_joint_em_log_fixes", 1.0, 1800.0), ("submarine_joint_dvl", 0.05, None)))
        return paper.compute()


@pytest.fixture
def rng():
    import numpy as np
    return np.random.default_rng(20261214)
