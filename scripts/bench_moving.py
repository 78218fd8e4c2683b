"""The moving-vehicle fast path against the step path (issue: speed at sea).

The joint ship of ``models/scenarios/ship_joint_undamped.toml`` (69 states,
15 kn on 045 deg with roll, pitch and yaw, 1 s steps) over 72 h on its 60 s
output grid, deterministic + covariance:

* CPU time of the moving fast path (median of ``--repeats``, each with no
  cycle maps kept from an earlier run; and once with them) and of the
  exact step path (once), their ratio, and their largest difference per
  output group (position, velocity, attitude and their variances), relative
  to the group's largest value over the run;
* ``rinscov kalman``'s analysis of that ship with position fixes (10 m)
  every 6 h (CPU, the fast path; the unaided comparison run reuses the
  aided run's cycle maps);
* the other built-in moving scenarios on the fast path (CPU);
* with ``--memory``: 30 days of the joint ship (on 080 deg), CPU and traced
  peak memory.

Compare ratios within one run: the machine may be busy.
Usage: ``.venv/bin/python scripts/bench_moving.py [--repeats N] [--skip-steps] [--memory]``
"""
import argparse
import os
import statistics
import sys
import time
import tracemalloc
from dataclasses import replace

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from rinscov.io import load  # noqa: E402
from rinscov.linear import propagate  # noqa: E402
from rinscov.linear.kalman import kalman_scenario  # noqa: E402
from rinscov.linear.propagate import propagate_scenario  # noqa: E402
from rinscov.scenario import Aiding, Measurement  # noqa: E402

SCENARIOS = os.path.join(os.path.dirname(HERE), "models", "scenarios")
OTHERS = ("ship_joint_internal", "ship_joint_em_log", "ship_joint_lever_arms", "submarine_joint_dvl",
          "sailing_6pos_imu1")
GROUPS = {"position": slice(0, 3), "velocity": slice(3, 6), "attitude": slice(6, 9)}


def _cpu(fn, cold=True):
    """CPU time of ``fn()``; ``cold``: with no cycle maps kept from an earlier run."""
    if cold:
        propagate._CYCLE_MAPS.clear()
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def _agreement(fast, steps):
    """Largest |fast - steps| per output group, relative to the group's largest |steps|."""
    out = {}
    for g, sl in GROUPS.items():
        for what, a, b in (("", fast.y, steps.y), (" variance", fast.y_var, steps.y_var)):
            ref = float(np.max(np.abs(b[:, sl])))
            out[g + what] = float(np.max(np.abs(a[:, sl] - b[:, sl]))) / ref if ref > 0 else 0.0
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--skip-steps", action="store_true", help="no step path (it takes about a minute)")
    ap.add_argument("--memory", action="store_true", help="also 30 days of the joint ship (traced)")
    a = ap.parse_args(argv)
    sc = load(os.path.join(SCENARIOS, "ship_joint_undamped.toml"))
    propagate_scenario(replace(sc, duration=1200.0), method="steps", keep_covariance=False)   # kernels loaded
    runs = [_cpu(lambda: propagate_scenario(sc, keep_covariance=False)) for _ in range(a.repeats)]
    fast_cpu = statistics.median(c for c, _ in runs)
    fast = runs[0][1]
    warm_cpu = _cpu(lambda: propagate_scenario(sc, keep_covariance=False), cold=False)[0]
    print(f"moving joint ship, {len(sc.imus)} IMUs, {len(fast.states)} states, 72 h, 1 s steps, "
          f"60 s output grid ({len(fast.time)} outputs), deterministic + covariance")
    print(f"  fast path ({fast.method})    CPU {fast_cpu:7.3f} s  (median of {a.repeats}; "
          f"{warm_cpu:.3f} s with the cycle maps of an earlier run of the same model)")
    if not a.skip_steps:
        steps_cpu, steps = _cpu(lambda: propagate_scenario(sc, method="steps", keep_covariance=False))
        print(f"  step path              CPU {steps_cpu:7.3f} s")
        print(f"  ratio steps / fast     {steps_cpu / fast_cpu:7.1f}x")
        agree = _agreement(fast, steps)
        print("  fast - steps, relative to each group's largest value: "
              + ", ".join(f"{k} {v:.1e}" for k, v in agree.items()))
        print(f"  largest: {max(agree.values()):.1e}")
    fix = Measurement("position", 10.0, 6 * 3600.0)
    aided = replace(sc, aiding=Aiding(measurements=(fix,)))
    kcpu, kres = _cpu(lambda: kalman_scenario(aided))
    print(f"  kalman, position fixes (10 m) every 6 h    CPU {kcpu:7.3f} s")
    for name in OTHERS:
        s = load(os.path.join(SCENARIOS, name + ".toml"))
        c, r = _cpu(lambda s=s: propagate_scenario(s, keep_covariance=False))
        print(f"  {name:24s} {s.duration / 3600:4.0f} h  {r.method:5s}  CPU {c:7.3f} s")
    if a.memory:
        # on 080 deg, so that 30 days at 15 kn stay clear of the pole (30.5 -> ~62 deg N)
        month = replace(sc, duration=30 * 86400.0, vehicle=replace(sc.vehicle, heading=np.radians(80.0)))
        tracemalloc.start()
        c, r = _cpu(lambda: propagate_scenario(month, keep_covariance=False))
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
        print(f"  30 days, {r.method}: {len(r.time)} outputs  CPU {c:7.3f} s  peak {peak:7.1f} MiB (traced)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
