"""Cost of the installation's error sources: hand-over, turntable, higher-order and flicker terms.

The paper's joint scheme (``paper_joint.toml``) over ``--hours`` (default
72 h), one process, CPU seconds, each against the plain scenario:

* the truth at ``--rate`` Hz (default 100), noise-free but for the last two
  rows (the flicker row compares with the one before it);
* the linear covariance propagation at the scenario's step (fast path).

Rows: plain; + IMU 2's mounting and both turntables (encoder harmonics,
axis tilt: 2 x 6 more states); + g-sensitivity, K2 and a temperature
profile on both IMUs (up to 2 x 15 more states); + a flicker gyro bias on
both IMUs (2 x 15 Gauss-Markov states).

Usage: ``.venv/bin/python scripts/bench_installation.py [--hours H] [--rate HZ] [--json out.json]``
"""
import argparse
import json
import os
import sys
import time
from dataclasses import replace

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from rinscov.earth import ARCSEC, DEG_PER_H  # noqa: E402
from rinscov.io import builtin, load  # noqa: E402
from rinscov.linear.errormodel import ErrorModel  # noqa: E402
from rinscov.linear.propagate import propagate_scenario  # noqa: E402
from rinscov.scenario import Temperature  # noqa: E402
from rinscov.simulation import truth_of_scenario  # noqa: E402
from rinscov.turntable import AxisErrors, Turntable  # noqa: E402


def _cpu(fn):
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def _variants(sc):
    tt = Turntable({"z": AxisErrors(encoder_harmonics=((1, 5 * ARCSEC, -3 * ARCSEC), (2, 2 * ARCSEC, 2 * ARCSEC)),
                                    tilt=(5 * ARCSEC, -4 * ARCSEC))})
    hand = replace(sc, mounting=((0.0, 0.0, 0.0), (10 * ARCSEC, -5 * ARCSEC, 20 * ARCSEC)), turntable=(tt, tt))
    G = np.array([[0.0, 0.001, 0.003], [-0.002, 0.0, 0.002], [0.001, 0.0, 0.002]]) * DEG_PER_H / 9.80665
    imus = tuple(replace(i, gyro=replace(i.gyro, g_sensitivity=G, bias_per_kelvin=[2e-4 * DEG_PER_H] * 3),
                         accel=replace(i.accel, k2=[1e-6, -1e-6, 2e-6], bias_per_kelvin=[2e-5] * 3))
                 for i in sc.imus)
    higher = replace(hand, imus=imus, temperature=Temperature(warmup_kelvin=5.0, cycle_kelvin=2.0))
    flick = replace(higher, imus=tuple(replace(i, gyro=replace(i.gyro, flicker=[0.002 * DEG_PER_H] * 3))
                                       for i in higher.imus))
    return [("plain", sc, False), ("+ mounting, turntables", hand, False), ("+ g, K2, temperature", higher, False),
            ("the same with noise", higher, True), ("+ flicker gyro bias", flick, True)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=72.0)
    ap.add_argument("--rate", type=float, default=100.0)
    ap.add_argument("--json")
    a = ap.parse_args()
    sc = load(os.path.join(str(builtin.models_dir()), "scenarios", "paper_joint.toml"))
    sc = replace(sc, duration=a.hours * 3600.0)
    # compile and warm every path once on a short run
    for _, v, _n in _variants(replace(sc, duration=600.0)):
        truth_of_scenario(v, sample_rate=a.rate, noise=True, output_interval=600.0)
        propagate_scenario(v, times=[0.0, 600.0])
    rows = []
    for name, v, noise in _variants(sc):
        tr = _cpu(lambda v=v, noise=noise: truth_of_scenario(v, sample_rate=a.rate, noise=noise,
                                                             output_interval=600.0))
        li = _cpu(lambda v=v: propagate_scenario(v, times=np.arange(0.0, v.duration + 1.0, 3600.0)))
        rows.append({"variant": name, "states": ErrorModel(v).n, "truth_cpu_s": tr, "linear_cpu_s": li})
    base = rows[0]
    print(f"paper joint scheme, {a.hours:g} h; truth at {a.rate:g} Hz; CPU seconds in one process")
    print(f"{'variant':26s} {'states':>6s} {'truth s':>9s} {'ratio':>6s} {'linear s':>9s} {'ratio':>6s}")
    for r in rows:
        r["truth_ratio"] = r["truth_cpu_s"] / base["truth_cpu_s"]
        r["linear_ratio"] = r["linear_cpu_s"] / base["linear_cpu_s"]
        print(f"{r['variant']:26s} {r['states']:6d} {r['truth_cpu_s']:9.2f} {r['truth_ratio']:6.2f} "
              f"{r['linear_cpu_s']:9.2f} {r['linear_ratio']:6.2f}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump({"hours": a.hours, "rate_hz": a.rate, "rows": rows}, f, indent=1)


if __name__ == "__main__":
    main()
