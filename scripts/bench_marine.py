"""Cost of the damped moving (marine) scenarios: linear model and truth.

For each built-in ship scenario (``ship_joint_*``: undamped, internally
damped, EM-log damped, EM-log damped with uncompensated lever arms), over
``--hours`` (default 6 h):

* linear: CPU time of the deterministic + covariance propagation on the
  scenario's 60 s output grid (the step path: the vehicle moves), and of
  the deterministic one alone;
* truth: CPU time of one 100 Hz run (noise on), and its sample throughput;
* the ratio linear / truth (the linear model should not be slower than the
  truth it approximates; today's moving-vehicle step path is).

Usage: ``.venv/bin/python scripts/bench_marine.py [--hours H] [--json out.json]``
"""
import argparse
import json
import os
import sys
import time
from dataclasses import replace

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from rinscov.io import builtin, load  # noqa: E402
from rinscov.linear.propagate import propagate_scenario  # noqa: E402
from rinscov.simulation import config_from_scenario  # noqa: E402
from rinscov.truth import simulate  # noqa: E402

NAMES = ("ship_joint_undamped", "ship_joint_internal", "ship_joint_em_log", "ship_joint_lever_arms")


def _cpu(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=6.0)
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    d = builtin.models_dir() / "scenarios"
    # compile the truth kernels once, outside the timings
    sc0 = replace(load(d / (NAMES[0] + ".toml")), duration=600.0)
    simulate(config_from_scenario(sc0, sample_rate=100.0))
    rows = []
    print(f"damped moving scenarios, {a.hours:g} h (CPU seconds; compare ratios within this run)")
    print(f"{'scenario':<22s} {'linear det+cov':>15s} {'linear det':>11s} {'truth 100 Hz':>13s} "
          f"{'truth Msample/s':>16s} {'linear/truth':>13s}")
    for name in NAMES:
        sc = replace(load(d / (name + ".toml")), duration=a.hours * 3600.0)
        t_cov, _ = _cpu(lambda: propagate_scenario(sc, covariance=True))
        t_det, _ = _cpu(lambda: propagate_scenario(sc, covariance=False))
        cfg = config_from_scenario(sc, sample_rate=100.0)
        t_tru, _ = _cpu(lambda: simulate(cfg))
        rate = cfg.n_samples * cfg.n_imu / t_tru / 1e6
        rows.append(dict(scenario=name, hours=a.hours, linear_cov_s=t_cov, linear_det_s=t_det, truth_s=t_tru,
                         truth_msamples_per_s=rate, ratio=t_cov / t_tru))
        print(f"{name:<22s} {t_cov:15.2f} {t_det:11.2f} {t_tru:13.2f} {rate:16.2f} {t_cov / t_tru:13.1f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
