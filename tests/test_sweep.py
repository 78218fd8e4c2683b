"""Sweeps (rinscov.sweep, rinscov sweep / compare): a sweep of sensor-error
values, computed from the unit responses of one propagation, equals
separate propagations of the changed scenario; the variance is the
quadratic form in the sigmas; dynamics points equal direct runs; the
command line's files, errors, engines; BLAS threads."""
import csv
import json
import math
import os
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from rinscov import parallel
from rinscov import sweep as sw
from rinscov.cli import main
from rinscov.io.scenariofiles import load_scenario
from rinscov.linear.budget import budget_scenario
from rinscov.linear.propagate import propagate_scenario

from conftest import ROOT, model

DEG_H = math.radians(1.0) / 3600.0
ARCSEC = math.radians(1.0 / 3600.0)
HOURS = (3600.0, 6 * 3600.0, 12 * 3600.0)


@pytest.fixture(scope="module")
def joint():
    """The paper's joint scenario at rest, over 12 h."""
    sc = load_scenario(model("scenarios", "paper_joint.toml"))
    return replace(sc, duration=12 * 3600.0, budget_times=HOURS)


def assert_close(got, want, rtol=1e-9):
    """``got`` equals ``want`` to ``rtol`` of the largest |want| of each
    output over the times (outputs no source reaches: to 1e-12 of the
    largest output)."""
    got, want = np.asarray(got), np.asarray(want)
    scale = np.max(np.abs(want), axis=0)
    scale = np.maximum(scale, 1e-12 * np.max(scale))
    err = np.max(np.abs(got - want) / scale)
    assert err <= rtol, err


def direct(sc, key, value, times):
    res = propagate_scenario(sw.variant(sc, [(key, value)]), times=times, keep_covariance=False)
    return res.y, res.y_var


@pytest.mark.parametrize("key, values", [
    ("imu1.gyro_bias_x", (0.0, 0.002 * DEG_H, -0.005 * DEG_H)),          # a constant
    ("imu2.accel_scale", (0.0, 1e-5, 4e-5)),                              # three constants at once
    ("imu1.gyro_mis_xz", (0.0, 5 * ARCSEC, -20 * ARCSEC)),                # a misalignment element
    ("imu2.gyro_arw_x", (0.0, 2e-3 * DEG_H * 60, 8e-3 * DEG_H * 60)),     # white noise on one axis
    ("imu1.accel_vrw", (0.0, 1e-5, 3e-5)),                                # white noise, three axes
    ("imu1.gyro_random_walk_y", (0.0, 1e-10, 4e-10)),                     # a random walk the file lacks
    ("imu2.gyro_bias_instability_z", (0.0, 1e-3 * DEG_H, 3e-3 * DEG_H)),  # Gauss-Markov states made for it
])
def test_sensor_value_sweep_equals_separate_propagations(joint, key, values):
    ax = sw.Axis(key, values, tuple(f"{v:g}" for v in values))
    res = sw.sweep(joint, [ax])
    assert res.meta["propagations"] == 1 and res.meta["linear_keys"] == [key]
    for p, v in enumerate(values):
        y, var = direct(joint, key, v, res.times)
        assert_close(res.det[p], y)
        assert_close(res.var[p], var)


def test_variance_is_the_quadratic_form_in_the_sigmas(joint):
    """var = v_rest + sum_e x_e^2 c_e against a covariance propagation with
    changed sigmas, and at the scenario's own values against the budget
    (its total and each source's contribution)."""
    p_gyro = sw.parameter("imu1.gyro_bias", joint)
    p_vrw = sw.parameter("imu2.accel_vrw_y", joint)
    elements = p_gyro.elements + p_vrw.elements
    r = sw.responses(joint, HOURS, elements)
    x = np.array([0.004 * DEG_H] * 3 + [2e-5])
    det, var = r.evaluate(x[None])
    changed = sw.variant(joint, [("imu1.gyro_bias", 0.004 * DEG_H), ("imu2.accel_vrw_y", 2e-5)])
    d = propagate_scenario(changed, times=HOURS, keep_covariance=False)
    assert_close(var[0], d.y_var)
    assert_close(det[0], d.y)
    # the quadratic form by hand: the rest plus each value squared times its unit variance
    assert np.allclose(var[0], r.rest_var + np.einsum("e,eti->ti", x * x, r.var), rtol=1e-14, atol=0)
    # at the scenario's values: the budget's total, and its per-source variances
    b = budget_scenario(joint, times=HOURS)
    det0, var0 = r.evaluate(r.base[None])
    assert_close(var0[0], b.total_var)
    assert_close(det0[0], b.total_det)
    for e, base, c in zip(elements[:3], r.base[:3], r.var[:3]):
        assert_close(base * base * c, b.var[b.sources.index(e.name)])


