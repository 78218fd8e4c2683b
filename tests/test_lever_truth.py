"""Lever arms in the nonlinear truth simulator: what the accelerometers and
the log sense at their own points, and what the navigator compensates."""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy import integrate, stats

from rinscov.earth import omega_en_n, omega_ie_n, radii
from rinscov.io.scenariofiles import load_scenario
from rinscov.scenario import LeverArms
from rinscov.simulation import config_from_scenario
from rinscov.timeline import Timeline
from rinscov.truth.config import Motion, TruthConfig, TruthConfigError
from rinscov.truth.imugen import sensor_data
from rinscov.truth.inject import draw_errors, draw_lever_offsets, draw_log
from rinscov.truth.montecarlo import run_one
from rinscov.truth.simulate import simulate

from conftest import model

RATE = 10.0
ARMS = (np.array([4.0, 25.0, -6.0]), np.array([-3.0, -12.0, 8.0]))   # m, b frame


def _ship():
    return load_scenario(model("scenarios", "ship_joint_em_log.toml"))


def _single_on_ship():
    """The six-position single scheme on the ship's oscillating motion."""
    sc = load_scenario(model("scenarios", "sailing_6pos_imu1.toml"))
    return replace(sc, vehicle=_ship().vehicle)


def _linear_accels(sc):
    """The scenario with accelerometers free of scale factor and
    misalignment errors (biases and gyro errors kept): those act on the sensed
    lever terms too, which the navigator's compensation does not undo."""
    z = np.zeros(3)
    imus = tuple(replace(i, accel=replace(i.accel, scale=z, asym=z, misalignment=np.zeros((3, 3))))
                 for i in sc.imus)
    return replace(sc, imus=imus)


def _states(cfg):
    return simulate(cfg).states


def _cfg(sc, hours=1.0):
    return config_from_scenario(sc, sample_rate=RATE, noise=False, duration=hours * 3600.0,
                                output_interval=60.0)


# ---------------------------------------------------------------- 1 exact compensation
@pytest.mark.parametrize("which", ["joint", "single", "static-joint", "static-single"])
def test_exact_compensation_cancels_the_sensed_lever_terms(which):
    """With the surveyed lever arms exact the navigator removes exactly what
    the accelerometers sensed (their scale factors and misalignments zero,
    see :func:`_linear_accels`): the navigation errors are those of the run
    without lever arms to round-off (measured after 1 h at 10 Hz, with sensed
    lever terms of up to ~0.3 m/s^2: joint 3e-11 m, 2e-14 m/s, 0 rad; single
    3.5e-9 m, 3.4e-12 m/s, 1.7e-15 rad; at rest, the closed-form path,
    joint 5e-14 m, 3e-17 m/s, single 2e-13 m, 2e-16 m/s).  Bounds: a rounding bias of 1e-16 g
    (1e-15 m/s^2) held for 3600 s gives 4e-12 m/s and ~1e-8 m."""
    sc = _linear_accels({"joint": _ship, "single": _single_on_ship,
                         "static-joint": lambda: load_scenario(model("scenarios", "paper_joint.toml")),
                         "static-single": lambda: load_scenario(model("scenarios", "paper_6pos_imu1.toml")),
                         }[which]())
    arms = ARMS if "joint" in which else ARMS[:1]
    base = _cfg(sc)
    with_arms = base.replace(lever_arms=LeverArms(imus=arms, compensated=True))
    y0, y1 = _states(base), _states(with_arms)
    # the sensed terms are large: without the compensation the run is far off
    y2 = _states(base.replace(lever_arms=LeverArms(imus=arms, compensated=False)))
    # at rest only omega x (omega x l) remains, |Omega|^2 |l| ~ 5.3e-9 x 26 m ~ 1.4e-7 m/s^2
    # (measured 7e-6 and 4e-5 m/s)
    assert np.max(np.abs(y2[:, 3:6] - y0[:, 3:6])) > (1e-3 if "static" not in which else 1e-6)
    d = np.abs(y1 - y0)
    assert np.max(d[:, 0:3]) < 3e-8          # m
    assert np.max(d[:, 3:6]) < 3e-11         # m/s
    assert np.max(d[:, 6:9]) < 1e-13         # rad


