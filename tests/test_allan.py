"""IMU noise terms from Allan deviation (rinscov.allan, rinscov imu from-allan).

The model's terms against their closed forms (IEEE Std 952-1997, annex C):
white noise N^2 / tau; a Gauss-Markov bias of sigma s and correlation time
T, q^2 tau / 3 for tau << T (q^2 = 2 s^2 / T) and 2 s^2 T / tau for tau >>
T; a random walk K^2 tau / 3.  The fit recovers, within 5 %, the
parameters of seeded synthetic data of the three processes, simulated
exactly (Gauss-Markov by its exact discretisation), through allantools'
overlapping Allan deviation.
"""
import tomllib

import numpy as np
import pytest
from scipy.signal import lfilter

from rinscov.allan import AllanError, allan_deviation, avar_model, fit
from rinscov.cli.main import main
from rinscov.earth import DEG, DEG_PER_H, G0
from rinscov.io.modelfiles import load_imu

from conftest import model

FS = 10.0
PARAMS = [(0.01, 0.002, 5e-5), (0.012, 0.0025, 6e-5), (0.008, 0.0015, 4e-5)]    # N, s, K per axis
T_GM = 10.0


def synth(rng, n, N, s, T, K, fs=FS):
    """White noise of density N, Gauss-Markov (s, T) and a random walk of density K, n samples."""
    dt = 1.0 / fs
    phi = np.exp(-dt / T)
    gm = lfilter([1.0], [1.0, -phi], s * np.sqrt(1 - phi ** 2) * rng.standard_normal(n),
                 zi=[phi * s * rng.standard_normal()])[0]
    return N / np.sqrt(dt) * rng.standard_normal(n) + gm + np.cumsum(K * np.sqrt(dt) * rng.standard_normal(n))


def test_model_terms_against_their_closed_forms():
    tau = np.geomspace(1e-3, 1e5, 50)
    assert avar_model(tau, 0.3, 0.0, 1.0, 0.0) == pytest.approx(0.09 / tau, rel=1e-14)
    assert avar_model(tau, 0.0, 0.0, 1.0, 0.2) == pytest.approx(0.04 * tau / 3, rel=1e-14)
    s, T = 0.5, 100.0
    short, long_ = tau[tau < 1e-3 * T], tau[tau > 1e4 * T / 10]
    assert avar_model(short, 0, s, T, 0) == pytest.approx(2 * s * s / T * short / 3, rel=1e-3)
    assert avar_model(long_, 0, s, T, 0) == pytest.approx(2 * s * s * T / long_, rel=2e-3)
    # the Gauss-Markov deviation peaks near tau = 1.89 T at 0.437 q sqrt(T) = 0.618 s (IEEE 952, annex C)
    fine = np.geomspace(0.1 * T, 10 * T, 20001)
    g = np.sqrt(avar_model(fine, 0, s, T, 0))
    q = np.sqrt(2 * s * s / T)
    assert fine[np.argmax(g)] / T == pytest.approx(1.89, abs=0.01)
    assert g.max() == pytest.approx(0.437 * q * np.sqrt(T), rel=2e-3)


def test_white_noise_deviation_is_its_closed_form(rng):
    x = 0.02 * np.sqrt(FS) * rng.standard_normal(400_000)      # density 0.02 units sqrt(s)
    tau, adev, nc = allan_deviation(x, FS)
    ok = nc > 100
    assert np.all(np.abs(adev[ok] / (0.02 / np.sqrt(tau[ok])) - 1) < 4.0 / np.sqrt(nc[ok]))


@pytest.fixture(scope="module")
def triad():
    rng = np.random.default_rng(0)
    cols = []
    for N, s, K in PARAMS:
        tau, adev, nc = allan_deviation(synth(rng, 4_000_000, N, s, T_GM, K), FS)
        cols.append(adev)
    return tau, np.stack(cols, axis=1), nc


def test_fit_recovers_synthetic_parameters_within_5_percent(triad):
    tau, adev, nc = triad
    f = fit(tau, adev, nc)
    assert f.gm_time == pytest.approx(T_GM, rel=0.05)
    for i, (N, s, K) in enumerate(PARAMS):
        assert f.white[i] == pytest.approx(N, rel=0.05)
        assert f.gm_sigma[i] == pytest.approx(s, rel=0.05)
        assert f.random_walk[i] == pytest.approx(K, rel=0.05)


def test_from_allan_table_writes_a_model_file_and_a_figure(triad, tmp_path, capsys):
    """The table (deviation in deg/h, as a data sheet gives it) through the
    command: the written IMU file reads back, its noise terms those of the
    synthetic data within 5 % (the table's weights ~ 1 / tau)."""
    tau, adev, _ = triad
    k = 1.0 / DEG_PER_H                     # the synthetic data are in rad/s
    p = tmp_path / "gyro.csv"
    with open(p, "w") as f:
        f.write("# a gyro triad's Allan deviation\ntau [s], gyro_x [deg/h], gyro_y [deg/h], gyro_z [deg/h]\n")
        for t, d in zip(tau, adev):
            f.write(f"{t:.6g}, " + ", ".join(f"{v * k:.6g}" for v in d) + "\n")
    out, png = tmp_path / "m.toml", tmp_path / "m.png"
    assert main(["imu", "from-allan", str(p), "--out", str(out), "--plot", str(png)]) == 0
    assert png.read_bytes()[:4] == b"\x89PNG"
    imu = load_imu(str(out), tomllib.loads(out.read_text()))
    g = imu.gyro
    assert g.correlation_time == pytest.approx(T_GM, rel=0.05)
    for i, (N, s, K) in enumerate(PARAMS):
        assert g.white[i] == pytest.approx(N, rel=0.05)
        assert g.bias_instability[i] == pytest.approx(s, rel=0.05)
        assert g.random_walk[i] == pytest.approx(K, rel=0.05)
    assert "data sheet bias instability" in capsys.readouterr().out