def test_latitude_sweep_points_equal_direct_runs(joint):
    lats = tuple(math.radians(v) for v in (10.0, 35.0, 60.0))
    res = sw.sweep(joint, [sw.Axis("latitude", lats, ("10 deg", "35 deg", "60 deg"), "deg", math.radians(1.0))],
                   workers=1)
    assert res.meta["propagations"] == 3 and res.meta["executed_on"] == "serial"
    for p, lat in enumerate(lats):
        d = propagate_scenario(replace(joint, latitude=lat), times=HOURS, keep_covariance=False)
        assert np.array_equal(res.det[p], d.y) and np.array_equal(res.var[p], d.y_var)


def test_mixed_sweep_on_a_moving_ship_equals_direct_runs():
    """Dynamics x sensor values on a ship under way (10 min, step path):
    one propagation per speed, the bias from its unit responses."""
    sc = load_scenario(model("scenarios", "ship_joint_undamped.toml"))
    sc = replace(sc, duration=600.0, budget_times=(300.0, 600.0))
    speeds = (3.0, 8.0)
    biases = (0.0, 30e-6 * 9.80665)
    res = sw.sweep(sc, [sw.Axis("speed", speeds, ("3 m/s", "8 m/s")),
                        sw.Axis("imu2.accel_bias_y", biases, ("0 ug", "30 ug"))], workers=1)
    assert res.shape == (2, 2) and res.meta["propagations"] == 2
    for p, (i, j) in enumerate(res.indices()):
        changed = sw.variant(sc, [("speed", speeds[i]), ("imu2.accel_bias_y", biases[j])])
        d = propagate_scenario(changed, times=res.times, keep_covariance=False)
        assert_close(res.det[p], d.y)
        assert_close(res.var[p], d.y_var)


def test_the_grid_is_in_c_order_and_keys_are_checked(joint):
    a = sw.Axis("imu1.gyro_bias_z", (0.0, 1e-9), ("0", "1e-9"))
    b = sw.Axis("latitude", (0.3, 0.5, 0.7), ("a", "b", "c"))
    res = sw.sweep(joint, [a, b], times=(3600.0,), workers=1)
    assert res.shape == (2, 3) and res.indices()[1] == (0, 1)
    d = propagate_scenario(sw.variant(joint, [("latitude", 0.5), ("imu1.gyro_bias_z", 1e-9)]), times=(3600.0,),
                           keep_covariance=False)
    assert_close(res.det[4], d.y)
    with pytest.raises(sw.SweepError, match="sets imu1.gyro_bias_z"):
        sw.sweep(joint, [sw.Axis("imu1.gyro_bias", (0.0,), ("0",)), a])
    with pytest.raises(sw.SweepError, match="does not use it"):
        sw.parameter("navigation.external.period", joint)
    with pytest.raises(sw.SweepError, match="unknown sweep key"):
        sw.parameter("imu1.gyro_wobble_x", joint)
    with pytest.raises(sw.SweepError, match="2 IMU"):
        sw.parameter("imu3.gyro_bias_x", joint)
    with pytest.raises(sw.SweepError, match="after the end"):
        sw.sweep(joint, [a], times=(13 * 3600.0,))


def test_values_forms():
    from rinscov.cli.sweep import parse_values
    vals, labels, unit, scale = parse_values("latitude", "10:60:6 deg", "angle")
    assert np.allclose(np.degrees(vals), [10, 20, 30, 40, 50, 60]) and unit == "deg" and labels[1] == "20 deg"
    vals, labels, unit, scale = parse_values("imu1.gyro_bias_x", "0.001,0.003 deg/h", "rate")
    assert np.allclose(np.array(vals) / DEG_H, [0.001, 0.003]) and math.isclose(scale, DEG_H)
    vals, _, unit, _ = parse_values("imu1.gyro_scale", "0,1:3:3 ppm", "ratio")
    assert np.allclose(vals, [0, 1e-6, 2e-6, 3e-6]) and unit == "ppm"
    vals, _, unit, _ = parse_values("navigation.internal.damping", "0.3:0.9:4", "ratio")
    assert np.allclose(vals, [0.3, 0.5, 0.7, 0.9]) and unit == ""
    vals, _, unit, _ = parse_values("speed", "10 kn, 5 m/s", "speed")
    assert np.allclose(vals, [10 * 1852 / 3600, 5.0]) and unit == "m/s"


