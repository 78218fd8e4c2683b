"""Benchmark of the sweeps (``rinscov sweep``).

Prints (and with ``--json PATH`` writes), CPU time (this process and its
worker processes) and wall time of:

* a 1000-point sweep of sensor-error values on
  ``models/scenarios/paper_joint.toml`` (``imu1.gyro_bias_x`` x
  ``imu2.accel_scale`` x ``imu1.gyro_arw_z``, 10 values each, at the budget
  times): one propagation and its unit responses, then a weighted sum per
  point (target < 5 s), through the API and through the command line (a
  new process: imports and the kernels' loading included);
* a latitude x speed sweep of ``models/scenarios/ship_joint_undamped.toml``
  (72 h under way; latitude 0 to 50 deg x speed 5 to 20 kn, 200 points by
  default, ``--points N`` for a quicker run): one propagation per point (the
  moving fast path where it applies; the count on each path is printed), on
  ``--workers`` (default 2) local processes, forced (the rule of
  :func:`rinscov.parallel.choose_workers` would run them serially on a busy
  machine) (target < 2 min for 200 points on 2 cores);
* the start-up of one sweep worker process (spawn, imports, a first short
  propagation), next to :data:`rinscov.sweep.START_SECONDS`.

Compare ratios within one run: the machine may be busy.
Usage: ``.venv/bin/python scripts/bench_sweep.py [--points N] [--workers K] [--json out.json]``
"""
import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
import psutil

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from rinscov import parallel  # noqa: E402
from rinscov import sweep as sw  # noqa: E402
from rinscov.io.scenariofiles import load_scenario  # noqa: E402

DEG_H = math.radians(1.0) / 3600.0
KN = 1852.0 / 3600.0


def cpu_seconds():
    """CPU time of this process, its ended children and its live children."""
    me = psutil.Process()
    t = me.cpu_times()
    total = t.user + t.system + t.children_user + t.children_system
    for p in me.children(recursive=True):
        try:
            c = p.cpu_times()
            total += c.user + c.system
        except psutil.Error:
            pass
    return total


def timed(fn):
    c0, t0 = cpu_seconds(), time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, cpu_seconds() - c0, out


def imu_axes():
    return [sw.Axis("imu1.gyro_bias_x", tuple(np.linspace(0.0, 0.005, 10) * DEG_H),
                    tuple(f"{v:g} deg/h" for v in np.linspace(0.0, 0.005, 10)), "deg/h", DEG_H),
            sw.Axis("imu2.accel_scale", tuple(np.linspace(0.0, 50e-6, 10)),
                    tuple(f"{v * 1e6:g} ppm" for v in np.linspace(0.0, 50e-6, 10)), "ppm", 1e-6),
            sw.Axis("imu1.gyro_arw_z", tuple(np.linspace(0.0, 0.001, 10) * math.radians(1.0) / 60.0),
                    tuple(f"{v:g} deg/sqrt(h)" for v in np.linspace(0.0, 0.001, 10)), "deg/sqrt(h)",
                    math.radians(1.0) / 60.0)]


def grid(points):
    n_speed = 10 if points >= 20 else max(1, min(points, 2))
    n_lat = max(1, points // n_speed)
    lats = np.linspace(0.0, 50.0, n_lat)
    speeds = np.linspace(5.0, 20.0, n_speed)
    return [sw.Axis("latitude", tuple(np.radians(lats)), tuple(f"{v:g} deg" for v in lats), "deg",
                    math.radians(1.0)),
            sw.Axis("speed", tuple(speeds * KN), tuple(f"{v:g} kn" for v in speeds), "kn", KN)]


def start_up():
    """Wall time until a new sweep worker has run a short propagation."""
    sc = load_scenario(os.path.join(ROOT, "models", "scenarios", "paper_joint.toml"))
    pool = parallel.ProcessPool()
    t0 = time.perf_counter()
    ex = pool.get(1)
    ex.submit(sw._task, (sc, np.array([600.0]), ())).result()
    wall = time.perf_counter() - t0
    pool.shutdown()
    return wall


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=200, help="points of the ship's latitude x speed sweep")
    ap.add_argument("--workers", type=int, default=2, help="local worker processes of the ship's sweep")
    ap.add_argument("--json", help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    parallel.limit_blas_threads()
    out = {}
    scen = os.path.join(ROOT, "models", "scenarios", "paper_joint.toml")
    sc = load_scenario(scen)
    sw.sweep(sc, imu_axes()[:1], times=(3600.0,))                 # kernels loaded in this process
    wall, cpu, res = timed(lambda: sw.sweep(load_scenario(scen), imu_axes()))
    out["imu_1000"] = {"points": res.n_points, "wall_s": wall, "cpu_s": cpu, "propagations": res.meta["propagations"]}
    print(f"{res.n_points} sensor-error points of {sc.name} ({res.meta['propagations']} propagation): "
          f"{wall:.3f} s wall, {cpu:.3f} s CPU (API, scenario load included; target < 5 s)")
    with tempfile.TemporaryDirectory() as d:
        cmd = [sys.executable, "-m", "rinscov", "sweep", scen, "--set", "imu1.gyro_bias_x=0:0.005:10 deg/h",
               "--set", "imu2.accel_scale=0:50:10 ppm", "--set", "imu1.gyro_arw_z=0:0.001:10 deg/sqrt(h)",
               "--csv", os.path.join(d, "s.csv"), "--quiet"]
        env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
        t0 = time.perf_counter()
        before = psutil.Process().cpu_times()
        p = subprocess.run(cmd, env=env, capture_output=True, text=True)
        after = psutil.Process().cpu_times()
        wall_cli = time.perf_counter() - t0
        cpu_cli = (after.children_user + after.children_system) - (before.children_user + before.children_system)
        assert p.returncode == 0, p.stderr
    out["imu_1000_cli"] = {"wall_s": wall_cli, "cpu_s": cpu_cli}
    print(f"  the same through 'rinscov sweep ... --csv' (a new process): {wall_cli:.2f} s wall, {cpu_cli:.2f} s CPU")
    st = start_up()
    out["worker_start_s"] = st
    print(f"sweep worker start-up and a first short propagation: {st:.2f} s wall "
          f"(rule: START_SECONDS = {sw.START_SECONDS:g} s); {parallel.cpus()} cores")
    ship = load_scenario(os.path.join(ROOT, "models", "scenarios", "ship_joint_undamped.toml"))
    axes = grid(args.points)
    n = int(np.prod([len(a.values) for a in axes]))
    one_wall, one_cpu, _ = timed(lambda: sw.run_points([ship], ship.budget_times, workers=1))
    rule = parallel.choose_workers
    parallel.choose_workers = lambda n, s, workers=None, **kw: workers or 1      # the processes asked for
    try:
        wall, cpu, res = timed(lambda: sw.sweep(ship, axes, workers=args.workers))
    finally:
        parallel.choose_workers = rule
        sw.shutdown_pool()
    out["ship"] = {"points": n, "workers": args.workers, "wall_s": wall, "cpu_s": cpu,
                   "executed_on": res.meta["executed_on"], "methods": res.meta["methods"],
                   "one_propagation_s": one_cpu}
    print(f"{n} latitude x speed points of {ship.name} (72 h under way, one propagation each; the scenario's "
          f"own takes {one_cpu:.2f} s CPU): {wall:.1f} s wall, {cpu:.1f} s CPU on {res.meta['executed_on']}, "
          f"paths {res.meta['methods']} (target for 200 points on 2 cores: < 120 s)")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()
