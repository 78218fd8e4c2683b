"""Monte Carlo of the damped ships (truth, noise and log current on) against
the linear covariance: NEES of the horizontal position and velocity errors
inside its two-sided 95 % chi-square bounds (rinscov.truth.consistency).

Each run draws every constant IMU and log error from its stated sigma and
runs the sensors' and the log's noise (white noise, Gauss-Markov biases and
current, random walks) on its own seeded streams; the linear model propagates
the covariance of the same sources.

Two checks per scenario (mid-run and end), each at alpha = 0.025, so that a
consistent pair passes both with 95 % probability.  Record: a first version
with 50 runs failed once (internal damping, 2 h: mean NEES / 4 = 1.24, 2.4
sigma of its sampling spread); 200 runs of the same scenario (seed 77) gave
0.95 to 1.05 at every output and RMS / sigma within 7 % for every state, so
the pair is consistent and the run count was raised to 100 (the seed kept).
That 2 h version passed; CI runs 1 h (checks at 30 min and 1 h, two
damping time constants), which passed too, to keep CI under 15 minutes.
"""
from dataclasses import replace

import numpy as np
import pytest

from rinscov.io import load
from rinscov.linear.errormodel import ErrorModel
from rinscov.linear.propagate import propagate_scenario
from rinscov.simulation import config_from_scenario
from rinscov.truth import monte_carlo
from rinscov.truth.consistency import nees

from conftest import model

N_RUNS = 100
HOURS = 1.0
STATES = [0, 1, 3, 4]           # position E N, velocity E N (truth and OUTPUTS order)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ship_joint_internal", "ship_joint_em_log"])
def test_monte_carlo_matches_the_linear_covariance(name):
    sc = replace(load(model("scenarios", name + ".toml")), duration=HOURS * 3600.0)
    cfg = config_from_scenario(sc, sample_rate=100.0, noise=True, output_interval=1800.0)
    mc = monte_carlo(cfg, N_RUNS, workers=2, seed=2027)
    lin = propagate_scenario(sc, times=mc.time, covariance=True)
    m = ErrorModel(sc)
    H = np.stack([m.output_map(t) for t in mc.time])
    P = np.einsum("tij,tjk,tlk->til", H, lin.P, H)[:, STATES][:, :, STATES]
    for k in (len(mc.time) // 2, len(mc.time) - 1):        # mid-run and end
        res = nees(mc.errors[:, k][:, STATES], P[k], alpha=0.025)
        assert res.consistent, (name, mc.time[k], res.mean, res.lower, res.upper)
    # the spread is the damped one, not the undamped one's (the test has power)
    free = propagate_scenario(replace(sc, navigation=replace(sc.navigation, phases=(
        replace(sc.navigation.phases[0], horizontal="undamped"),)), log=None), times=mc.time, covariance=True)
    ratio = np.sqrt(free.y_var[-1, 3:5] / lin.y_var[-1, 3:5])
    assert np.all(ratio > 1.2) or np.all(ratio < 1 / 1.2), ratio
