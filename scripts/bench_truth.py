"""Benchmark and full-length checks of the nonlinear truth simulator.

Prints (and with ``--json PATH`` writes):

* throughput of generation + error injection + navigation, in IMU samples
  per second per core (CPU time, best of three), for a strapdown IMU, the
  6-position scheme and the joint scheme, with the paper's IMU errors and
  noises at 100 Hz;
* the wall time of a 72 h, 100 Hz, two-IMU joint run;
* the zero-error floor (largest position / attitude error over 72 h at
  100 Hz) for the 6-position scheme, the joint scheme and a ship sailing
  with attitude oscillation;
* the generation accuracy (largest per-sample increment error against the
  closed form and against a refined quadrature);
* the agreement with pyins over 24 h on constant biases;
* with ``--linear``: the cross-check against the linear model
  (:func:`rinscov.linear.propagate.propagate_scenario`, phi form) for every built-in
  scenario without aiding, deterministic errors, truth at 100 Hz, full
  duration (the issue's rule: position within 1 % or 10 m, attitude within
  1 % or 0.05 arcsec).

``--quick`` shortens every run (for a smoke test).

Usage: ``.venv/bin/python scripts/bench_truth.py [--quick] [--linear] [--only GLOB] [--json out.json]``
"""
import argparse
import json
import math
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, ROOT)
sys.path.insert(0, os.path.join(ROOT, "tests"))   # the python-ins reference

from rinscov import io as modelfiles  # noqa: E402
from rinscov.earth import ARCSEC, DEG, DEG_PER_H, NMI  # noqa: E402
from rinscov.imu import ImuErrors, SensorErrors  # noqa: E402
from rinscov.timeline import Timeline  # noqa: E402
from rinscov.truth import Motion, TruthConfig, simulate  # noqa: E402
from rinscov.truth.imugen import sensor_data  # noqa: E402
from rinscov.truth.simulate import _Run  # noqa: E402

from pyins_reference import compare_with_pyins  # noqa: E402

LAT = 30.0 * DEG
H72 = 72 * 3600.0


def model(path):
    return modelfiles.load(os.path.join(ROOT, "models", path))


def throughput(cfg, n=1 << 20, chunk=1 << 16, repeats=3):
    """Best CPU time per sample over ``repeats`` blocks of ``n`` samples."""
    run = _Run(cfg)
    run.step(0, 1000)                      # compile / load, warm caches
    i0, best = 1000, math.inf
    for _ in range(repeats):
        t0 = time.process_time()
        for k in range(0, n, chunk):
            run.step(i0 + k, chunk)
        best = min(best, (time.process_time() - t0) / n)
        i0 += n
    return 1.0 / best


def floor(cfg):
    t0 = time.perf_counter()
    r = simulate(cfg)
    return {"position_m": float(np.max(np.abs(r.position_error))),
            "horizontal_m": float(np.max(r.horizontal_position_error())),
            "attitude_rad": float(np.max(np.abs(r.attitude_error))),
            "velocity_mps": float(np.max(np.abs(r.velocity_error))),
            "wall_s": time.perf_counter() - t0}


def generation_accuracy(six):
    tl = Timeline(six)
    mo = Motion.rest(heading=0.4, pitch=0.01, roll=-0.02)
    cfg = TruthConfig(imus=(ImuErrors("0"),), scheme=six, latitude=LAT, duration=600.0, sample_rate=100.0,
                      output_interval=600.0, motion=mo)
    d = sensor_data(cfg)
    from rinscov import earth
    from rinscov.frames import dcm_from_euler_enu
    C = dcm_from_euler_enu(0.4, 0.01, -0.02)
    w_b, f_b = C.T @ earth.omega_ie_n(LAT), C.T @ np.array([0.0, 0.0, earth.gravity(LAT)])
    t = d["time"]
    idx = np.arange(0, len(t) - 1, 7)
    ew = ef = 0.0
    for i in idx:
        I = tl.integral_C_bp(t[i], t[i + 1])
        mount = np.zeros(3)
        for _n, k, sa, sb in tl.chunks(t[i], t[i + 1]):
            a = tl._angle_rate(np.array([k]), np.array([sa]))[0][0]
            b = tl._angle_rate(np.array([k]), np.array([sb]))[0][0]
            mount += tl.u_p[k] * (b - a)
        ew = max(ew, float(np.max(np.abs(d["dtheta"][i] - I.T @ w_b - mount))))
        ef = max(ef, float(np.max(np.abs(d["dv"][i] - I.T @ f_b))))
    osc = Motion.sailing(0.7, 12.0, roll_amplitude=0.15, pitch_amplitude=0.05, yaw_amplitude=0.03,
                         roll_period=7.0, pitch_period=5.0, yaw_period=11.0)
    c2 = cfg.replace(motion=osc)
    a, b = sensor_data(c2), sensor_data(c2.replace(quadrature_nodes=8, quadrature_subdivisions=8))
    return {"static_vs_closed_form_rad": ew, "static_vs_closed_form_mps": ef,
            "moving_vs_refined_rad": float(np.max(np.abs(a["dtheta"] - b["dtheta"]))),
            "moving_vs_refined_mps": float(np.max(np.abs(a["dv"] - b["dv"])))}


