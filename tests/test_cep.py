"""CEP and 2DRMS of an elliptical Gaussian: closed form of the circle,
the angle-first integral (rinscov/cep.py docstring), a line, Monte Carlo."""
import math

import numpy as np
import pytest

from rinscov.cep import CepError, cep, drms2, probability_within, radius_of_probability


def _rot(P, angle):
    c, s = math.cos(angle), math.sin(angle)
    R = np.array([[c, -s], [s, c]])
    return R @ P @ R.T


def _angle_form(P, radius, n=4096):
    """F(R) = 1/(2 pi s1 s2) int (1 - exp(-R^2 q / 2)) / q dtheta, by the
    trapezoid rule (periodic and smooth: exponentially convergent)."""
    lam = np.linalg.eigvalsh(P)
    s1, s2 = math.sqrt(lam[1]), math.sqrt(lam[0])
    th = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
    q = np.cos(th) ** 2 / s1 ** 2 + np.sin(th) ** 2 / s2 ** 2
    return float(np.mean((1 - np.exp(-radius ** 2 * q / 2)) / q) / (s1 * s2))


@pytest.mark.parametrize("p", [0.5, 0.95, 0.99])
def test_circle_closed_form(p):
    for sigma in (1.0, 37.5, 4000.0):
        P = np.eye(2) * sigma ** 2
        assert cep(P, p) == pytest.approx(sigma * math.sqrt(-2 * math.log(1 - p)), rel=1e-10)
    # 2DRMS of a circle holds 1 - exp(-4) of the errors
    assert probability_within(np.eye(2) * 9.0, drms2(np.eye(2) * 9.0)) == pytest.approx(1 - math.exp(-4), rel=1e-10)


@pytest.mark.parametrize("ratio", [0.9, 0.5, 0.1, 0.01])
def test_ellipse_equals_the_angle_first_integral(ratio):
    P = _rot(np.diag([100.0 ** 2, (100.0 * ratio) ** 2]), 0.7)
    for R in (5.0, 30.0, 80.0, 150.0, 300.0):
        assert probability_within(P, R) == pytest.approx(_angle_form(P, R), abs=1e-9)
    # and the radius inverts it
    for p in (0.5, 0.95):
        assert probability_within(P, radius_of_probability(P, p)) == pytest.approx(p, abs=1e-10)


def test_rotation_and_line():
    P = np.array([[40.0, 12.0], [12.0, 9.0]])
    assert cep(_rot(P, 1.1)) == pytest.approx(cep(P), rel=1e-10)
    # a line: R = s Phi^-1((1 + p) / 2); CEP50 = 0.67449 s
    line = np.diag([25.0, 0.0])
    assert cep(line) == pytest.approx(5.0 * 0.6744897501960817, rel=1e-10)
    assert cep(line, 0.95) == pytest.approx(5.0 * 1.959963984540054, rel=1e-10)
    assert cep(np.zeros((2, 2))) == 0.0


@pytest.mark.parametrize("ratio", [1.0, 0.4, 0.05])
def test_against_monte_carlo(ratio, rng):
    """1e5 seeded draws: the empirical radii within 1 % (the quantiles'
    sampling error is about 0.3 %)."""
    P = _rot(np.diag([1.0, ratio ** 2]) * 50.0 ** 2, 0.3)
    x = rng.multivariate_normal(np.zeros(2), P, size=100_000)
    r = np.hypot(x[:, 0], x[:, 1])
    for p in (0.5, 0.95):
        assert cep(P, p) == pytest.approx(np.quantile(r, p), rel=0.01)
    assert np.mean(r <= drms2(P)) == pytest.approx(probability_within(P, drms2(P)), abs=0.003)


def test_refuses_what_is_not_a_covariance():
    with pytest.raises(CepError, match="symmetric"):
        cep([[1.0, 0.5], [0.0, 1.0]])
    with pytest.raises(CepError, match="positive semi-definite"):
        cep([[1.0, 2.0], [2.0, 1.0]])
    with pytest.raises(CepError, match="2 x 2"):
        cep(np.eye(3))
    with pytest.raises(CepError, match=r"\(0, 1\)"):
        cep(np.eye(2), 1.0)


def test_a_propagation_quotes_the_cep_of_its_full_covariance(capsys):
    """PropagationResult.cep from its kept east-north covariance equals the
    CEP of the full covariance projected on the outputs; propagate prints it."""
    from dataclasses import replace

    from rinscov.cli.main import main
    from rinscov.io import load
    from rinscov.linear.errormodel import ErrorModel
    from rinscov.linear.propagate import propagate_scenario

    from conftest import model
    sc = replace(load(model("scenarios", "paper_joint.toml")), duration=6 * 3600.0)
    r = propagate_scenario(sc, times=[0.0, 3 * 3600.0, 6 * 3600.0], covariance=True)
    H = ErrorModel(sc).output_map(0.0)
    for i in (1, 2):
        Pen = (H @ r.P[i] @ H.T)[:2, :2]
        for p in (0.5, 0.95):
            assert r.cep(p, [i])[0] == pytest.approx(cep(Pen, p), rel=1e-9)
    assert main(["propagate", model("scenarios", "paper_joint.toml"), "--times", "24h", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "CEP50" in out and "CEP95" in out
    full = propagate_scenario(load(model("scenarios", "paper_joint.toml")), times=[0.0, 86400.0], covariance=True)
    assert f"{full.cep(0.5, [1])[0] / 1852.0:.3f}" in out.splitlines()[-3]