# ------------------------------------------------------------- 2 generated increments
def _lever_accel_b(mo, lat, h, v_n, t, arm):
    """alpha x l + omega x (omega x l) in b at times t (n, 3), from the
    scenario's vehicle motion (independent of the kernels)."""
    C_nb, w_nb = mo.attitude(t)
    w_in = omega_ie_n(lat) + omega_en_n(lat, v_n, h)
    w_in_b = np.einsum("nji,j->ni", C_nb, w_in)          # C_bn omega_in_n
    w = w_in_b + w_nb
    alpha = -np.cross(w_nb, w_in_b) + mo.angular_acceleration(t)
    return np.cross(alpha, arm) + np.cross(w, np.cross(w, arm))


def test_generated_increments_at_the_lever_arm_rotating_mount():
    """The ideal velocity increments with a lever arm minus those without,
    against the Gauss quadrature (scipy, 16 nodes on each part of a sample
    between the scheme's segment boundaries) of C_pb (alpha x l + omega x
    (omega x l)), C_pb from the scheme's Timeline, over the first 40 s of a
    rotating single scheme on the oscillating ship (turning at 3 deg/s for 30
    s, then still)."""
    sc = _single_on_ship()
    n = 400
    base = _cfg(sc)
    arm = np.array([6.0, -20.0, 3.0])
    cfg = base.replace(lever_arms=LeverArms(imus=(arm,)))
    dv = sensor_data(cfg, n_samples=n)["dv"] - sensor_data(base, n_samples=n)["dv"]
    mo, lat, h = cfg.motion, cfg.latitude, cfg.height
    v_n = np.asarray(mo.v_n)
    tl = Timeline(cfg.scheme, cfg.lag)
    RM, _ = radii(lat, h)

    def f(t):
        # latitude along the rhumb line (omega_in_n changes by ~1e-10 rad/s in 40 s)
        la = lat + v_n[1] / (RM + h) * float(np.mean(t))
        g = _lever_accel_b(mo, la, h, v_n, t, arm)
        return np.einsum("nji,nj->in", tl.C_bp(t), g)       # C_pb g, (3, n)

    edges = np.arange(n + 1) / RATE
    ref = np.zeros((n, 3))
    for i in range(n):
        cuts = np.unique(np.concatenate([[edges[i], edges[i + 1]], tl.boundaries(edges[i], edges[i + 1])]))
        for ta, tb in zip(cuts[:-1], cuts[1:], strict=True):
            ref[i] += integrate.fixed_quad(f, ta, tb, n=16)[0]
    assert np.max(np.abs(ref)) > 1e-2             # m/s per sample: the term is large
    # both leave out C_bn d omega_in_n / dt (~6e-11 rad/s^2); what is left is the
    # rounding of the ~1 m/s increments whose difference dv is (measured 4e-15 m/s)
    np.testing.assert_allclose(dv, ref, rtol=0, atol=2e-14)


def test_generated_increments_static_vehicle_still_mount():
    """At rest with a still (strapdown) mount the lever term is the constant
    omega x (omega x l) dt, omega = C_bn omega_ie_n (closed-form path)."""
    lat = math.radians(40.0)
    mo = Motion.rest(heading=0.3, pitch=0.02, roll=-0.05)
    base = TruthConfig(imus=_ship().imus[:1], latitude=lat, duration=10.0, sample_rate=RATE, motion=mo,
                       noise=False)
    arm = np.array([10.0, -30.0, 5.0])
    cfg = base.replace(lever_arms=LeverArms(imus=(arm,)))
    dv = sensor_data(cfg)["dv"] - sensor_data(base)["dv"]
    C_nb, _ = mo.attitude(np.array([0.0]))
    w = C_nb[0].T @ omega_ie_n(lat)
    ref = np.cross(w, np.cross(w, arm)) / RATE
    assert np.linalg.norm(ref) > 1e-9            # |omega|^2 |l| dt ~ 1.7e-8 m/s
    # the difference of two ~1 m/s increments: a few ulp of 1 m/s
    np.testing.assert_allclose(dv, np.broadcast_to(ref, dv.shape), rtol=0, atol=1e-15)


