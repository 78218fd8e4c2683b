"""The paper report's section "the real filter against the analysis".

The fix-interval table of the covariance analysis (``rinscov kalman``)
next to a Monte Carlo of the real closed-loop filter on the nonlinear truth
(:mod:`rinscov.closedloop`): the paper's joint scheme of
``paper_joint_fixes.toml`` with its 10 m position fixes every
:data:`INTERVALS_H` hours, :data:`RUNS` runs each (every error term drawn
from its stated value as 1-sigma, the noises on), 72 h.

The truth runs at :data:`RATE_HZ`: at rest on the joint scheme the
navigation uses stopped-IMU data only, so the sample rate does not change
the errors; :func:`compute` measures that on one deterministic run against
100 Hz (:data:`RATE_CHECK`) and the report states the difference.

At sea (:data:`MARINE`): the EM-log damped ship with fixes (the filter also
estimates the log's errors and the sea current) and the DVL-aided
submarine, :data:`RUNS` runs each over a shorter run (the consistency of
the filter, not the 72 h error, is the question; a 72 h ship run costs 45 s
of CPU at 100 Hz), the truth at :data:`MARINE_RATE_HZ`.
"""
import os
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from ..checks import FloatArray
from ..earth import ARCSEC
from ..io import builtin, load

if TYPE_CHECKING:
    from ..scenario import Scenario

HOUR = 3600.0
FILE = "paper_joint_fixes"
INTERVALS_H = (24.0, 12.0, 6.0)
CONSIDER_IGNORES = ("asym",)
"""The mismatched filter of the last row (fixes every 12 h): it leaves out
the asymmetric scale factors, which the truth has."""
RUNS = 100
RATE_HZ = 2.0
RATE_CHECK = 100.0
SEED = 2027
OUTPUT_S = 600.0
FIGURE_INTERVAL_H = 12.0
MARINE = (("ship_joint_em_log_fixes", 12.0, 3 * HOUR), ("submarine_joint_dvl", 0.5, None))
"""(scenario file, hours, update interval in s or None for the file's)."""
MARINE_RATE_HZ = 10.0


def familywise(mc: Any, predicted: Mapping[str, FloatArray] | None = None) -> bool:
    """Whether every RMS (before and after), NEES (before and after) and NIS
    value of ``mc`` lies inside its band at the family-wise 95 % level: each
    band at ``alpha = 0.05 / (5 K)`` for K updates (Bonferroni), the test a
    consistent filter fails with probability at most 5 % however the
    statistics are correlated."""
    a = 0.05 / (5 * len(mc.time))
    pred = predicted or {}
    ok = all(np.all(mc.horizontal_rms(s, predicted=pred.get(s), alpha=a).inside) and np.all(mc.nees(s, alpha=a).inside)
             for s in ("prior", "post"))
    return bool(ok and np.all(mc.nis_band(alpha=a).inside))


def _scenario(interval_h: float, ignores: tuple[str, ...] = ()) -> "Scenario":
    from ..scenario import FilterModel
    sc = cast("Scenario", load(os.path.join(str(builtin.models_dir()), "scenarios", FILE + ".toml")))
    aid = sc.aiding
    assert aid is not None
    m = replace(aid.measurements[0], interval=interval_h * HOUR)
    return replace(sc, aiding=replace(aid, measurements=(m,), filter=FilterModel(ignores=ignores)))