def test_from_allan_raw_samples(tmp_path, rng):
    """Raw accelerometer samples in ug at 10 Hz (white noise 30 ug/sqrt(Hz)): the VRW comes back within 3 %."""
    n = 60_000
    vrw = 30.0                                   # ug sqrt(s)
    x = vrw * np.sqrt(FS) * rng.standard_normal((n, 3))
    p = tmp_path / "acc.csv"
    np.savetxt(p, x, delimiter=",", header="accel_x [ug], accel_y [ug], accel_z [ug]", comments="")
    out = tmp_path / "a.toml"
    argv = ["imu", "from-allan", str(p), "--rate", "10", "--out", str(out), "--plot", str(tmp_path / "a.png")]
    assert main(argv) == 0
    a = load_imu(str(out), tomllib.loads(out.read_text())).accel
    assert a.white == pytest.approx(np.full(3, vrw * 1e-6 * G0), rel=0.03)


@pytest.mark.parametrize("text, rate, want", [
    ("tau [s], gyro_x [deg/h], gyro_y [deg/h], gyro_z [deg/h]\n1, 1, 1, 1\n2, 1, 1, 1\n", None, "too few"),
    ("tau [s], gyro_x [deg/h], gyro_y [deg/h], gyro_z [deg/h]\n" + "".join(
        f"{t}, 1, nan, 1\n" for t in (1, 2, 4, 8, 16)), None, "row 2, column 'gyro_y': NaN"),
    ("tau [s], gyro_x [deg/h], gyro_y [deg/h], gyro_z [deg/h]\n" + "".join(
        f"{t}, 1, 1, 1\n" for t in (1, 2, 8, 4, 16)), None, "increase strictly; it does not at row 4"),
    ("tau [s], gyro_x [deg/sqrt(h)], gyro_y [deg/h], gyro_z [deg/h]\n1, 1, 1, 1\n", None, "column gyro_x"),
    ("tau [s], gyro_x [deg/h], gyro_y [deg/h]\n1, 1, 1\n", None, "needs its three axes"),
    ("gyro_x [deg/h], gyro_y [deg/h], gyro_z [deg/h]\n1, 1, 1\n", None, "need their sample rate"),
    ("tau [s], gyro_x [deg/h], gyro_y [deg/h], gyro_z [deg/h]\n1, 1, 1, 1\n", 10.0, "takes no --rate"),
    ("gyro_x [deg/h], gyro_y [deg/h], gyro_z [deg/h]\n" + "1, 1, 1\n" * 20, 10.0, "too few"),
    ("speed [m/s]\n1\n", None, "expected tau, gyro_x/y/z or accel_x/y/z"),
], ids=["short", "nan", "tau-order", "arw-unit-for-rate", "two-axes", "raw-no-rate", "table-rate", "raw-short",
        "unknown-column"])
def test_bad_allan_data_exit_2_naming_file_and_column(text, rate, want, tmp_path, capsys):
    p = tmp_path / "bad.csv"
    p.write_text(text)
    argv = ["imu", "from-allan", str(p), "--out", str(tmp_path / "x.toml"), "--plot", str(tmp_path / "x.png")]
    assert main(argv + (["--rate", str(rate)] if rate else [])) == 2
    err = capsys.readouterr().err
    assert err.startswith("rinscov: error: ") and str(p) in err and want in err, err
    assert not (tmp_path / "x.toml").exists() and not (tmp_path / "x.png").exists()


def test_fit_refuses_what_it_cannot_fit():
    with pytest.raises(AllanError, match="positive"):
        fit([1, 2, 4, 8], [1, 1, 0, 1])


def test_the_built_in_example_curve_gives_back_its_parameters(tmp_path, capsys):
    """models/allan/nav_grade_example.csv is the model's exact curve of the
    parameters its header states: the fit returns them (to 1e-3)."""
    out = tmp_path / "nav.toml"
    argv = ["imu", "from-allan", model("allan", "nav_grade_example.csv"), "--out", str(out),
            "--plot", str(tmp_path / "nav.png")]
    assert main(argv) == 0
    imu = load_imu(str(out), tomllib.loads(out.read_text()))
    g, a = imu.gyro, imu.accel
    assert g.white == pytest.approx(np.array([0.0005, 0.0006, 0.0004]) * DEG / 60.0, rel=1e-3)
    assert g.bias_instability == pytest.approx(np.array([0.003, 0.0035, 0.0025]) * DEG_PER_H, rel=1e-3)
    assert g.correlation_time == pytest.approx(300.0, rel=1e-3)
    assert g.random_walk == pytest.approx(np.array([3e-4, 3.5e-4, 2.5e-4]) * DEG_PER_H / 60.0, rel=1e-3)
    assert a.white == pytest.approx(np.array([3.0, 3.5, 2.5]) * 1e-6 * G0, rel=1e-3)
    assert a.correlation_time == pytest.approx(600.0, rel=1e-3)
