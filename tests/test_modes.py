"""Static error modes: eigenvalues of the shared error model against closed
forms (Titterton & Weston 2004, sec. 12.3; Savage 2000), the frequency
response against the single-channel Schuler loop, Fourier coefficients of
modulated biases against the paper's integrals."""
import math

import numpy as np
import pytest

from rinscov import earth
from rinscov.cli.modes import modes_report
from rinscov.frames import skew
from rinscov.fusion import Selector
from rinscov.io import load
from rinscov.linear import modes
from rinscov.timeline import Timeline

from conftest import model

LATS = [math.radians(x) for x in (45.0, 30.0, -20.0, 62.5)]


def textbook_psi_F(lat):
    """Psi-angle error model at rest, ENU, vertical fixed, written out here
    from the textbook equations (T&W eqs. 12.x, Benson 1975):
    psi' = -w_ie x psi, dv' = f x psi - 2 w_ie x dv - (g/R) dr (horizontal),
    dr' = dv; dv_U and dr_U held at zero."""
    R_M, R_N = earth.radii(lat)
    g = float(earth.gravity(lat))
    w = earth.OMEGA_IE * np.array([0.0, math.cos(lat), math.sin(lat)])
    F = np.zeros((9, 9))
    F[0:3, 0:3] = -skew(w)
    F[3:6, 0:3] = skew([0.0, 0.0, g])
    F[3:6, 3:6] = -skew(2 * w)
    F[3, 6] = -g / R_N
    F[4, 7] = -g / R_M
    F[6:9, 3:6] = np.eye(3)
    for i in modes.VERTICAL:
        F[i, :] = 0.0
        F[:, i] = 0.0
    return F


@pytest.mark.parametrize("lat", LATS)
def test_shared_static_model_is_the_textbook_psi_model(lat):
    F = modes.static_F(lat)
    Ft = textbook_psi_F(lat)
    np.testing.assert_allclose(F[:, [0, 1, 2, 3, 4, 6, 7]][[0, 1, 2, 3, 4, 6, 7]],
                               Ft[:, [0, 1, 2, 3, 4, 6, 7]][[0, 1, 2, 3, 4, 6, 7]],
                               rtol=1e-12, atol=1e-18)


@pytest.mark.parametrize("lat", LATS)
def test_modes_against_closed_forms(lat):
    ms = {m.name: m for m in modes.modes(lat)}
    # exact: roots of w^4 - (a + b + c^2) w^2 + a b = 0 (module docstring)
    for m in ms.values():
        assert m.rel_error < 1e-9, m
    # the Earth-rate mode is the sidereal day, 86164.1 s
    assert ms["Earth rate"].period == pytest.approx(2 * math.pi / earth.OMEGA_IE, rel=1e-12)
    assert ms["Earth rate"].period == pytest.approx(86164.1, abs=0.1)
    # Schuler 2 pi sqrt(R/g) = 84.4 min; the Coriolis split and R_M != R_N move it by < 0.2 %
    assert ms["Schuler"].period / 60 == pytest.approx(84.4, rel=2e-3)
    assert ms["Schuler"].period == pytest.approx(ms["Schuler"].textbook_period, rel=2e-3)
    # Foucault 2 pi / (Omega |sin L|): the beat of the two Schuler frequencies
    assert ms["Foucault"].period == pytest.approx(2 * math.pi / (earth.OMEGA_IE * abs(math.sin(lat))),
                                                  rel=5e-3)


def test_phi_and_psi_forms_share_their_modes():
    """At rest the two formulations differ by a constant change of state
    variables (phi = psi + dtheta(dr)): same eigenvalues."""
    lat = math.radians(40.0)
    ev_psi = np.linalg.eigvals(modes.static_F(lat, formulation="psi"))
    ev_phi = np.linalg.eigvals(modes.static_F(lat, formulation="phi"))
    np.testing.assert_allclose(np.sort(ev_phi.imag), np.sort(ev_psi.imag), rtol=1e-9, atol=1e-15)
    assert np.max(np.abs(ev_phi.real)) < 1e-15 and np.max(np.abs(ev_psi.real)) < 1e-15


def test_frequency_response_against_the_schuler_loop():
    """Far above the Schuler frequency and ignoring the Earth-rate couplings
    (relative size 2 Omega / w < 2e-2 here), the north channel is
    dr_N'' + (g/R_M) dr_N = G_N + g psi_E with psi_E' = -E_E:
    |dr_N / G_N| = 1 / (w^2 - g/R_M), |dr_N / E_E| = g / (w (w^2 - g/R_M))."""
    lat = math.radians(45.0)
    sys = modes.static_system(lat)
    R_M, _ = earth.radii(lat)
    b = float(earth.gravity(lat)) / R_M
    for T in (600.0, 300.0, 120.0):
        w = 2 * math.pi / T
        G = np.asarray(sys(1j * w))
        assert abs(G[7, 4]) == pytest.approx(1 / (w * w - b), rel=1e-3)
        assert abs(G[7, 0]) == pytest.approx(float(earth.gravity(lat)) / (w * (w * w - b)), rel=2e-2)


def test_fourier_coefficients_closed_forms():
    """Continuous rotation at 6 deg/s: C_bp e_x = (cos wt, sin wt, 0), so
    c_1 = (1/2, -i/2, 0), c_0 = 0; the six-position scheme cancels the
    horizontal bias (paper eqs. 16-17) and keeps z (c_0 = 1)."""
    tl = Timeline(load(model("schemes", "continuous.toml")))
    c = modes.fourier_coefficients((tl,), [0, 1, 2])
    np.testing.assert_allclose(c[1, 0][:, 0], [0.5, -0.5j, 0.0], atol=1e-13)
    np.testing.assert_allclose(c[0, 0][:2, :2], 0.0, atol=1e-14)
    np.testing.assert_allclose(c[2, 0][:2, :2], 0.0, atol=1e-14)
    six = Timeline(load(model("schemes", "six_position.toml")))
    c = modes.fourier_coefficients((six,), [0])
    np.testing.assert_allclose(c[0, 0][:2, :2], 0.0, atol=1e-14)
    assert c[0, 0][2, 2].real == pytest.approx(1.0, abs=1e-14)


def test_joint_schedule_vertical_fraction_is_eq_21():
    """Paper eqs. 21-22: under the paper's split each IMU accumulates 5 Ts of
    z bias per 10 Ts cycle, so the cycle mean of w C_bp e_z is 1/2, and the
    horizontal means vanish."""
    sched = load(model("schemes", "joint_six_position.toml"))
    sel = Selector(sched, "paper")
    c = modes.fourier_coefficients(sel.timelines, [0], sel.weights, sel.period,
                                   sel.boundaries(0.0, sel.period))
    for k in range(2):
        assert c[0, k][2, 2].real == pytest.approx(0.5, abs=1e-14)
        np.testing.assert_allclose(c[0, k][:2, :2], 0.0, atol=1e-14)


def test_modes_report_text():
    txt = modes_report(model("schemes", "joint_six_position.toml"), lat_deg=45.0)
    for word in ("Schuler", "Foucault", "Earth rate", "84.38", "23.934", "IMU2 position", "[m per deg/h]"):
        assert word in txt
    with pytest.raises(ValueError, match="latitude"):
        modes_report(None, lat_deg=90.0)
