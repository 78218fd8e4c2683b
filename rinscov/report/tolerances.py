"""The paper report's section "tolerances of the joint scheme".

How well must the two IMUs' bases be aligned, and their turntables be
read, for the joint scheme to keep its advantage?  The joint scenario (``paper_joint.toml``, its IMU errors as
1-sigma) with a mounting error of IMU 2 (IMU 1 defines b) of ``e`` per axis
as 1-sigma (:attr:`rinscov.scenario.Scenario.mounting`): the 72 h
horizontal 1-sigma of the linear model per fusion policy, against the
single 6-position RINS (``paper_6pos_imu1.toml``); and per policy the
alignment at which the joint scheme is 10 % worse than with perfect
mounting, and the one at which it loses its advantage over the single RINS.

The mounting errors are independent states of sigma ``e``, so the
covariance is ``P(e) = P(0) + e^2 P_1`` exactly (linear propagation) and the
horizontal variance ``sigma^2(e) = sigma^2(0) + e^2 m``: the alignment at
which the 1-sigma reaches a level ``s`` is ``e = sqrt((s^2 - sigma^2(0)) /
m)``, with ``m`` from one more propagation (:func:`alignment_for`; the
tests check it against a propagation at that alignment).

The turntables likewise (:mod:`rinscov.turntable`), on both IMUs' z axes:
the encoder's first and second harmonics (``c1, s1, c2, s2`` of e each; the
encoder bias is a mounting error about z, in the first table) and the axis
tilt (two angles of e), all independent 1-sigma states, so the same closed
form holds.  The policies are the paper's three and the noise-optimal
blend of :func:`rinscov.design.design_fusion`.  One deterministic truth run
(72 h at 100 Hz, every hand-over and turntable error on) checks the linear
model that the tables come from.
"""
import os
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..earth import ARCSEC, NMI
from ..io import builtin, load

if TYPE_CHECKING:
    from ..fusion import Policy
    from ..scenario import Scenario
    from ..turntable import Turntable

HOURS = 72.0
ERRORS_ARCSEC = (0.0, 5.0, 10.0, 20.0, 30.0, 60.0)
POLICIES = ("paper", "hold", "latest")
OPTIMAL = "optimal (noise)"
JOINT, SINGLE = "paper_joint", "paper_6pos_imu1"
TURNTABLE_REF_ARCSEC = 10.0
"""The turntable error of the reference propagation (the closed form makes any other value exact), arcsec."""
TRUTH_RATE_HZ = 100.0


def encoder(e: float) -> "Turntable":
    """A z-axis turntable with first and second encoder harmonics of ``e`` rad each."""
    from ..turntable import AxisErrors, Turntable
    return Turntable({"z": AxisErrors(encoder_harmonics=((1, e, e), (2, e, e)))})


def tilt(e: float) -> "Turntable":
    """A z-axis turntable whose axis is tilted by ``e`` rad about x and about y."""
    from ..turntable import AxisErrors, Turntable
    return Turntable({"z": AxisErrors(tilt=(e, e))})


def _load(name: str) -> "Scenario":
    return cast("Scenario", load(os.path.join(str(builtin.models_dir()), "scenarios", name + ".toml")))


def _sigma(sc: "Scenario", policy: "Policy", e: float, turntable: "Turntable | None" = None) -> float:
    """72 h horizontal 1-sigma, n mile, with IMU 2's mounting error ``e`` rad per
    axis and ``turntable`` on both IMUs."""
    from ..linear.propagate import propagate_scenario
    s = replace(sc, policy=policy, mounting=((0.0, 0.0, 0.0), (e, e, e)) if e > 0 else (),
                turntable=(turntable, turntable) if turntable is not None else ())
    r = propagate_scenario(s, times=[HOURS * 3600.0], keep_covariance=False)
    return float(cast(Any, r.horizontal_sigma)[-1]) / NMI


