"""Benchmark of the truth Monte Carlo's local processes.

Prints (and with ``--json PATH`` writes):

* the measured start-up of a worker process (spawn, imports, loading the
  compiled kernels; median of three) and the truth throughput of one core,
  next to the constants the worker rule uses
  (:data:`rinscov.truth.montecarlo.START_SECONDS`,
  :data:`~rinscov.truth.montecarlo.SAMPLES_PER_SECOND`);
* 8 runs x 6 h of ``models/scenarios/paper_joint.toml`` (two IMUs, 100 Hz)
  with ``workers=1``, ``workers=2`` and automatic choice, each from a cold
  start (no worker started: the command line's case) and, for the processes,
  again on the started pool: wall and CPU time (this process and its
  children), medians of the repeats, and the ratio workers=2 / workers=1;
* 4 runs x 10 min with automatic choice (serial expected).

Compare ratios within one run: the machine may be busy.
Usage: ``.venv/bin/python scripts/bench_montecarlo.py [--repeats N] [--json out.json]``
"""
import argparse
import json
import multiprocessing
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import psutil

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)

from rinscov.io.scenariofiles import load_scenario  # noqa: E402
from rinscov.simulation import config_from_scenario  # noqa: E402
from rinscov.truth import montecarlo as mc  # noqa: E402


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


def start_up(config, repeats):
    """Wall time until a new worker has started and answered (median)."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        pool = ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=mc._start_worker, initargs=(config.replace(
                                       duration=config.output_interval),))
        pool.submit(os.getpid).result()
        times.append(time.perf_counter() - t0)
        pool.shutdown(wait=True)
    return statistics.median(times)


def timed(config, n_runs, workers, cold):
    if cold:
        mc.shutdown_pool()
    c0, t0 = cpu_seconds(), time.perf_counter()
    res = mc.monte_carlo(config, n_runs, workers=workers, seed=7)
    wall = time.perf_counter() - t0
    if cold:
        mc.shutdown_pool()           # the command line's exit: the workers end (and their CPU time is counted)
    return wall, cpu_seconds() - c0, res


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--json", help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    sc = load_scenario(os.path.join(ROOT, "models", "scenarios", "paper_joint.toml"))
    big = config_from_scenario(sc, seed=0, duration=6 * 3600.0)
    tiny = big.replace(duration=600.0)
    out = {}
    mc.monte_carlo(tiny, 1, workers=1, seed=0)                 # kernels loaded in this process
    st = start_up(big, args.repeats)
    t0 = time.process_time()
    mc.run_one(big, mc.np.random.SeedSequence(1))
    run_cpu = time.process_time() - t0
    rate = big.duration * big.sample_rate * len(big.imus) / run_cpu
    out["worker_start_s"], out["run_cpu_s"], out["samples_per_s"] = st, run_cpu, rate
    print(f"worker start-up {st:.2f} s wall (rule: {mc.START_SECONDS:g} s); one 6 h run {run_cpu:.2f} s CPU, "
          f"{rate / 1e6:.1f} M IMU samples/s (rule: {mc.SAMPLES_PER_SECOND / 1e6:g} M, "
          f"estimate {mc.run_seconds(big):.2f} s); {mc._cpus()} cores")
    rows = {}
    print(f"8 runs x 6 h, {sc.name}, {big.sample_rate:g} Hz, {len(big.imus)} IMUs (median of {args.repeats})")
    cases = [("workers=1", 1, True), ("workers=2", 2, True), ("auto", None, True),
             ("workers=2, started pool", 2, False), ("auto, started pool", None, False)]
    ref = None
    for name, w, cold in cases:
        walls, cpus = [], []
        for _ in range(args.repeats):
            wall, cpu, res = timed(big, 8, w, cold)
            walls.append(wall)
            cpus.append(cpu)
            if ref is None:
                ref = res.errors
            assert (res.errors == ref).all(), name
        rows[name] = {"wall_s": statistics.median(walls), "cpu_s": statistics.median(cpus),
                      "executed_on": res.metadata["executed_on"]}
        print(f"  {name:24s} {rows[name]['wall_s']:6.2f} s wall {rows[name]['cpu_s']:6.2f} s CPU  "
              f"({rows[name]['executed_on']})")
    ratio = rows["workers=2"]["wall_s"] / rows["workers=1"]["wall_s"]
    warm = rows["workers=2, started pool"]["wall_s"] / rows["workers=1"]["wall_s"]
    print(f"  wall ratio workers=2 / workers=1: {ratio:.2f} cold, {warm:.2f} on the started pool; "
          f"auto / workers=1: {rows['auto']['wall_s'] / rows['workers=1']['wall_s']:.2f}")
    out["runs_8x6h"] = rows
    out["ratio_2_over_1"], out["ratio_2_over_1_started"] = ratio, warm
    mc.shutdown_pool()
    wall, cpu, res = timed(tiny, 4, None, True)
    out["tiny_4x10min"] = {"wall_s": wall, "cpu_s": cpu, "executed_on": res.metadata["executed_on"]}
    print(f"4 runs x 10 min, auto: {wall:.3f} s wall, {cpu:.3f} s CPU ({res.metadata['executed_on']})")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()