def test_cli_writes_the_csv_rows_and_the_netcdf(tmp_path, capsys):
    path, nc, png = tmp_path / "s.csv", tmp_path / "s.nc", tmp_path / "s.png"
    rc = main(["sweep", model("scenarios", "paper_joint.toml"), "--set", "imu1.gyro_bias_x=0.001,0.003 deg/h",
               "--set", "latitude=20:40:3 deg", "--times", "1h,6h", "--csv", str(path), "--netcdf", str(nc),
               "--plot", str(png), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "sweep of 6 points, 3 propagations" in out and "imu1.gyro_bias_x" in out and "[deg/h]" in out
    assert "[n mile]" in out
    rows = list(csv.DictReader(path.open()))
    assert len(rows) == 2 * 3 * 2
    assert [(r["imu1.gyro_bias_x_deg/h"], r["latitude_deg"], r["time_s"]) for r in rows[:3]] == [
        ("0.001", "20", "3600"), ("0.001", "20", "21600"), ("0.001", "30", "3600")]
    sc = load_scenario(model("scenarios", "paper_joint.toml"))
    d = propagate_scenario(sw.variant(sc, [("latitude", math.radians(30.0)), ("imu1.gyro_bias_x", 0.003 * DEG_H)]),
                           times=(3600.0, 21600.0), keep_covariance=False)
    row = rows[2 * 3 + 2 + 1]          # bias 0.003, latitude 30, 6 h
    assert (row["imu1.gyro_bias_x_deg/h"], row["latitude_deg"], row["time_s"]) == ("0.003", "30", "21600")
    assert math.isclose(float(row["pos_E_m"]), d.y[1, 0], rel_tol=1e-8)
    assert math.isclose(float(row["pos_H_sigma_m"]), float(np.sqrt(d.y_var[1, 0] + d.y_var[1, 1])), rel_tol=1e-8)
    import xarray as xr
    with xr.open_dataset(nc) as ds:
        assert ds["pos_H_nmi"].shape == (2, 3, 2)
        assert ds["latitude"].attrs["units"] == "deg"
        assert math.isclose(float(ds["det"].sel(latitude=30.0).isel({"imu1.gyro_bias_x": 1, "time": 1,
                                                                        "output": 0})), d.y[1, 0], rel_tol=1e-12)
    assert png.stat().st_size > 1000


@pytest.mark.parametrize("setting, match", [
    ("imu1.gyro_wobble_x=1 deg/h", "--set imu1.gyro_wobble_x: unknown sweep key"),
    ("heading=10,20", "--set heading: expected an angle with its unit"),
    ("heading=10,20 m/s", "--set heading: expected an angle"),
    ("latitude=10:60:0 deg", "--set latitude: a range START:STOP:N needs a whole number N >= 1"),
    ("imu2.accel_vrw=-1 ug/sqrt(Hz)", "--set imu2.accel_vrw: a sigma, a noise density"),
    ("latitude", "--set: expected KEY=VALUES"),
    ("policy=paper,nonesuch", "--set policy: at policy = nonesuch: unknown fusion policy 'nonesuch'"),
    ("vertical.damping=0.5", "--set vertical.damping: the scenario 'paper-joint' does not use it"),
])
def test_cli_bad_input_exits_2_naming_the_option(capsys, setting, match):
    rc = main(["sweep", model("scenarios", "paper_joint.toml"), "--set", setting, "--times", "1h"])
    err = capsys.readouterr().err
    assert rc == 2 and match in err and err.count("\n") == 1 and "Traceback" not in err


def test_cli_compare_schemes_by_imus(tmp_path, capsys):
    path = tmp_path / "c.csv"
    rc = main(["compare", model("scenarios", "paper_6pos_imu1.toml"), "--scheme", model("schemes",
               "four_position.toml"), model("schemes", "joint_six_position.toml"),
               "--imu", model("imu", "paper_imu1.toml"), model("imu", "paper_imu1.toml") + "+"
               + model("imu", "paper_imu2.toml"), "--times", "6h", "--csv", str(path), "--quiet"])
    cap = capsys.readouterr()
    assert rc == 2 and "--imu" in cap.err and "2 IMU sets for the 1 IMU(s)" in cap.err   # four-position x two sets
    rc = main(["compare", model("scenarios", "paper_6pos_imu1.toml"), model("scenarios", "paper_joint.toml"),
               "--imu", model("imu", "paper_imu2.toml"), "--times", "6h", "--csv", str(path), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0 and "compare: 2 cases" in out
    rows = list(csv.DictReader(path.open()))
    assert [(r["scenario"], r["imu"]) for r in rows] == [("paper-6pos-imu1", "paper-4.1-imu2"),
                                                        ("paper-joint", "paper-4.1-imu2")]
    sc = load_scenario(model("scenarios", "paper_joint.toml"))
    imu2 = sc.imus[1]
    d = propagate_scenario(replace(sc, imus=(imu2, imu2)), times=(21600.0,), keep_covariance=False)
    assert math.isclose(float(rows[1]["pos_N_m"]), d.y[0, 1], rel_tol=1e-8)


def test_local_processes_give_the_numbers_of_this_process(joint, monkeypatch):
    lats = tuple(math.radians(v) for v in (20.0, 40.0, 50.0))
    ax = sw.Axis("latitude", lats, ("20", "40", "50"))
    serial = sw.sweep(joint, [ax], times=(3600.0, 7200.0), workers=1)
    monkeypatch.setattr(parallel, "choose_workers", lambda n, s, workers=None, **kw: 2)
    try:
        res = sw.sweep(joint, [ax], times=(3600.0, 7200.0), workers=2)
    finally:
        sw.shutdown_pool()
    assert res.meta["executed_on"] == "processes:2"
    assert np.allclose(res.det, serial.det, rtol=1e-12, atol=0) and np.allclose(res.var, serial.var, rtol=1e-12)


def test_dask_local_cluster_gives_the_local_numbers(joint):
    distributed = pytest.importorskip("distributed")
    lats = tuple(math.radians(v) for v in (15.0, 45.0))
    axes = [sw.Axis("latitude", lats, ("15", "45")), sw.Axis("imu1.accel_bias_x", (0.0, 2e-4), ("0", "2e-4"))]
    local = sw.sweep(joint, axes, times=(3600.0, 7200.0), workers=1)
    with distributed.LocalCluster(n_workers=1, processes=False, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        res = sw.sweep(joint, axes, times=(3600.0, 7200.0), scheduler=cluster)
    assert res.meta["executed_on"].startswith("dask:")
    assert np.allclose(res.det, local.det, rtol=1e-12, atol=0) and np.allclose(res.var, local.var, rtol=1e-12)


def _clean_env(**extra):
    env = {k: v for k, v in os.environ.items() if k not in parallel.BLAS_VARIABLES}
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    env.update(extra)
    return env


RUN_CLI = """
import json, runpy, sys
sys.argv = ["rinscov", "integrals", sys.argv[1]]
try:
    runpy.run_module("rinscov", run_name="__main__")
except SystemExit:
    pass
from rinscov.parallel import blas_threads
print(json.dumps(blas_threads()[1]), file=sys.stderr)
"""


@pytest.mark.parametrize("setting, expected", [({}, 1), ({"OPENBLAS_NUM_THREADS": "2"}, 2)])
def test_the_command_line_runs_blas_on_one_thread_unless_the_user_says(setting, expected):
    """``python -m rinscov``'s process: one thread per BLAS library (numpy's
    and scipy's, loaded after start-up too), or the user's number."""
    if expected > 1 and (os.cpu_count() or 1) < expected:
        pytest.skip("OpenBLAS caps its threads at the cores")
    p = subprocess.run([sys.executable, "-c", RUN_CLI, model("schemes", "six_position.toml")],
                       env=_clean_env(**setting), capture_output=True, text=True, timeout=120)
    threads = json.loads(p.stderr.strip().splitlines()[-1])
    assert threads and all(t == expected for t in threads), (threads, p.stderr)


RUN_POOL = """
import json, os
from rinscov import parallel
pool = parallel.ProcessPool()
out = []
parallel.run_local(parallel.blas_threads, list(range(6)), 2, lambda i, v: out.append(v), pool)
pool.shutdown()
print(json.dumps([t for pid, t in out if pid != os.getpid()]))
"""


def test_worker_processes_run_blas_on_one_thread():
    """Started by a program that set nothing (not the command line), the
    workers limit themselves."""
    if (os.cpu_count() or 1) < 2:
        pytest.skip("one core: BLAS runs one thread anyway")
    p = subprocess.run([sys.executable, "-c", RUN_POOL], env=_clean_env(), capture_output=True, text=True,
                       timeout=300)
    threads = json.loads(p.stdout.strip().splitlines()[-1])
    assert threads and all(t == [1] * len(t) and t for t in threads), (threads, p.stderr)


def _stderr_on_a_terminal(*args):
    """stderr of ``python -m rinscov ARGS`` on a pseudo-terminal."""
    import fcntl
    import struct
    import termios
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))     # tqdm needs columns
    proc = subprocess.Popen([sys.executable, "-m", "rinscov", *args], stdout=subprocess.PIPE, stderr=slave,
                            env=_clean_env(OPENBLAS_NUM_THREADS="1"))
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    proc.communicate(timeout=120)
    assert proc.returncode == 0
    return b"".join(chunks)


def test_progress_bar_only_on_a_terminal():
    args = ("sweep", model("scenarios", "paper_joint.toml"), "--set", "latitude=20:40:3 deg", "--times", "1h",
            "--workers", "1")
    assert b"sweep:" in _stderr_on_a_terminal(*args)
    assert b"sweep:" not in _stderr_on_a_terminal(*args, "--quiet")
    p = subprocess.run([sys.executable, "-m", "rinscov", *args], capture_output=True, env=_clean_env(), timeout=120)
    assert p.returncode == 0 and p.stderr == b"" and b"sweep of 3 points" in p.stdout