def _truth_check(sc: "Scenario") -> dict[str, float]:
    """The linear model against the truth, 72 h at :data:`TRUTH_RATE_HZ`, with
    a mounting error of IMU 2 and encoder harmonics and tilts on both IMUs
    (signs differing between them), the paper policy and the paper's IMU
    errors; the largest differences and the largest errors themselves."""
    from ..linear.propagate import propagate_scenario
    from ..simulation import truth_of_scenario
    from ..turntable import AxisErrors, Turntable

    def tt(sign: float) -> Turntable:
        return Turntable({"z": AxisErrors(encoder_harmonics=((1, 5 * ARCSEC * sign, -3 * ARCSEC),
                                                             (2, 2 * ARCSEC, 2 * ARCSEC * sign)),
                                          tilt=(5 * ARCSEC, -4 * ARCSEC * sign))})
    s = replace(sc, policy="paper", turntable=(tt(1.0), tt(-1.0)),
                mounting=((0.0, 0.0, 0.0), (10 * ARCSEC, -5 * ARCSEC, 20 * ARCSEC)))
    T = truth_of_scenario(s, sample_rate=TRUTH_RATE_HZ, noise=False, output_interval=600.0)
    lin = propagate_scenario(s, times=T["t"], covariance=False).y
    y = np.asarray(T["y"])
    pos = np.hypot(y[:, 0], y[:, 1])
    return {"rate_hz": TRUTH_RATE_HZ, "hours": HOURS,
            "position_max_m": float(np.max(pos)),
            "position_diff_m": float(np.max(np.hypot(y[:, 0] - lin[:, 0], y[:, 1] - lin[:, 1]))),
            "attitude_max_arcsec": float(np.max(np.abs(y[:, 6:9])) / ARCSEC),
            "attitude_diff_arcsec": float(np.max(np.abs(y[:, 6:9] - lin[:, 6:9])) / ARCSEC)}


LIMIT_ARCSEC = 3600.0
"""Limits beyond 1 deg are not given: the error model is first order in the angles (arcsec)."""
BEYOND = "beyond 1 deg"
"""What the turntable table shows for a limit past :data:`LIMIT_ARCSEC`."""


def alignment_for(level: float, sigma0: float, sigma_ref: float, e_ref: float,
                  cap: float | None = None) -> float | None:
    """The mounting error (same unit as ``e_ref``) at which the horizontal
    1-sigma reaches ``level``, from the 1-sigma ``sigma0`` without it and
    ``sigma_ref`` with ``e_ref`` (``sigma^2 = sigma0^2 + (e / e_ref)^2
    (sigma_ref^2 - sigma0^2)``); None when the mounting error does not raise
    it, the level is below ``sigma0``, or the error would exceed ``cap``."""
    m = sigma_ref ** 2 - sigma0 ** 2
    if not m > 0 or level < sigma0:
        return None
    e = float(e_ref * np.sqrt((level ** 2 - sigma0 ** 2) / m))
    return None if cap is not None and e > cap else e


def compute(truth: bool = True) -> dict[str, Any]:
    """The section's numbers (plain data); ``truth``: also the 72 h truth check."""
    from ..design import design_fusion
    from ..linear.propagate import propagate_scenario
    joint, single = _load(JOINT), _load(SINGLE)
    r = propagate_scenario(single, times=[HOURS * 3600.0], keep_covariance=False)
    s1 = float(cast(Any, r.horizontal_sigma)[-1]) / NMI
    optimal = design_fusion(cast(Any, joint.schedule), objective="noise", imus=joint.imus).policy
    policies: list[tuple[str, Policy]] = [(p, p) for p in POLICIES] + [(OPTIMAL, optimal)]
    rows, limits, tt_rows = [], {}, []
    e_tt = TURNTABLE_REF_ARCSEC
    for label, pol in policies:
        vals = [_sigma(joint, pol, e * ARCSEC) for e in ERRORS_ARCSEC]
        rows.append([label] + vals)
        e_ref = ERRORS_ARCSEC[-1]
        limits[label] = {"ten_percent_arcsec": alignment_for(1.1 * vals[0], vals[0], vals[-1], e_ref),
                         "loses_advantage_arcsec": alignment_for(s1, vals[0], vals[-1], e_ref)}
        enc = _sigma(joint, pol, 0.0, encoder(e_tt * ARCSEC))
        til = _sigma(joint, pol, 0.0, tilt(e_tt * ARCSEC))
        cap = LIMIT_ARCSEC
        tt_rows.append([label, vals[0],
                        enc, alignment_for(1.1 * vals[0], vals[0], enc, e_tt, cap),
                        alignment_for(s1, vals[0], enc, e_tt, cap),
                        til, alignment_for(1.1 * vals[0], vals[0], til, e_tt, cap),
                        alignment_for(s1, vals[0], til, e_tt, cap)])
    return {"errors_arcsec": list(ERRORS_ARCSEC), "rows": rows, "single_sigma_nmi": s1, "limits": limits,
            "hours": HOURS, "turntable_ref_arcsec": e_tt, "turntable_rows": tt_rows,
            "truth": _truth_check(joint) if truth else None}


def table(T: Mapping[str, Any]) -> tuple[list[str], list[list[object]]]:
    """Columns and rows of the section's table."""
    cols = ["fusion policy"] + [f"e = {e:g} arcsec" for e in T["errors_arcsec"]] + [
        "e for +10 % (arcsec)", "e at which one RINS is as good (arcsec)"]    # sigma^2 is quadratic in e
    rows = []
    for r in T["rows"]:
        lim = T["limits"][r[0]]
        rows.append(list(r) + [lim["ten_percent_arcsec"], lim["loses_advantage_arcsec"]])
    return cols, rows


