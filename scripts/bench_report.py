"""Wall time of the paper report, cold and warm.

Cold: a copy of the package without any compiled-code cache (numba writes
its cache next to the sources, so a fresh copy compiles everything) and an
empty output directory (no results cache); warm: the same command again (the
results cache and the compiled code are there).  Prints both wall times, the
CPU time of the processes, and the compute stages' cumulative seconds of the
cold run (the results' ``stage_seconds``).

    python scripts/bench_report.py            # the paper report, cold then warm
    python scripts/bench_report.py --keep     # and leave the copy in place

The machine is noisy (2 shared cores): run it on an otherwise idle machine.
"""
import argparse
import glob
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _run(copy: str, out: str) -> tuple[float, float]:
    """Wall and CPU (children's user + system) seconds of one report build."""
    env = dict(os.environ, PYTHONPATH=copy, OPENBLAS_NUM_THREADS="1")
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "rinscov", "report", "paper", "--out", out, "--quiet"], env=env,
                   cwd=copy, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _stages(out: str) -> dict[str, float]:
    """The cold run's cumulative stage seconds, from its results cache."""
    for path in glob.glob(os.path.join(out, "cache", "results-*.json")):
        with open(path) as f:
            data = json.load(f)["data"]
        for key, value in data["items"]:
            if key == "stage_seconds":
                return {k: float(v) for k, v in value["items"]}
    return {}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--keep", action="store_true", help="leave the package copy and the report in place")
    args = ap.parse_args()
    tmp = tempfile.mkdtemp(prefix="rinscov-bench-report-")
    try:
        copy = os.path.join(tmp, "src")
        shutil.copytree(os.path.join(ROOT, "rinscov"), os.path.join(copy, "rinscov"), symlinks=False,
                        ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
        out = os.path.join(tmp, "paper")
        cold = _run(copy, out)
        warm = _run(copy, out)
        print(f"paper report, cold (no compiled code, no results cache): {cold[0]:7.1f} s wall, "
              f"{cold[1]:7.1f} s CPU ({cold[1] / cold[0]:.2f} cores busy)")
        print(f"paper report, warm (both caches):                         {warm[0]:7.2f} s wall")
        print("cold run, cumulative seconds at the end of each compute stage:")
        previous = 0.0
        for name, t in _stages(out).items():
            print(f"  {name:14s} {t:7.1f}  (+{t - previous:5.1f})")
            previous = t
        if args.keep:
            print(f"kept: {tmp}")
    finally:
        if not args.keep:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
