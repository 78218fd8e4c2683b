"""The paper report's section "tolerances of the joint scheme".

How well must the two IMUs' bases be aligned for the joint scheme to keep
its advantage?  The joint scenario (``paper_joint.toml``, its IMU errors as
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
"""
import os
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..earth import ARCSEC, NMI
from ..io import builtin, load

if TYPE_CHECKING:
    from ..scenario import Scenario

HOURS = 72.0
ERRORS_ARCSEC = (0.0, 5.0, 10.0, 20.0, 30.0, 60.0)
POLICIES = ("paper", "hold", "latest")
JOINT, SINGLE = "paper_joint", "paper_6pos_imu1"


def _load(name: str) -> "Scenario":
    return cast("Scenario", load(os.path.join(str(builtin.models_dir()), "scenarios", name + ".toml")))


def _sigma(sc: "Scenario", policy: str, e: float) -> float:
    """72 h horizontal 1-sigma, n mile, with IMU 2's mounting error ``e`` rad per axis."""
    from ..linear.propagate import propagate_scenario
    s = replace(sc, policy=policy, mounting=((0.0, 0.0, 0.0), (e, e, e)) if e > 0 else ())
    r = propagate_scenario(s, times=[HOURS * 3600.0], keep_covariance=False)
    return float(cast(Any, r.horizontal_sigma)[-1]) / NMI


def alignment_for(level: float, sigma0: float, sigma_ref: float, e_ref: float) -> float | None:
    """The mounting error (same unit as ``e_ref``) at which the horizontal
    1-sigma reaches ``level``, from the 1-sigma ``sigma0`` without it and
    ``sigma_ref`` with ``e_ref`` (``sigma^2 = sigma0^2 + (e / e_ref)^2
    (sigma_ref^2 - sigma0^2)``); None when the mounting error does not raise
    it or the level is below ``sigma0``."""
    m = sigma_ref ** 2 - sigma0 ** 2
    if not m > 0 or level < sigma0:
        return None
    return float(e_ref * np.sqrt((level ** 2 - sigma0 ** 2) / m))


def compute() -> dict[str, Any]:
    """The section's numbers (plain data)."""
    from ..linear.propagate import propagate_scenario
    joint, single = _load(JOINT), _load(SINGLE)
    r = propagate_scenario(single, times=[HOURS * 3600.0], keep_covariance=False)
    s1 = float(cast(Any, r.horizontal_sigma)[-1]) / NMI
    rows, limits = [], {}
    for pol in POLICIES:
        vals = [_sigma(joint, pol, e * ARCSEC) for e in ERRORS_ARCSEC]
        rows.append([pol] + vals)
        e_ref = ERRORS_ARCSEC[-1]
        limits[pol] = {"ten_percent_arcsec": alignment_for(1.1 * vals[0], vals[0], vals[-1], e_ref),
                       "loses_advantage_arcsec": alignment_for(s1, vals[0], vals[-1], e_ref)}
    return {"errors_arcsec": list(ERRORS_ARCSEC), "rows": rows, "single_sigma_nmi": s1, "limits": limits,
            "hours": HOURS}


def table(T: Mapping[str, Any]) -> tuple[list[str], list[list[object]]]:
    """Columns and rows of the section's table."""
    cols = ["fusion policy"] + [f"e = {e:g} arcsec" for e in T["errors_arcsec"]] + [
        "e for +10 % (arcsec)", "e at which one RINS is as good (arcsec)"]    # sigma^2 is quadratic in e
    rows = []
    for r in T["rows"]:
        lim = T["limits"][r[0]]
        rows.append(list(r) + [lim["ten_percent_arcsec"], lim["loses_advantage_arcsec"]])
    return cols, rows


def text(T: Mapping[str, Any]) -> str:
    """The section's conclusion, from its numbers."""
    lim = T["limits"]
    worst = min(POLICIES, key=lambda p: lim[p]["loses_advantage_arcsec"] or np.inf)
    best = max(POLICIES, key=lambda p: lim[p]["loses_advantage_arcsec"] or 0.0)
    e10 = {p: lim[p]["ten_percent_arcsec"] for p in POLICIES}
    return (f"A mounting error of IMU 2 of e per axis (1-sigma) costs the joint scheme little at 72 h: "
            f"{T['rows'][0][1]:.3f} n mile with perfect mounting, {T['rows'][0][5]:.3f} n mile with 30 arcsec "
            f"(policy paper). The 72 h 1-sigma is 10 % worse at e = {e10['paper']:.0f} arcsec (paper), "
            f"{e10['hold']:.0f} (hold), {e10['latest']:.0f} (latest). The joint scheme keeps its advantage over "
            f"one 6-position RINS ({T['single_sigma_nmi']:.2f} n mile) up to e = "
            f"{lim['paper']['loses_advantage_arcsec']:.0f} arcsec (paper), "
            f"{lim['hold']['loses_advantage_arcsec']:.0f} (hold), {lim['latest']['loses_advantage_arcsec']:.0f} "
            f"(latest): policy {best} is the most robust to the hand-over error, {worst} the least. Linear "
            "model; the truth simulator carries the same hand-over (tests/test_mounting.py). Encoder errors "
            "are not in this table yet.")
