"""Memory and time of long propagations on an output grid.

The static joint scenario (paper_joint.toml, 69 states) on its 60 s output
grid over 72 h, keeping the full covariance at every output time (``P``) and
keeping the output variances only (what ``rinscov propagate`` does), then
30 days and 365 days with the output variances only: CPU time and the
propagation's own peak memory (tracemalloc), and the ratio of the two 72 h
runs.  ``--moving`` adds 30 days of the sailing scenario (step by step; it
takes minutes).

Usage: ``.venv/bin/python scripts/bench_memory.py [--moving] [--skip-year]``
"""
import argparse
import os
import sys
import time
import tracemalloc
from dataclasses import replace

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from rinscov.io import load  # noqa: E402
from rinscov.linear.propagate import propagate_scenario  # noqa: E402

DAY = 86400.0


def _measure(sc, keep, trace):
    if trace:
        tracemalloc.start()
    t0 = time.process_time()
    r = propagate_scenario(sc, keep_covariance=keep)
    cpu = time.process_time() - t0
    peak = tracemalloc.get_traced_memory()[1] / 2**20 if trace else float("nan")
    if trace:
        tracemalloc.stop()
    return r, cpu, peak


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moving", action="store_true", help="also 30 days of the sailing scenario (minutes)")
    ap.add_argument("--skip-year", action="store_true")
    a = ap.parse_args(argv)
    models = os.path.join(os.path.dirname(HERE), "models", "scenarios")
    sc = load(os.path.join(models, "paper_joint.toml"))
    propagate_scenario(sc, times=np.array([600.0]))              # load the compiled kernels
    print("memory: static joint, 69 states, 60 s output grid (CPU: median of 3 untraced; peak: traced run)")
    rows = {}
    for label, s, keep in (("72 h, full P kept", sc, True), ("72 h, output variances", sc, False),
                           ("30 days, output variances", replace(sc, duration=30 * DAY), False),
                           ("365 days, output variances", replace(sc, duration=365 * DAY), False)):
        if a.skip_year and label.startswith("365"):
            continue
        reps = 3 if s.duration <= 3 * DAY else 1
        cpu = sorted(_measure(s, keep, False)[1] for _ in range(reps))[reps // 2]
        r, _, peak = _measure(s, keep, True)
        rows[label] = cpu
        print(f"  {label:<28} {len(r.time):7d} outputs  CPU {cpu:7.3f} s  peak {peak:8.1f} MiB")
    print(f"  ratio 72 h full P / output variances: {rows['72 h, full P kept'] / rows['72 h, output variances']:.1f}")
    if a.moving:
        sail = replace(load(os.path.join(models, "sailing_6pos_imu1.toml")), duration=30 * DAY, step=10.0)
        r, cpu, peak = _measure(sail, False, True)
        print(f"  sailing, 30 days at 10 s steps {len(r.time):7d} outputs  CPU {cpu:7.1f} s  peak {peak:8.1f} MiB")
    return 0


if __name__ == "__main__":
    sys.exit(main())