# ----------------------------------------------------------------------- 3 the log
def test_log_lever_arm():
    """Only a log lever arm on the externally damped ship: uncompensated it
    changes the navigation (the log reads omega_eb_b x l, ~0.05 rad/s x 22 m
    ~ 1 m/s at the wave periods, which the damping loop passes attenuated by
    ~k1 / w ~ 2e-3: ~1e-3 m/s expected); compensated it does not (with the
    log's scale and misalignment zero: they would act on omega_eb_b x l as
    well, and the surveyed value is subtracted after them)."""
    sc = _ship()
    log = replace(sc.log, scale=0.0, misalignment=np.zeros(3))
    base = _cfg(replace(sc, log=log))
    arm = np.array([2.0, 20.0, -8.0])
    y0 = _states(base)
    y_off = _states(base.replace(lever_arms=LeverArms(log=arm, compensated=False)))
    y_on = _states(base.replace(lever_arms=LeverArms(log=arm, compensated=True)))
    assert np.max(np.abs(y_off[:, 3:5] - y0[:, 3:5])) > 2e-4
    d = np.abs(y_on - y0)
    assert np.max(d[:, 0:3]) < 1e-9 and np.max(d[:, 3:6]) < 1e-12 and np.max(d[:, 6:9]) < 1e-14


def test_log_lever_arm_changes_nothing_without_external_damping():
    sc = load_scenario(model("scenarios", "ship_joint_undamped.toml"))
    base = _cfg(sc, hours=0.25)
    y = _states(base.replace(lever_arms=LeverArms(log=np.array([3.0, 10.0, -2.0]), compensated=False)))
    np.testing.assert_array_equal(y, _states(base))


# -------------------------------------------------------------- 4 Monte Carlo draws
def test_offsets_come_after_the_log_constants():
    """The offsets are the normals that follow the IMU and log draws of the
    run's parameter stream, times sigma; the draws before them are those of
    a run without a survey sigma."""
    sc = _ship()
    la = LeverArms(imus=ARMS, sigma=0.2)
    n = len(sc.imus)
    g1, g2 = (np.random.Generator(np.random.PCG64(np.random.SeedSequence(5))) for _ in range(2))
    imus1 = [draw_errors(i, g1) for i in sc.imus]
    log1 = draw_log(sc.log, g1)
    off = np.array(draw_lever_offsets(la, n, g1))
    imus2 = [draw_errors(i, g2) for i in sc.imus]
    log2 = draw_log(sc.log, g2)
    z = g2.standard_normal((n + 1, 3))
    assert off.shape == (n + 1, 3)
    np.testing.assert_array_equal(off, 0.2 * z)
    for a, b in zip(imus1, imus2, strict=True):
        np.testing.assert_array_equal(a.accel.bias, b.accel.bias)
    np.testing.assert_array_equal(log1.bias, log2.bias)