def linear_cross_check(quick, only="*"):
    """Truth against the linear model for the built-in scenarios (those
    whose file name matches the glob ``only``)."""
    import glob

    from rinscov.io.scenariofiles import load_scenario
    from rinscov.linear.propagate import propagate_scenario
    from rinscov.simulation import config_from_scenario
    from rinscov.truth import cross_check
    rows = {}
    for path in sorted(glob.glob(os.path.join(ROOT, "models", "scenarios", only + ".toml"))):
        name = os.path.splitext(os.path.basename(path))[0]
        sc = load_scenario(path)
        if getattr(sc, "aiding", None) is not None and sc.aiding.measurements:
            print(f"  {name}: aided (Kalman updates), not a truth-simulator case; skipped")
            continue
        cfg = config_from_scenario(sc, sample_rate=100.0, noise=False, seed=0,
                                   duration=2 * 3600.0 if quick else None)
        lin = propagate_scenario(sc, times=np.arange(0.0, cfg.duration + 1.0, 600.0), covariance=False,
                                 formulation="phi")
        t0 = time.perf_counter()
        cc = cross_check(cfg, lin.time, lin.y[:, :2], lin.y[:, 6:9])
        rows[name] = {"duration_h": cfg.duration / 3600, "ok": cc.ok, "truth_wall_s": time.perf_counter() - t0,
                      "max_truth_position_m": np.max(np.abs(cc.truth_position), axis=0).tolist(),
                      "position_difference_m": cc.position_difference.tolist(),
                      "position_tolerance_m": cc.position_tolerance.tolist(),
                      "max_truth_attitude_arcsec": (np.max(np.abs(cc.truth_attitude), axis=0) / ARCSEC).tolist(),
                      "attitude_difference_arcsec": (cc.attitude_difference / ARCSEC).tolist(),
                      "attitude_tolerance_arcsec": (cc.attitude_tolerance / ARCSEC).tolist()}
        print(f"  {name} ({cfg.duration / 3600:.0f} h): {'agree' if cc.ok else 'DISAGREE'}")
        print("    " + cc.table().replace("\n", "\n    "))
    return rows


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    ap.add_argument("--linear", action="store_true", help="also cross-check the linear model's scenarios")
    ap.add_argument("--only", default="*", help="with --linear: only the scenarios matching this glob "
                    "(e.g. 'ship_*'), and nothing else")
    ap.add_argument("--json", help="write the figures to this JSON file")
    args = ap.parse_args(argv)
    if args.only != "*":
        rows = linear_cross_check(args.quick, args.only)
        if args.json:
            with open(args.json, "w") as f:
                json.dump({"linear_cross_check": rows}, f, indent=1)
        return 0 if all(r["ok"] for r in rows.values()) else 1
    dur = 2 * 3600.0 if args.quick else H72
    six = model("schemes/six_position.toml")
    joint = model("schemes/joint_six_position.toml")
    imu1, imu2 = model("imu/paper_imu1.toml"), model("imu/paper_imu2.toml")
    zero = ImuErrors("zero")
    out = {}
    base = dict(latitude=LAT, sample_rate=100.0, output_interval=60.0, seed=1)

    print("throughput (generation + errors + navigation, CPU time, best of 3), paper IMU errors, 100 Hz")
    tp = {}
    for name, sch, imus, alg in (("strapdown", None, (imu1,), "two-sample"),
                                 ("six-position", six, (imu1,), "two-sample"),
                                 ("joint", joint, (imu1, imu2), "two-sample"),
                                 ("six-position three-sample", six, (imu1,), "three-sample")):
        cfg = TruthConfig(imus=imus, scheme=sch, duration=12 * 3600.0, algorithm=alg, **base)
        tp[name] = throughput(cfg, n=1 << (18 if args.quick else 20))
        print(f"  {name:28s} {tp[name] / 1e6:6.2f} M samples/s")
    out["throughput_samples_per_s"] = tp

    cfg = TruthConfig(imus=(imu1, imu2), scheme=joint, duration=dur, **base)
    t0 = time.perf_counter()
    r = simulate(cfg)
    wall = time.perf_counter() - t0
    out["joint_run"] = {"duration_h": dur / 3600, "wall_s": wall,
                        "max_horizontal_error_nmi": float(np.max(r.horizontal_position_error()) / NMI)}
    print(f"{dur / 3600:.0f} h, 100 Hz, two-IMU joint run (paper IMUs, noise): {wall:.1f} s wall, "
          f"max horizontal error {out['joint_run']['max_horizontal_error_nmi']:.3f} nmi")

    print(f"zero-error floor over {dur / 3600:.0f} h at 100 Hz")
    osc = Motion.sailing(0.6, 10.0, roll_amplitude=0.1, pitch_amplitude=0.05, yaw_amplitude=0.02,
                         roll_period=8.0, pitch_period=6.0, yaw_period=12.0)
    fl = {}
    for name, kw in (("six-position, at rest", dict(imus=(zero,), scheme=six)),
                     ("joint, at rest", dict(imus=(zero, zero), scheme=joint)),
                     ("six-position, sailing + oscillation, three-sample",
                      dict(imus=(zero,), scheme=six, motion=osc, algorithm="three-sample")),
                     ("six-position, sailing + oscillation, two-sample",
                      dict(imus=(zero,), scheme=six, motion=osc))):
        fl[name] = floor(TruthConfig(duration=dur, **base, **kw))
        f = fl[name]
        print(f"  {name:52s} position {f['position_m']:.2e} m, attitude {f['attitude_rad'] / ARCSEC:.2e}\" "
              f"({f['wall_s']:.1f} s)")
    out["zero_error_floor"] = fl
    four = model("schemes/four_position.toml")
    print(f"zero-error floor over {dur / 3600:.0f} h at lower sample rates (two-sample, at rest)")
    rates = {}
    for fs in (10.0, 1.0):
        for name, kw in (("six-position", dict(imus=(zero,), scheme=six)),
                         ("four-position", dict(imus=(zero,), scheme=four)),
                         ("joint", dict(imus=(zero, zero), scheme=joint))):
            f = floor(TruthConfig(duration=dur, **dict(base, sample_rate=fs), **kw))
            rates[f"{name}, {fs:g} Hz"] = f
            print(f"  {name:14s} {fs:4g} Hz  position {f['position_m']:.2e} m, "
                  f"attitude {f['attitude_rad'] / ARCSEC:.2e}\"")
    out["zero_error_floor_by_rate"] = rates

    ga = generation_accuracy(six)
    out["generation_accuracy"] = ga
    print("generation accuracy per sample (100 Hz): static vs closed form "
          f"{ga['static_vs_closed_form_rad']:.1e} rad, {ga['static_vs_closed_form_mps']:.1e} m/s; "
          f"sailing + oscillation vs refined quadrature {ga['moving_vs_refined_rad']:.1e} rad, "
          f"{ga['moving_vs_refined_mps']:.1e} m/s")

    hp = (6 if args.quick else 24) * 3600.0
    imu = ImuErrors("b", gyro=SensorErrors(bias=np.array([0.01, -0.007, 0.005]) * DEG_PER_H),
                    accel=SensorErrors(bias=[1e-4, -5e-5, 2e-5]))
    pc = TruthConfig(imus=(imu,), latitude=LAT, longitude=0.3, duration=hp, sample_rate=10.0, output_interval=60.0,
                     motion=Motion.rest(heading=0.5, pitch=0.02, roll=-0.03))
    t0 = time.perf_counter()
    cmp = compare_with_pyins(pc)
    out["pyins"] = {"duration_h": hp / 3600, "max_error_m": cmp.max_error, "max_difference_m": cmp.max_difference,
                    "relative": cmp.relative, "wall_s": time.perf_counter() - t0}
    print(f"pyins, {hp / 3600:.0f} h constant biases at 10 Hz: max error {cmp.max_error:.1f} m, "
          f"max difference {cmp.max_difference:.3g} m, relative {cmp.relative:.2e}")
    if args.linear:
        print("truth against the linear model (deterministic errors, truth at 100 Hz)")
        out["linear_cross_check"] = linear_cross_check(args.quick)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
    return out


if __name__ == "__main__":
    main()