def turntable_table(T: Mapping[str, Any]) -> tuple[list[str], list[list[object]]]:
    """Columns and rows of the turntable table."""
    e = T["turntable_ref_arcsec"]
    cols = ["fusion policy", "perfect turntables", f"encoder harmonics {e:g} arcsec", "encoder for +10 % (arcsec)",
            "encoder at which one RINS is as good (arcsec)", f"axis tilt {e:g} arcsec", "tilt for +10 % (arcsec)",
            "tilt at which one RINS is as good (arcsec)"]
    return cols, [[BEYOND if v is None else v for v in r] for r in T["turntable_rows"]]


def text(T: Mapping[str, Any]) -> str:
    """The section's conclusion, from its numbers."""
    lim = T["limits"]
    names = [r[0] for r in T["rows"]]
    worst = min(names, key=lambda p: lim[p]["loses_advantage_arcsec"] or np.inf)
    best = max(names, key=lambda p: lim[p]["loses_advantage_arcsec"] or 0.0)
    e10 = {p: lim[p]["ten_percent_arcsec"] for p in names}
    return (f"A mounting error of IMU 2 of e per axis (1-sigma) costs the joint scheme little at 72 h: "
            f"{T['rows'][0][1]:.3f} n mile with perfect mounting, {T['rows'][0][5]:.3f} n mile with 30 arcsec "
            f"(policy paper). The 72 h 1-sigma is 10 % worse at e = {e10['paper']:.0f} arcsec (paper), "
            f"{e10['hold']:.0f} (hold), {e10['latest']:.0f} (latest). The joint scheme keeps its advantage over "
            f"one 6-position RINS ({T['single_sigma_nmi']:.2f} n mile) up to e = "
            f"{lim['paper']['loses_advantage_arcsec']:.0f} arcsec (paper), "
            f"{lim['hold']['loses_advantage_arcsec']:.0f} (hold), {lim['latest']['loses_advantage_arcsec']:.0f} "
            f"(latest), {lim[OPTIMAL]['loses_advantage_arcsec']:.0f} ({OPTIMAL}): policy {best} is the most robust "
            f"to the hand-over error, {worst} the least. Linear model; the truth simulator carries the same "
            "hand-over (tests/test_mounting.py).")


def turntable_text(T: Mapping[str, Any]) -> str:
    """The turntable table's conclusion and the truth check, from their numbers."""
    rows = {r[0]: r for r in T["turntable_rows"]}
    p = rows["paper"]

    def lim(v: float | None) -> str:
        return "beyond 1 deg (where the first-order model ends)" if v is None else f"{v:.0f} arcsec"
    out = (f"Turntable errors of both IMUs (z axis): encoder harmonics of {T['turntable_ref_arcsec']:g} arcsec "
           f"(first and second, cosine and sine, 1-sigma each) take the paper policy from {p[1]:.4f} to "
           f"{p[2]:.4f} n mile: an encoder error turns a stopped IMU about the vertical, which the velocity "
           "equation does not see (f x eps = 0) and the Earth rate turns into a tilt drift of only "
           f"e Omega cos L; 10 % worse at {lim(p[3])}. An axis tilt is a level error of the stopped IMU: "
           f"{T['turntable_ref_arcsec']:g} arcsec about x and y gives {p[5]:.3f} n mile (+10 % at {lim(p[6])}, "
           f"as bad as one RINS at {lim(p[7])}). The encoder bias is a mounting error about z and sits in the "
           "first table.")
    tc = T.get("truth")
    if tc:
        ok = tc["position_diff_m"] <= max(0.01 * tc["position_max_m"], 10.0) and \
            tc["attitude_diff_arcsec"] <= max(0.01 * tc["attitude_max_arcsec"], 0.05)
        out += (f" Linear model against the truth, {tc['hours']:g} h at {tc['rate_hz']:g} Hz with the paper's IMU "
                "errors, IMU 2 mounted 10 / -5 / 20 arcsec off and both turntables' encoders and tilts off by "
                f"2 to 5 arcsec: largest position error {tc['position_max_m']:.0f} m, the two models differ by "
                f"{tc['position_diff_m']:.2f} m; attitude {tc['attitude_max_arcsec']:.2f} arcsec, differing by "
                f"{tc['attitude_diff_arcsec']:.4f} arcsec ("
                + ("within" if ok else "OUTSIDE") + " the 1 % / 10 m / 0.05 arcsec rule).")
    return out
