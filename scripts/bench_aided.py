"""Cost of the closed-loop Kalman filter on the truth: aided against unaided.

The paper's joint scheme with position fixes every 12 h
(``paper_joint_fixes.toml``) over ``--hours`` (default 72 h) at ``--rate``
(default 100 Hz), one run each, in one process, CPU seconds:

* unaided: :func:`rinscov.truth.simulate` of the same configuration;
* aided: :meth:`rinscov.closedloop.ClosedLoop.run` (the filter's covariance
  recursion, the updates, the resets), first with the recursion computed
  (a single run) and then reusing it (a Monte Carlo's second and later runs
  in one process);
* the ratios aided / unaided.

Also, optionally (``--dvl-hours``), the DVL-aided submarine (an update every
5 s), whose recursion is the expensive part.

Usage: ``.venv/bin/python scripts/bench_aided.py [--hours H] [--rate HZ] [--dvl-hours H] [--json out.json]``
"""
import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from rinscov.closedloop import ClosedLoop  # noqa: E402
from rinscov.io import builtin, load  # noqa: E402
from rinscov.scenario import with_duration  # noqa: E402
from rinscov.simulation import config_from_scenario  # noqa: E402
from rinscov.truth import simulate  # noqa: E402


def _cpu(fn):
    t0 = time.process_time()
    out = fn()
    return time.process_time() - t0, out


def _case(name, hours, rate):
    sc = load(builtin.path("scenarios", f"{name}.toml"))
    sc = with_duration(sc, hours * 3600.0)
    cfg = config_from_scenario(sc, sample_rate=rate, seed=1)
    simulate(cfg.replace(duration=60.0))                # compile / load the kernels first
    free, _ = _cpu(lambda: simulate(cfg))
    cl = ClosedLoop(sc, cfg)
    first, fr = _cpu(lambda: cl.run())
    again, _ = _cpu(lambda: cl.run())
    return {"scenario": name, "hours": hours, "rate_hz": rate, "updates": len(fr.time),
            "unaided_s": free, "aided_first_s": first, "aided_again_s": again,
            "ratio_first": first / free, "ratio_again": again / free}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=72.0)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--dvl-hours", type=float, default=0.0)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    rows = [_case("paper_joint_fixes", a.hours, a.rate)]
    if a.dvl_hours > 0:
        rows.append(_case("submarine_joint_dvl", a.dvl_hours, a.rate))
    for r in rows:
        print(f"{r['scenario']}: {r['hours']:g} h at {r['rate_hz']:g} Hz, {r['updates']} updates")
        print(f"  unaided {r['unaided_s']:.2f} s CPU; aided {r['aided_first_s']:.2f} s (recursion computed), "
              f"{r['aided_again_s']:.2f} s (reused)")
        print(f"  aided / unaided: {r['ratio_first']:.3f} single run, {r['ratio_again']:.3f} per Monte Carlo run")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