def compute(runs: int | None = None, rate_hz: float | None = None, check_rate: bool = True) -> dict[str, Any]:
    """The section's numbers (plain data for the report's cache).

    Parameters
    ----------
    runs : Monte Carlo runs per interval (default :data:`RUNS`)
    rate_hz : truth sample rate, Hz (default :data:`RATE_HZ`)
    check_rate : also run one deterministic closed loop at :data:`RATE_CHECK`
        and give its largest difference to the same run at ``rate_hz``
    """
    from ..closedloop import ClosedLoop, monte_carlo_aided
    from ..linear.kalman import kalman_scenario
    from ..simulation import config_from_scenario
    n = RUNS if runs is None else runs
    rate = RATE_HZ if rate_hz is None else rate_hz
    rows: list[dict[str, Any]] = []
    series: dict[str, Any] = {}
    cases = [(h, ()) for h in INTERVALS_H] + [(FIGURE_INTERVAL_H, CONSIDER_IGNORES)]
    for j, (h, ignores) in enumerate(cases):
        sc = _scenario(h, ignores)
        cfg = config_from_scenario(sc, sample_rate=rate, seed=0, output_interval=OUTPUT_S)
        mc = monte_carlo_aided(sc, cfg, n, seed=SEED + j)      # independent runs per row
        kr = kalman_scenario(sc, times=np.arange(0.0, sc.duration + 1.0, OUTPUT_S), unaided=False)
        pred = {s: np.array([np.diag(getattr(kr._update_at(t), f"{s}_var")[:2]) for t in mc.time])
                for s in ("prior", "post")}
        rms = {s: mc.horizontal_rms(s, predicted=pred[s]) for s in ("prior", "post")}
        nees = {s: mc.nees(s) for s in ("prior", "post")}
        nis = mc.nis_band()
        rows.append({
            "interval_h": h, "ignores": list(ignores), "fixes": len(mc.time), "time": mc.time.tolist(),
            "sigma_prior": np.sqrt(pred["prior"].trace(axis1=1, axis2=2)).tolist(),
            "sigma_post": np.sqrt(pred["post"].trace(axis1=1, axis2=2)).tolist(),
            **{f"rms_{s}": rms[s].value.tolist() for s in ("prior", "post")},
            **{f"rms_{s}_band": [rms[s].lower.tolist(), rms[s].upper.tolist()] for s in ("prior", "post")},
            **{f"nees_{s}": nees[s].value.tolist() for s in ("prior", "post")},
            "nees_band": [nees["prior"].lower[0], nees["prior"].upper[0]], "nees_dof": len(mc.nav_index()),
            "nis": nis.value.tolist(), "nis_band": [float(nis.lower[0]), float(nis.upper[0])],
            "rejected": int(np.sum(~mc.accepted)), "run_seconds": float(np.mean(mc.run_seconds)),
            "familywise": familywise(mc, pred)})
        if h == FIGURE_INTERVAL_H and not ignores:
            e = mc.runs.errors                                   # (N, n_t, 9)
            series = {"t": mc.runs.time.tolist(),
                      "rms": np.sqrt(np.mean(e[:, :, 0] ** 2 + e[:, :, 1] ** 2, axis=0)).tolist(),
                      "t_sigma": kr.time.tolist(), "sigma": kr.horizontal_sigma.tolist()}
    out: dict[str, Any] = {"rows": rows, "series": series, "runs": n, "rate_hz": rate, "seed": SEED,
                           "file": FILE + ".toml", "marine": _marine(n), "marine_rate_hz": MARINE_RATE_HZ}
    if check_rate:
        sc = _scenario(FIGURE_INTERVAL_H)
        res = {}
        for r in (rate, RATE_CHECK):
            cfg = config_from_scenario(sc, sample_rate=r, seed=0, output_interval=OUTPUT_S, noise=False)
            res[r] = ClosedLoop(sc, cfg).run(seed_sequence=np.random.SeedSequence(SEED)).truth
        a, b = res[rate], res[RATE_CHECK]
        out["rate_check"] = {"rate_hz": RATE_CHECK,
                             "position_m": float(np.max(np.abs(a.position_error - b.position_error))),
                             "heading_arcsec": float(np.max(np.abs(a.attitude_error[:, 2] - b.attitude_error[:, 2])))
                             / ARCSEC}
    return out