def test_offsets_sigma(rng):
    """Sample variance of 3000 x 3 offsets of 3 sensors against sigma^2
    (chi-square, two-sided, alpha = 1e-3 per sensor axis), mean against 0
    (alpha = 1e-3)."""
    sigma = 0.35
    la = LeverArms(sigma=sigma)
    off = np.array([draw_lever_offsets(la, 2, rng) for _ in range(3000)])    # (3000, 3, 3)
    x = off.reshape(3000, 9)
    n = x.shape[0]
    q = n * np.mean(x * x, axis=0) / sigma**2          # known mean 0: chi2 with n dof
    lo, hi = stats.chi2.ppf([0.0005, 0.9995], n)
    assert np.all((q > lo) & (q < hi)), q / n
    zc = stats.norm.ppf(1 - 0.0005)
    assert np.all(np.abs(np.mean(x, axis=0)) < zc * sigma / math.sqrt(n))
    # independent axes and sensors: correlations within the 1e-3 band
    c = np.corrcoef(x.T)[np.triu_indices(9, 1)]
    assert np.all(np.abs(c) < zc / math.sqrt(n))


def test_offsets_zero_without_sigma(rng):
    state = rng.bit_generator.state
    off = draw_lever_offsets(LeverArms(imus=ARMS), 2, rng)
    assert off == ((0.0, 0.0, 0.0),) * 3
    assert rng.bit_generator.state == state          # nothing drawn: existing runs keep their numbers


def test_monte_carlo_run_uses_the_offsets():
    """A Monte Carlo run with a survey sigma is the truth run of its drawn
    IMU and log constants with the offsets that follow them; without a sigma
    the offsets are zero."""
    sc = _ship()
    cfg0 = config_from_scenario(sc, sample_rate=RATE, noise=True, duration=600.0, output_interval=60.0)
    def seed():
        return np.random.SeedSequence(17)      # fresh: spawning advances a SeedSequence
    e0, p0, _, _ = run_one(cfg0, seed())
    cfg = cfg0.replace(lever_arms=LeverArms(imus=ARMS, sigma=0.5))
    e1, p1, _, _ = run_one(cfg, seed())
    np.testing.assert_array_equal(p1, p0)                # IMU draws unchanged
    param_ss, noise_ss = seed().spawn(2)
    g = np.random.Generator(np.random.PCG64(param_ss))
    imus = tuple(draw_errors(i, g) for i in cfg.imus)
    log = draw_log(cfg.log, g)
    off = draw_lever_offsets(cfg.lever_arms, len(imus), g)
    ref = simulate(cfg.replace(imus=imus, log=log, lever_offsets=off), _seed_sequence=noise_ss).states
    np.testing.assert_array_equal(e1, ref)
    assert np.max(np.abs(e1 - e0)) > 0                    # 0.5 m survey errors act
    # no survey sigma: the run keeps zero offsets (the true arms are the surveyed ones)
    cfg2 = cfg0.replace(lever_arms=LeverArms(imus=ARMS))
    e2, _, _, _ = run_one(cfg2, seed())
    ref2 = simulate(cfg2.replace(imus=imus, log=log), _seed_sequence=seed().spawn(2)[1]).states
    np.testing.assert_array_equal(e2, ref2)


# ------------------------------------------------------------------ configuration
def test_config_lever_fields():
    sc = replace(_ship(), lever_arms=LeverArms(imus=ARMS[:1], log=np.array([1.0, 2.0, 3.0]), sigma=0.1))
    cfg = _cfg(sc, hours=0.1)
    assert cfg.lever_arms is sc.lever_arms
    assert cfg.lever_offsets == ((0.0, 0.0, 0.0),) * 3
    np.testing.assert_array_equal(cfg.lever_arm(0), ARMS[0])
    np.testing.assert_array_equal(cfg.lever_arm(1), np.zeros(3))
    c2 = cfg.replace(lever_offsets=((0.1, 0.0, 0.0), (0.0, 0.2, 0.0), (0.0, 0.0, 0.3)))
    np.testing.assert_array_equal(c2.lever_arm(None), [1.0, 2.0, 3.3])
    np.testing.assert_array_equal(c2.lever_compensation(None), [1.0, 2.0, 3.0])
    with pytest.raises(TruthConfigError):
        cfg.replace(lever_offsets=((0.0, 0.0, 0.0),))
    assert not _cfg(_ship(), hours=0.1).has_lever_arms and cfg.has_lever_arms
