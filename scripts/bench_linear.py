"""Benchmark: 72 h covariance propagation of the joint two-RINS model.

The model has 9 navigation states and the 60 sensor states of both IMUs
(paper section 4.1 sets, joint six-position schedule, policy ``paper``).
It is propagated to 1 h, 24 h and 72 h on the periodic fast path and step by
step at 1 s; the script prints both times and their ratio, and checks that
the two agree.  Target: fast path under 0.3 s.

Usage: ``python scripts/bench_linear.py [--repeat N] [--skip-steps]``
"""
import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from rinscov.io import load  # noqa: E402
from rinscov.linear.propagate import propagate_scenario  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="fast-path repetitions (best is shown)")
    ap.add_argument("--skip-steps", action="store_true", help="time the fast path only")
    args = ap.parse_args(argv)
    sc = load(os.path.join(os.path.dirname(HERE), "models", "scenarios", "paper_joint.toml"))
    times = np.array([0.0, 3600.0, 86400.0, 259200.0])
    t0 = time.perf_counter()
    propagate_scenario(sc, times=np.array([0.0, 600.0]))          # compile the kernels (numba)
    warm = time.perf_counter() - t0
    fast = []
    for _ in range(max(1, args.repeat)):
        t0 = time.perf_counter()
        rf = propagate_scenario(sc, times=times, method="fast")
        fast.append(time.perf_counter() - t0)
    n = len(rf.states)
    print(f"joint model: {n} states ({n - 9} sensor states), 72 h, covariance + deterministic")
    print(f"first call (kernel compilation or cache load): {warm:.2f} s")
    print(f"fast path (monodromy + repeated squaring): {min(fast):.3f} s (best of {len(fast)})")
    if args.skip_steps:
        return 0
    t0 = time.perf_counter()
    rs = propagate_scenario(sc, times=times, method="steps")
    steps = time.perf_counter() - t0
    print(f"step by step at {sc.step:g} s: {steps:.2f} s")
    print(f"ratio step-by-step / fast: {steps / min(fast):.0f}")
    dP = np.max(np.abs(rf.P[-1] - rs.P[-1])) / np.max(np.abs(rs.P[-1]))
    dx = np.max(np.abs(rf.x - rs.x)) / np.max(np.abs(rs.x))
    print(f"agreement at 72 h: covariance {dP:.1e}, deterministic {dx:.1e} (relative to the largest element)")
    print(f"72 h horizontal error: deterministic {rf.horizontal[-1] / 1852:.3f} n mile, "
          f"1-sigma {rf.horizontal_sigma[-1] / 1852:.3f} n mile")
    return 0


if __name__ == "__main__":
    sys.exit(main())
