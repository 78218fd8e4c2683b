"""The damped horizontal loop of one channel (rinscov.linear.loops) against
closed forms.  Every expected value cites its derivation: the module
docstring of rinscov/linear/loops.py ("loops") or of rinscov/damping.py
("damping").

Tolerances: the hand transfer functions and the block interconnection are
two double-precision evaluations of the same rational function, so they
agree to rounding (1e-10 relative leaves 1e5 ulp); eigenvalues of the
2 x 2 / 3 x 3 loop and roots of its polynomial are simple and well
conditioned (1e-9 relative); the step response of a linear system to a step
input is exact under the zero-order hold that control.step_response uses,
up to the matrix exponential's rounding (1e-9 of the peak).
"""
import math

import numpy as np
import pytest

from rinscov import earth
from rinscov.damping import ExternalDamping, InternalNetwork, Navigation, schuler_frequency
from rinscov.linear import loops
from rinscov.linear.loops import INPUTS, OUTPUTS

LAT = math.radians(30.5)
WS = schuler_frequency(LAT)
G = float(earth.gravity(LAT, 0.0))
R = G / WS**2

NAVS = {
    "default": Navigation(),
    "z0.3-lag50-60min": Navigation(internal=InternalNetwork(0.3, 50.0), external=ExternalDamping(0.3, 3600.0)),
    "z0.9-lag120-120min": Navigation(internal=InternalNetwork(0.9, 120.0), external=ExternalDamping(0.9, 7200.0)),
    "z0.7071-lag10-100min": Navigation(internal=InternalNetwork(0.7071, 10.0),
                                       external=ExternalDamping(0.7071, 6000.0)),
}
MODES = ("undamped", "internal", "external")
CASES = [(m, n) for m in MODES for n in NAVS]


def _ids(cases):
    return [f"{m}-{n}" for m, n in cases]


def _rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


# ------------------------------------------------------------ poles
@pytest.mark.parametrize("name", NAVS)
def test_internal_poles_are_the_roots_of_the_damping_polynomial(name):
    """damping: tau2 s^3 + s^2 + w_s^2 tau1 s + w_s^2 (InternalNetwork.polynomial)."""
    nav = NAVS[name]
    roots = np.sort_complex(np.roots(nav.internal.polynomial(WS)))
    got = np.sort_complex(np.array([p.value for p in loops.poles("internal", nav, WS, G)]))
    assert len(got) == 3
    assert np.max(np.abs(got - roots) / np.abs(roots)) < 1e-9


@pytest.mark.parametrize("name", NAVS)
def test_external_poles_are_the_roots_of_the_damping_polynomial(name):
    """damping: s^2 + k1 s + (1 - k2) w_s^2 (ExternalDamping.polynomial)."""
    nav = NAVS[name]
    roots = np.sort_complex(np.roots(nav.external.polynomial(WS)))
    got = np.sort_complex(np.array([p.value for p in loops.poles("external", nav, WS, G)]))
    assert len(got) == 2
    assert np.max(np.abs(got - roots) / np.abs(roots)) < 1e-9


@pytest.mark.parametrize("name", NAVS)
def test_internal_complex_pair_has_the_designed_damping_and_frequency(name):
    """damping: the roots are (s + p)(s^2 + 2 zeta w_n s + w_n^2) with the
    zeta, w_n and p of InternalNetwork.design."""
    nav = NAVS[name]
    d = nav.internal.design(WS)
    ps = loops.poles("internal", nav, WS, G)
    pair = [p for p in ps if not p.real]
    real = [p for p in ps if p.real]
    assert len(pair) == 2 and len(real) == 1
    for p in pair:
        assert _rel(p.damping, d["damping"]) < 1e-9
        assert _rel(p.natural_frequency, d["natural_frequency"]) < 1e-9
        assert _rel(p.period, 2 * math.pi / d["natural_frequency"]) < 1e-9
        assert _rel(p.time_constant, 1.0 / (d["damping"] * d["natural_frequency"])) < 1e-9
    assert _rel(real[0].value.real, -d["real_pole"]) < 1e-9


@pytest.mark.parametrize("name", NAVS)
def test_external_pair_has_the_designed_damping_and_period(name):
    """damping: k1 = 2 zeta w_n, k2 = 1 - (w_n / w_s)^2 for the stated period 2 pi / w_n."""
    nav = NAVS[name]
    ext = nav.external
    period = 2 * math.pi / WS if ext.period is None else ext.period
    ps = loops.poles("external", nav, WS, G)
    assert len(ps) == 2
    for p in ps:
        assert _rel(p.damping, ext.damping) < 1e-9
        assert _rel(p.period, period) < 1e-9
        wn = 2 * math.pi / period
        assert _rel(p.oscillation_period, 2 * math.pi / (wn * math.sqrt(1 - ext.damping**2))) < 1e-9


def test_undamped_poles_are_the_schuler_pair():
    """loops: D_0 = s^2 + w_s^2, poles +-i w_s, no damping, period 2 pi sqrt(R/g) (84.4 min)."""
    ps = loops.poles("undamped", Navigation(), WS, G)
    assert len(ps) == 2
    for p in ps:
        assert abs(p.value.real) < 1e-12 * WS
        assert _rel(abs(p.value.imag), WS) < 1e-12
        assert p.damping == 0.0 and p.time_constant == math.inf
    assert 84.0 < ps[0].period / 60 < 84.6


