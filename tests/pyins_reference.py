"""The truth simulator against an independently written strapdown: the same
corrupted IMU data navigated by ``pyins.strapdown.Integrator`` (the
``python-ins`` package, a test dependency).  Used by
tests/test_truth_crosscheck.py and scripts/bench_truth.py."""
from dataclasses import dataclass

import numpy as np

from rinscov.earth import radii
from rinscov.truth.imugen import sensor_data
from rinscov.truth.simulate import simulate


@dataclass(frozen=True)
class PyinsComparison:
    """Position errors (E, N, m) of rinscov and pyins on the same data."""
    time: np.ndarray
    rinscov: np.ndarray
    pyins: np.ndarray
    max_difference: float
    max_error: float
    relative: float


def compare_with_pyins(config):
    """Navigate the measured increments of a strapdown (``scheme=None``),
    static configuration with ``pyins.strapdown.Integrator`` and compare the
    position errors with :func:`simulate` at the output times.

    pyins works in NED with body axes forward-right-down and angles in
    degrees: the increments are mapped from rinscov's right-forward-up body
    axes, ``(x, y, z) -> (y, x, -z)``, and roll, pitch, heading carry over
    (same definitions).  Its altitude channel is held (``with_altitude=False``),
    as rinscov's ``fixed`` vertical channel.
    """
    import pandas as pd
    from pyins import strapdown
    if config.kind != "strapdown" or not config.motion.static or config.vertical != "fixed":
        raise ValueError("the pyins comparison needs a strapdown IMU, a static vehicle and the fixed "
                         "vertical channel")
    cfg = config.replace(noise=False)
    ours = simulate(cfg)
    d = sensor_data(cfg)
    fs = cfg.sample_rate
    n = cfg.n_samples
    perm = np.array([1, 0, 2])
    sgn = np.array([1.0, 1.0, -1.0])
    gyro = d["measured_dtheta"][:, perm] * sgn
    acc = d["measured_dv"][:, perm] * sgn
    gyro = np.vstack([gyro[:1], gyro])
    acc = np.vstack([acc[:1], acc])
    t = np.arange(n + 1) / fs
    imu = pd.DataFrame(np.hstack([gyro, acc]), index=pd.Index(t, name="time"),
                       columns=["gyro_x", "gyro_y", "gyro_z", "accel_x", "accel_y", "accel_z"])
    incs = strapdown.compute_increments_from_imu(imu, "increment")
    mo = cfg.motion
    pva = pd.Series({"lat": np.degrees(cfg.latitude), "lon": np.degrees(cfg.longitude), "alt": cfg.height,
                     "VN": 0.0, "VE": 0.0, "VD": 0.0, "roll": np.degrees(mo.roll),
                     "pitch": np.degrees(mo.pitch), "heading": np.degrees(mo.heading)})
    integ = strapdown.Integrator(pva, with_altitude=False)
    traj = integ.integrate(incs)
    idx = np.round(ours.time * fs).astype(int)
    lat = np.radians(traj["lat"].to_numpy()[idx])
    lon = np.radians(traj["lon"].to_numpy()[idx])
    RM, RN = radii(cfg.latitude, cfg.height)
    theirs = np.stack([(lon - cfg.longitude) * RN * np.cos(cfg.latitude), (lat - cfg.latitude) * RM], axis=1)
    mine = ours.position_error[:, :2]
    diff = float(np.max(np.abs(mine - theirs)))
    scale = float(np.max(np.abs(mine)))
    return PyinsComparison(ours.time, mine, theirs, diff, scale, diff / scale if scale > 0 else np.inf)