def _marine(n: int) -> list[dict[str, Any]]:
    """The real filter at sea: per :data:`MARINE` scenario, at its last
    update, the analysis' horizontal 1-sigma and the Monte Carlo RMS before
    and after it, and the NEES / NIS / RMS counts outside their bands."""
    from ..closedloop import monte_carlo_aided
    from ..scenario import with_duration
    from ..simulation import config_from_scenario
    out = []
    for i, (name, hours, interval) in enumerate(MARINE):
        sc = cast("Scenario", load(os.path.join(str(builtin.models_dir()), "scenarios", name + ".toml")))
        aid = sc.aiding
        assert aid is not None
        if interval is not None:            # the interval first: the shortened run must hold an update
            sc = replace(sc, aiding=replace(aid, measurements=(replace(aid.measurements[0], interval=interval),)))
        sc = with_duration(sc, hours * HOUR)
        aid = sc.aiding
        assert aid is not None
        cfg = config_from_scenario(sc, sample_rate=MARINE_RATE_HZ, seed=0,
                                   output_interval=min(OUTPUT_S, hours * HOUR))
        mc = monte_carlo_aided(sc, cfg, n, seed=SEED + 10 + i)
        own = {s: (mc.P_prior if s == "prior" else mc.P_post)[0][:, 6:8, 6:8] for s in ("prior", "post")}
        rms = {s: mc.horizontal_rms(s) for s in ("prior", "post")}
        nees = {s: mc.nees(s) for s in ("prior", "post")}
        nis = mc.nis_band()
        outside = {"RMS": int(sum(np.sum(~rms[s].inside) for s in rms)),
                   "NEES": int(sum(np.sum(~nees[s].inside) for s in nees)), "NIS": int(np.sum(~nis.inside))}
        m = aid.measurements[0]
        out.append({"scenario": name, "hours": hours, "measurement": m.kind, "interval_s": m.interval,
                    "updates": len(mc.time), "log_states": sum(s.startswith("log.") for s in mc.states),
                    "sigma_prior": float(np.sqrt(np.trace(own["prior"][-1]))),
                    "sigma_post": float(np.sqrt(np.trace(own["post"][-1]))),
                    "rms_prior": float(rms["prior"].value[-1]), "rms_post": float(rms["post"].value[-1]),
                    "nees_mean": float(np.mean(np.concatenate([nees["prior"].value, nees["post"].value]))),
                    "nees_band": [float(nees["prior"].lower[0]), float(nees["prior"].upper[0])],
                    "nis_mean": float(np.mean(nis.value)), "dof": int(mc.dof[0]),
                    "outside": outside, "checks": 5 * len(mc.time), "familywise": familywise(mc)})
    return out


def marine_rows(A: Mapping[str, Any]) -> list[list[object]]:
    """Rows of the at-sea table."""
    from ..display import duration_text
    rows: list[list[object]] = []
    for r in A.get("marine", []):
        o = r["outside"]
        lo, hi = r["nees_band"]
        rows.append([r["scenario"] + ".toml", f"{r['hours']:g} h", f"{r['measurement']} every "
                     f"{duration_text(r['interval_s'])}", r["updates"], r["log_states"], r["sigma_prior"],
                     r["rms_prior"], r["sigma_post"], r["rms_post"], f"{r['nees_mean']:.2f} ({lo:.2f} .. {hi:.2f})",
                     f"{r['nis_mean']:.2f} ({r['dof']})",
                     f"{o['RMS'] + o['NEES'] + o['NIS']} of {r['checks']} (RMS {o['RMS']}, NEES {o['NEES']}, "
                     f"NIS {o['NIS']})", "yes" if r["familywise"] else "no"])
    return rows


MARINE_COLUMNS = ["scenario", "run", "measurement", "updates", "log error states",
                  "filter 1-sigma before the last update (m)", "real filter RMS before (m)",
                  "filter 1-sigma after (m)", "real filter RMS after (m)", "NEES mean over the updates (95 % band)",
                  "NIS mean (dof)", "statistics outside their 95 % band",
                  "all inside at the family-wise 95 % level"]


def table_rows(A: Mapping[str, Any]) -> list[list[object]]:
    """One row per fix interval: at the last fix (72 h) the analysis'
    horizontal 1-sigma and the real filter's Monte Carlo RMS before and
    after it, and over every fix the NEES and NIS against their bands."""
    out: list[list[object]] = []
    for r in A["rows"]:
        lo, hi = r["nees_band"]
        nees_out = sum(int(not lo <= v <= hi) for s in ("prior", "post") for v in r[f"nees_{s}"])
        nlo, nhi = r["nis_band"]
        nis_out = sum(int(not nlo <= v <= nhi) for v in r["nis"])
        rms_out = sum(int(not b[0][k] <= v <= b[1][k]) for s in ("prior", "post")
                      for b in (r[f"rms_{s}_band"],) for k, v in enumerate(r[f"rms_{s}"]))
        label = f"every {r['interval_h']:g} h" + (
            f", the filter ignores {', '.join(r['ignores'])}" if r.get("ignores") else "")
        out.append([label, r["fixes"], r["sigma_prior"][-1], r["rms_prior"][-1],
                    r["sigma_post"][-1], r["rms_post"][-1],
                    f"{min(r['nees_prior'] + r['nees_post']):.2f} .. {max(r['nees_prior'] + r['nees_post']):.2f}",
                    f"{lo:.2f} .. {hi:.2f}", f"{min(r['nis']):.2f} .. {max(r['nis']):.2f}",
                    f"{nlo:.2f} .. {nhi:.2f}", f"{rms_out + nees_out + nis_out} of {4 * r['fixes'] + r['fixes']}",
                    "yes" if r["familywise"] else "no"])
    return out