# ------------------------------------------------------------ the two constructions
@pytest.mark.parametrize("mode,name", CASES, ids=_ids(CASES))
def test_hand_transfer_functions_equal_the_interconnection(mode, name):
    """loops: the hand derivation and the python-control block
    interconnection are independent constructions of the same loop."""
    nav = NAVS[name]
    tfs = loops.channel_tf(mode, nav, WS, G)
    sys = loops.interconnection(mode, nav, WS, G)
    ins, outs = list(sys.input_labels), list(sys.output_labels)
    assert outs == list(OUTPUTS)
    assert ins == (list(INPUTS) if mode == "external" else ["accel_bias", "gyro_drift"])
    for w in (1e-5, 3e-4, 0.7 * WS, 1.9 * WS, 5e-3, 3e-2):
        Gs = np.asarray(sys(1j * w))
        for i in INPUTS:
            for o in OUTPUTS:
                h = complex(tfs[i][o](1j * w))
                if i not in ins:
                    assert h == 0.0            # the log is not used outside external damping
                    continue
                ref = Gs[outs.index(o), ins.index(i)]
                assert abs(h - ref) <= 1e-10 * abs(ref), (i, o, w, h, ref)


# ------------------------------------------------------------ steady state
@pytest.mark.parametrize("mode,name", CASES, ids=_ids(CASES))
def test_accel_bias_leaves_tilt_minus_b_over_g_and_no_velocity(mode, name):
    """loops, steady state: phi -> -b/g, dv -> 0 in every mode; dr -> b /
    ((1 - k2) w_s^2) (k2 = 0 undamped and internal)."""
    nav = NAVS[name]
    st = loops.steady_state(mode, nav, WS, G)["accel_bias"]
    assert st["tilt"].kind == "constant" and _rel(st["tilt"].value, -1.0 / G) < 1e-12
    assert st["velocity"].kind == "constant" and st["velocity"].value == 0.0
    k2 = nav.external.gains(WS)[1] if mode == "external" else 0.0
    assert st["position"].kind == "constant" and _rel(st["position"].value, 1.0 / ((1 - k2) * WS**2)) < 1e-12


@pytest.mark.parametrize("mode,name", CASES, ids=_ids(CASES))
def test_gyro_drift_leaves_velocity_minus_R_eps(mode, name):
    """loops, steady state: dv -> -R eps / (1 - k2) (external), -R eps
    (undamped mean, internal); dr grows at that rate; phi -> -k1 eps /
    ((1 - k2) w_s^2) external, 0 otherwise."""
    nav = NAVS[name]
    st = loops.steady_state(mode, nav, WS, G)["gyro_drift"]
    k1, k2 = nav.external.gains(WS) if mode == "external" else (0.0, 0.0)
    assert st["velocity"].kind == "constant" and _rel(st["velocity"].value, -R / (1 - k2)) < 1e-12
    assert st["position"].kind == "ramp" and _rel(st["position"].value, -R / (1 - k2)) < 1e-12
    want_tilt = -k1 / ((1 - k2) * WS**2)
    assert st["tilt"].kind == "constant"
    assert (st["tilt"].value == 0.0) if mode != "external" else _rel(st["tilt"].value, want_tilt) < 1e-12


@pytest.mark.parametrize("name", NAVS)
def test_reference_error_in_external_damping(name):
    """damping and loops: dv/r DC gain -k2 / (1 - k2), phi -> -k1 r / ((1 -
    k2) g); the position grows at -k2 / (1 - k2) r, or settles at k1 r / w_s^2
    when k2 = 0."""
    nav = NAVS[name]
    k1, k2 = nav.external.gains(WS)
    st = loops.steady_state("external", nav, WS, G)["reference"]
    if k2 == 0.0:
        assert st["velocity"].value == 0.0
        assert st["position"].kind == "constant" and _rel(st["position"].value, k1 / WS**2) < 1e-12
    else:
        assert _rel(st["velocity"].value, -k2 / (1 - k2)) < 1e-12
        assert st["position"].kind == "ramp" and _rel(st["position"].value, -k2 / (1 - k2)) < 1e-12
    assert _rel(st["tilt"].value, -k1 / ((1 - k2) * G)) < 1e-12


def test_the_log_does_not_reach_the_undamped_or_internal_loop():
    """loops: the reference enters only through D = dv - r, used only by external damping."""
    for mode in ("undamped", "internal"):
        st = loops.steady_state(mode, Navigation(), WS, G)["reference"]
        assert all(s.value == 0.0 for s in st.values())
        t, y = loops.step_response(mode, Navigation(), WS, G, "reference", "velocity", np.linspace(0, 1e4, 11))
        assert np.all(y == 0.0)


