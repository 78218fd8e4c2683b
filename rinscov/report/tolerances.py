"""The paper report's section "tolerances of the joint scheme".

How well must the two IMUs' bases be aligned for the joint scheme to keep
its advantage?  The joint scenario (``paper_joint.toml``, its IMU errors as
1-sigma) with a mounting error of IMU 2 (IMU 1 defines b) of ``e`` per axis
as 1-sigma (:attr:`rinscov.scenario.Scenario.mounting`): the 72 h
horizontal 1-sigma of the linear model per fusion policy, against the
single 6-position RINS (``paper_6pos_imu1.toml``); and per policy the
alignment at which the joint scheme is 10 % worse than with perfect
mounting, and the one at which it loses its advantage over the single RINS
(bisection on ``e`` to 0.1 arcsec; the 1-sigma grows monotonically with
``e``).
"""
import os
from collections.abc import Callable, Mapping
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


def _bisect(f: Callable[[float], float], level: float, lo: float, hi: float, tol: float = 0.1 * ARCSEC) -> float | None:
    """The smallest ``e`` in [lo, hi] with ``f(e) >= level`` (f increasing), or None."""
    if f(hi) < level:
        return None
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if f(mid) < level else (lo, mid)
    return 0.5 * (lo + hi)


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
        def f(e: float, pol: str = pol) -> float:
            return _sigma(joint, pol, e)
        e10 = _bisect(f, 1.1 * vals[0], 0.0, 3600.0 * ARCSEC)
        eq = _bisect(f, s1, 0.0, 3600.0 * ARCSEC)
        limits[pol] = {"ten_percent_arcsec": None if e10 is None else e10 / ARCSEC,
                       "loses_advantage_arcsec": None if eq is None else eq / ARCSEC}
    return {"errors_arcsec": list(ERRORS_ARCSEC), "rows": rows, "single_sigma_nmi": s1, "limits": limits,
            "hours": HOURS}


def table(T: Mapping[str, Any]) -> tuple[list[str], list[list[object]]]:
    """Columns and rows of the section's table."""
    cols = ["fusion policy"] + [f"e = {e:g} arcsec" for e in T["errors_arcsec"]] + [
        "e for +10 % (arcsec)", "e at which one RINS is as good (arcsec)"]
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