COLUMNS = ["position fixes", "fixes", "analysis 1-sigma before the last fix (m)",
           "real filter RMS before (m)", "analysis 1-sigma after (m)", "real filter RMS after (m)",
           "NEES before and after, range over the fixes", "NEES 95 % band", "NIS range", "NIS 95 % band",
           "statistics outside their 95 % band", "all inside at the family-wise 95 % level"]


def figures(A: Mapping[str, Any]) -> dict[str, tuple[Any, str]]:
    """{name: (matplotlib figure, caption)}: the Monte Carlo RMS of the
    horizontal error over time against the analysis' 1-sigma (the 12 h
    case), and NEES per fix with its band for every interval."""
    import matplotlib.pyplot as plt

    from .figures import COLORS
    S = A["series"]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.5, 3.6), gridspec_kw={"width_ratios": (1.6, 1.0)})
    ax.plot(np.asarray(S["t_sigma"]) / HOUR, S["sigma"], color=COLORS[0], lw=1.2,
            label="analysis: horizontal 1-sigma ('rinscov kalman')")
    t = np.asarray(S["t"]) / HOUR
    every = 3                                   # a marker every 30 min
    ax.plot(t[::every], np.asarray(S["rms"])[::every], "o", ms=2.6, mfc="none", color=COLORS[1],
            label=f"real filter: RMS over {A['runs']} truth runs")
    ax.set_xlabel("time (h)")
    ax.set_ylabel("horizontal position error (m)")
    ax.set_xticks(np.arange(0, 73, 12))
    ax.grid(alpha=0.3)
    ax.set_title(f"fixes every {FIGURE_INTERVAL_H:g} h", fontsize=9)
    for j, r in enumerate(r for r in A["rows"] if not r.get("ignores")):
        tf = np.asarray(r["time"]) / HOUR
        bx.plot(tf, r["nees_prior"], "o-", ms=3.5, lw=0.8, color=COLORS[j],
                label=f"every {r['interval_h']:g} h, before")
        bx.plot(tf, r["nees_post"], "s--", ms=3.0, lw=0.8, mfc="none", color=COLORS[j],
                label=f"every {r['interval_h']:g} h, after")
    lo, hi = A["rows"][0]["nees_band"]
    bx.axhspan(lo, hi, color="0.85", zorder=0, label="95 % band")
    bx.set_xlabel("fix time (h)")
    bx.set_ylabel(f"mean NEES ({A['rows'][0]['nees_dof']} states)")
    bx.set_xticks(np.arange(0, 73, 12))
    bx.set_ylim(min(lo, min(min(r["nees_prior"] + r["nees_post"]) for r in A["rows"])) - 1.5,
                max(hi, max(max(r["nees_prior"] + r["nees_post"]) for r in A["rows"])) + 1.0)
    bx.grid(alpha=0.3)
    h0, l0 = ax.get_legend_handles_labels()
    h1, l1 = bx.get_legend_handles_labels()
    fig.legend(h0 + h1, l0 + l1, loc="lower center", ncol=3, fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.2, 1, 1))
    return {"aided_real_filter": (fig, (
        f"Left: the joint scheme with 10 m position fixes every {FIGURE_INTERVAL_H:g} h: the analysis' horizontal "
        f"1-sigma (line) and the RMS of the real filter's horizontal error over {A['runs']} nonlinear truth runs "
        "(circles every 30 min). Right: mean NEES of the navigation states just before (filled) and just after "
        "(open) each fix, against the filter's own covariance, with the 95 % band."))}