@pytest.mark.parametrize("mode", ["internal", "external"])
def test_step_responses_settle_at_the_steady_state(mode):
    """loops, steady state (final-value theorem) against the time response of
    the interconnection after 30 time constants (e^-30 ~ 1e-13 of the transient)."""
    nav = NAVS["z0.7071-lag10-100min"]
    tau = max(p.time_constant for p in loops.poles(mode, nav, WS, G))
    t = np.linspace(0.0, 30.0 * tau, 3001)
    st = loops.steady_state(mode, nav, WS, G)
    for i in ("accel_bias", "gyro_drift"):
        for o in ("velocity", "tilt"):
            _, y = loops.step_response(mode, nav, WS, G, i, o, t)
            scale = max(np.max(np.abs(y)), 1e-300)
            assert abs(y[-1] - st[i][o].value) <= 1e-9 * scale, (i, o, y[-1], st[i][o].value)


# ------------------------------------------------------------ time and frequency response
@pytest.mark.parametrize("zeta,period", [(0.5, None), (0.3, 3600.0), (0.9, 7200.0)])
def test_external_step_response_is_the_second_order_one(zeta, period):
    """loops, external: dv = s b / D_e, so a step b gives dv(t) = b / w_d
    e^(-zeta w_n t) sin(w_d t); a drift step eps gives dv = -g eps / D_e,
    dv(t) = -g eps / w_n^2 (1 - e^(-zeta w_n t) (cos w_d t + zeta / sqrt(1 -
    zeta^2) sin w_d t)), with w_n^2 = (1 - k2) w_s^2, w_d = w_n sqrt(1 - zeta^2)."""
    nav = Navigation(external=ExternalDamping(zeta, period))
    k1, k2 = nav.external.gains(WS)
    wn = WS * math.sqrt(1 - k2)
    assert _rel(k1, 2 * zeta * wn) < 1e-15
    wd = wn * math.sqrt(1 - zeta**2)
    t = np.linspace(0.0, 6 * 2 * math.pi / wn, 2401)
    e = np.exp(-zeta * wn * t)
    _, y = loops.step_response("external", nav, WS, G, "accel_bias", "velocity", t)
    want = e * np.sin(wd * t) / wd
    assert np.max(np.abs(y - want)) <= 1e-9 * np.max(np.abs(want))
    _, y = loops.step_response("external", nav, WS, G, "gyro_drift", "velocity", t)
    want = -G / wn**2 * (1 - e * (np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)))
    assert np.max(np.abs(y - want)) <= 1e-9 * np.max(np.abs(want))


def test_undamped_step_response_is_the_schuler_oscillation():
    """loops, undamped: dv = s b / (s^2 + w_s^2): dv(t) = b sin(w_s t) / w_s;
    dr = -g eps / (s (s^2 + w_s^2)): dr(t) = -R eps (t - sin(w_s t) / w_s)."""
    t = np.linspace(0.0, 3 * 2 * math.pi / WS, 1501)
    _, y = loops.step_response("undamped", Navigation(), WS, G, "accel_bias", "velocity", t)
    want = np.sin(WS * t) / WS
    assert np.max(np.abs(y - want)) <= 1e-9 * np.max(np.abs(want))
    _, y = loops.step_response("undamped", Navigation(), WS, G, "gyro_drift", "position", t)
    want = -R * (t - np.sin(WS * t) / WS)
    assert np.max(np.abs(y - want)) <= 1e-9 * np.max(np.abs(want))


@pytest.mark.parametrize("zeta", [0.3, 0.5, 0.9])
def test_external_bode_of_the_log_error(zeta):
    """damping, external with k2 = 0: dv / r = k1 s / (s^2 + k1 s + w_s^2):
    exactly 1 at 0 deg at s = i w_s (the real parts cancel); +90 deg far
    below and -90 deg far above, where |dv / r| -> k1 / w."""
    nav = Navigation(external=ExternalDamping(zeta))
    k1, _ = nav.external.gains(WS)
    w, mag, ph = loops.bode("external", nav, WS, G, "reference", "velocity", np.array([WS / 1e3, WS, 1e3 * WS]))
    assert abs(mag[1] - 1.0) < 1e-12 and abs(ph[1]) < 1e-9
    for k, W in enumerate(w):
        exact = k1 * W / abs(complex(WS**2 - W**2, k1 * W))
        assert _rel(mag[k], exact) < 1e-12
    assert _rel(mag[2], k1 / w[2]) < 1e-5
    assert abs(ph[0] - 90.0) < 0.2 and abs(ph[2] + 90.0) < 0.2


def test_bad_requests_are_refused():
    nav = Navigation()
    with pytest.raises(loops.LoopError, match="one of"):
        loops.channel_tf("damped", nav, WS, G)
    with pytest.raises(loops.LoopError, match="omega_s"):
        loops.poles("undamped", nav, -1.0, G)
    with pytest.raises(loops.LoopError, match="input"):
        loops.step_response("external", nav, WS, G, "accel", "velocity", [0.0, 1.0])
    with pytest.raises(loops.LoopError, match="times"):
        loops.step_response("external", nav, WS, G, "accel_bias", "velocity", [1.0, 2.0])
    with pytest.raises(loops.LoopError, match="positive"):
        loops.bode("external", nav, WS, G, "reference", "velocity", [0.0, 1.0])
