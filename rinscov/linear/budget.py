"""Error budgets: how much each source contributes to each navigation error.

For a linear model the error at time t is ``y(t) = H(t) Phi(t, 0) x0 +
(noise)``.  With the stated values of the sources as ``x0``:

* the **deterministic** contribution of a source is ``H Phi[:, j] x0_j`` for
  its state j (signed; the contributions of all sources add up to the
  deterministic error exactly, by linearity);
* the **1-sigma** contribution, with the stated values as 1-sigma of
  independent sources, is the square root of its variance
  ``(H Phi[:, j])**2 sigma_j**2`` for an initial-value source and
  ``diag(H Q_s H^T)`` for a white-noise source s (ARW, VRW, random walks,
  Gauss-Markov driving noise); the variances add up to the total variance.

Horizontal position: the deterministic value of a source is the length of
its (east, north) contribution (these lengths do *not* add up); its variance
is ``var_E + var_N`` (these do add up; the total's square root is the DRMS).

Source levels: ``term`` (``imu1.gyro_scale_z``, ``imu1.arw``,
``initial.psi_E``), ``kind`` (``imu1.gyro_scale``, ``imu1.arw``,
``initial.attitude``) and ``type`` (``gyro_scale``, ``arw``,
``initial.attitude``: the IMUs merged).
"""
import csv
import io
import json
import math
import os
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any, TypeAlias

import numpy as np

from .. import earth
from ..atomic import write_atomic
from ..checks import FloatArray
from ..scenario import Scenario
from .errormodel import ErrorModel
from .propagate import Progress, PropagationError, run

Quantity: TypeAlias = tuple[str, int | None, str, float]
"""A row of :data:`QUANTITIES`: name, output row (None: horizontal), unit label, scale from SI."""
_Block: TypeAlias = list[tuple[str, list[tuple[float, float]]]]     # per source: (det, sigma) per quantity

QUANTITIES: tuple[Quantity, ...] = (
    # name, output row (None: horizontal), unit label, scale from SI
    ("pos_E", 0, "m", 1.0),
    ("pos_N", 1, "m", 1.0),
    ("pos_H", None, "m", 1.0),
    ("pos_H_nmi", None, "n mile", 1.0 / earth.NMI),
    ("att_E", 6, "arcsec", 1.0 / earth.ARCSEC),
    ("att_N", 7, "arcsec", 1.0 / earth.ARCSEC),
    ("att_U", 8, "arcsec", 1.0 / earth.ARCSEC),
    ("vel_E", 3, "m/s", 1.0),
    ("vel_N", 4, "m/s", 1.0),
)
WORDS = {"pos_E": "east position error", "pos_N": "north position error", "pos_H": "horizontal position error",
         "pos_H_nmi": "horizontal position error", "att_E": "attitude error about east",
         "att_N": "attitude error about north", "att_U": "heading error", "vel_E": "east velocity error",
         "vel_N": "north velocity error"}
"""The printed header of each :data:`QUANTITIES` name (the CSV and JSON keep the names)."""
LEVELS = ("term", "kind", "type")
_INITIAL_KIND = {"psi": "attitude", "phi": "attitude", "dv": "velocity", "dr": "position",
                 "dlat": "position", "dlon": "position", "dh": "position"}


def _kind_of(term: str) -> str:
    """``imu1.gyro_scale_z`` -> ``imu1.gyro_scale``; ``imu1.gyro_mis_xy`` ->
    ``imu1.gyro_mis``; ``initial.psi_E`` -> ``initial.attitude``;
    ``imu1.gyro_gm_x`` -> ``imu1.gyro_bias_instability``; ``log.mis_z`` ->
    ``log.misalignment``, ``log.bias_x`` -> ``log.bias``, ``log.current_E``
    -> ``log.current``; ``imu1.lever_y`` -> ``imu1.lever_arm``, ``log.lever_z``
    -> ``log.lever_arm``; ``imu2.mount_z`` -> ``imu2.mounting``;
    ``imu2.tt_z_c1`` -> ``imu2.encoder_z``, ``imu2.tt_z_tilt1`` -> ``imu2.axis_tilt_z``;
    ``imu1.gyro_g_xz`` -> ``imu1.gyro_g``, ``imu1.accel_k2_x`` -> ``imu1.accel_k2``,
    ``imu1.gyro_temp_x`` -> ``imu1.gyro_temp``."""
    head, _, tail = term.partition(".")
    if head == "initial":
        return "initial." + _INITIAL_KIND[tail.split("_")[0]]
    if head == "log":               # log.mis_x -> log.misalignment, log.current_E -> log.current
        base = tail.split("_")[0]
        return "log." + {"mis": "misalignment", "lever": "lever_arm"}.get(base, base)
    parts = tail.split("_")
    if len(parts) == 3 and parts[0] == "tt":             # imu2.tt_z_s1 -> imu2.encoder_z
        return f"{head}.{'axis_tilt' if parts[2].startswith('tilt') else 'encoder'}_{parts[1]}"
    if len(parts) == 2 and parts[0] == "lever":          # imu1.lever_x -> imu1.lever_arm
        return f"{head}.lever_arm"
    if len(parts) == 2 and parts[0] == "mount":          # imu2.mount_z -> imu2.mounting
        return f"{head}.mounting"
    if len(parts) == 3 and parts[1] in ("bias", "scale", "asym", "mis", "g", "k2", "temp"):
        return f"{head}.{parts[0]}_{parts[1]}"
    if len(parts) == 3 and parts[1] == "gm":
        return f"{head}.{parts[0]}_bias_instability"
    if len(parts) == 3 and parts[1].startswith("fl") and parts[1][2:].isdigit():   # imu1.gyro_fl3_x
        return f"{head}.{parts[0]}_flicker"
    return term


def _type_of(term: str) -> str:
    k = _kind_of(term)
    head, _, tail = k.partition(".")
    if head == "log":
        return "log_" + tail
    return k if head == "initial" else tail


def _level_name(term: str, level: str) -> str:
    if level == "term":
        return term
    if level == "kind":
        return _kind_of(term)
    if level == "type":
        return _type_of(term)
    raise PropagationError(f"budget level must be one of {LEVELS}, got {level!r}")


@dataclass
class BudgetResult:
    """Per-source contributions at chosen times.

    Attributes
    ----------
    scenario : str
    times : (n_t,) s
    sources : tuple of str, term-level source names
    quantities : tuple of str, :data:`QUANTITIES` names
    units : tuple of str
    det : (n_src, n_t, 9) signed deterministic contributions to the nine
        navigation outputs (SI: m, m/s, rad; see rinscov.linear.errormodel.OUTPUTS)
    var : (n_src, n_t, 9) variance contributions (SI^2)
    total_det : (n_t, 9) deterministic error from the full propagation
    total_var : (n_t, 9) variance from the full covariance propagation
    """
    scenario: str
    times: FloatArray
    sources: tuple[str, ...]
    det: FloatArray
    var: FloatArray
    total_det: FloatArray
    total_var: FloatArray
    meta: dict[str, Any] = field(default_factory=dict)

    quantities = tuple(q[0] for q in QUANTITIES)
    units = tuple(q[2] for q in QUANTITIES)

    # ------------------------------------------------------------ values
    def grouped(self, level: str = "kind") -> tuple[tuple[str, ...], FloatArray, FloatArray]:
        """``(names, det, var)`` summed over the sources of each group."""
        names: list[str] = []
        group_of = []
        for s in self.sources:
            g = _level_name(s, level)
            if g not in names:
                names.append(g)
            group_of.append(names.index(g))
        index = np.array(group_of, dtype=int)
        det = np.zeros((len(names),) + self.det.shape[1:])
        var = np.zeros((len(names),) + self.var.shape[1:])
        np.add.at(det, index, self.det)
        np.add.at(var, index, self.var)
        return tuple(names), det, var

    @staticmethod
    def _quantity(det: FloatArray, var: FloatArray, q: Quantity) -> tuple[FloatArray, FloatArray]:
        """Deterministic value and 1-sigma of quantity ``q`` (a QUANTITIES row)
        from contributions ``det``, ``var`` (..., 9), in report units."""
        _, row, _, scale = q
        if row is None:
            d = np.hypot(det[..., 0], det[..., 1])
            v = var[..., 0] + var[..., 1]
        else:
            d = det[..., row]
            v = var[..., row]
        return d * scale, np.sqrt(np.maximum(v, 0.0)) * scale

    def table(self, level: str = "kind", kind: str = "both") -> list[dict[str, float | str]]:
        """Rows of the budget: list of dicts with ``source``, ``time_s`` and,
        per quantity, ``<q>`` (deterministic) and ``<q>_sigma`` (1-sigma),
        in report units; the last rows per time are ``total``."""
        names, det, var = self.grouped(level)
        rows = []
        for it, t in enumerate(self.times):
            for name, d, v in list(zip(names, det[:, it], var[:, it])) + [
                    ("total", self.total_det[it], self.total_var[it])]:
                row: dict[str, float | str] = {"time_s": float(t), "source": name}
                for q in QUANTITIES:
                    dv, sv = self._quantity(d, v, q)
                    row[q[0]] = float(dv)
                    row[q[0] + "_sigma"] = float(sv)
                rows.append(row)
        return rows

    def additivity_error(self) -> tuple[float, float]:
        """Largest relative mismatch of (sum of variances vs total variance,
        sum of deterministic contributions vs the deterministic total)."""
        sv = self.var.sum(axis=0)
        sd = self.det.sum(axis=0)
        ev = np.max(np.abs(sv - self.total_var) / np.maximum(np.abs(self.total_var), 1e-300))
        scale = np.maximum(np.max(np.abs(self.total_det), axis=0), 1e-300)
        ed = np.max(np.abs(sd - self.total_det) / scale)
        return float(ev), float(ed)

    # --------------------------------------------------------- rendering
    def _render_rows(self, level: str,
                     quantities: Collection[str]) -> tuple[list[Quantity], list[tuple[float, _Block]]]:
        """Quantities and, per time, the (deterministic, 1-sigma) cells of every
        source and the total, round-off printed as 0 (:mod:`rinscov.display`:
        per time and quantity, the scale is the largest of those values)."""
        from ..display import round_off, unit_floor
        qs = [q for q in QUANTITIES if q[0] in quantities]
        names, det, var = self.grouped(level)
        out = []
        for it, t in enumerate(self.times):
            rows = list(zip(names, det[:, it], var[:, it])) + [("total", self.total_det[it], self.total_var[it])]
            cols = []
            for q in qs:
                pairs = np.array([self._quantity(d, v, q) for _, d, v in rows], dtype=float)     # (n_rows, 2)
                cols.append(round_off(pairs, floor=unit_floor(q[2])))
            block: _Block = [(name, [(float(c[k, 0]), float(c[k, 1])) for c in cols])
                             for k, (name, _, _) in enumerate(rows)]
            out.append((float(t), block))
        return qs, out

    def to_text(self, level: str = "kind",
                quantities: Collection[str] = ("pos_E", "pos_N", "pos_H_nmi", "att_U")) -> str:
        """Terminal table: per time, one line per source: deterministic value
        and 1-sigma of each quantity (headers in words with units,
        :data:`WORDS`; round-off printed as 0)."""
        from ..display import text_table
        qs, blocks = self._render_rows(level, quantities)
        sub = f"{'deterministic':>14s} |{'1-sigma':>11s}"
        headers = ["source"] + [f"{WORDS[q[0]]} [{q[2]}]\n{sub}" for q in qs]
        lines = [f"budget of {self.scenario!r}: per source, the deterministic contribution with the stated "
                 "values | the 1-sigma contribution with the values as 1-sigma of independent sources"]
        for t, block in blocks:
            rows = [[name] + [f"{d:>14.4g} |{s:>11.4g}" for d, s in cells] for name, cells in block]
            table = text_table(headers, rows, width=27)
            lines.append("")
            lines.append(f"t = {t:g} s ({t / 3600:g} h)")
            lines += table[:-1]
            lines.append("-" * len(table[-2]))          # above the total
            lines.append(table[-1])
        lines.append("")
        lines.append("horizontal position error: deterministic, the length of the (east, north) contribution "
                     "(these lengths do not add up); 1-sigma, sqrt(var_E + var_N) (the variances add up)")
        return "\n".join(lines) + "\n"

    def to_markdown(self, level: str = "kind",
                    quantities: Collection[str] = ("pos_E", "pos_N", "pos_H_nmi", "att_U")) -> str:
        """Markdown tables, one per time; cells ``deterministic / 1-sigma``
        (round-off printed as 0)."""
        qs, blocks = self._render_rows(level, quantities)
        lines = [f"Budget of `{self.scenario}`: deterministic contribution / 1-sigma contribution."]
        for t, block in blocks:
            lines += ["", f"**t = {t / 3600:g} h**", "",
                      "| source | " + " | ".join(f"{WORDS[q[0]]} [{q[2]}]" for q in qs) + " |",
                      "|---|" + "---:|" * len(qs)]
            for name, cells in block:
                nm = f"**{name}**" if name == "total" else f"`{name}`"
                lines.append(f"| {nm} | " + " | ".join(f"{d:.4g} / {s:.4g}" for d, s in cells) + " |")
        return "\n".join(lines) + "\n"

    def to_csv(self, level: str = "kind", path: str | os.PathLike[str] | None = None) -> str:
        """CSV: one row per (time, source) with every quantity and its sigma."""
        rows = self.table(level)
        buf = io.StringIO()
        wr = csv.DictWriter(buf, fieldnames=list(rows[0]))
        wr.writeheader()
        for r in rows:
            wr.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in r.items()})
        text = buf.getvalue()
        if path is not None:
            write_atomic(path, text)
        return text

    def to_json(self, level: str = "kind", path: str | os.PathLike[str] | None = None) -> str:
        """JSON: scenario, times, units and the rows of :meth:`table`."""
        doc = {"scenario": self.scenario, "times_s": [float(t) for t in self.times], "level": level,
               "quantities": {q[0]: q[2] for q in QUANTITIES}, "meta": self.meta,
               "rows": self.table(level)}
        text = json.dumps(doc, indent=1)
        if path is not None:
            write_atomic(path, text)
        return text


def budget_scenario(scenario: Scenario, times: Iterable[float] | None = None, formulation: str = "psi",
                    method: str = "auto", step: float | None = None, quad_nodes: int = 4,
                    progress: Progress | None = None) -> BudgetResult:
    """Per-source error budget of a scenario.

    Parameters
    ----------
    scenario : rinscov.scenario.Scenario
    times : sequence of s, or None (``scenario.budget_times``, default 1 h,
        24 h, 72 h)
    formulation, method, step, quad_nodes, progress : as in
        :func:`rinscov.linear.propagate.propagate_scenario`

    Returns
    -------
    BudgetResult
    """
    times = np.array(sorted(float(t) for t in (scenario.budget_times if times is None else times)))
    model = ErrorModel(scenario, formulation)
    n = model.n
    x0 = model.initial_state()
    s0 = model.initial_sigma()
    groups = [[src] for src in model.noise_sources]
    # one pass: the transition Phi(t, 0) (identity columns) and one noise
    # covariance per source; a second, independent pass gives the totals
    X0 = np.eye(n)
    covs0 = [np.zeros((n, n)) for _ in groups]
    X, covs, used = run(model, times, X0, covs0, method=method, step=step, quad_nodes=quad_nodes,
                        groups=groups, progress=progress)
    Xt, Pt, _ = run(model, times, x0[:, None], [np.diag(s0**2)], method=method, step=step,
                    quad_nodes=quad_nodes, groups=None)
    H = np.stack([model.output_map(t) for t in times])             # (n_t, 9, N)
    HPhi = np.einsum("tij,tjk->tki", H, X)                          # (n_t, N, 9): column k's response
    sources, det, var = [], [], []
    for k, name in enumerate(model.states):
        if x0[k] == 0.0 and s0[k] == 0.0:
            continue
        sources.append(("initial." + name) if k < model.n_nav else name)
        det.append(HPhi[:, k, :] * x0[k])
        var.append(HPhi[:, k, :] ** 2 * s0[k] ** 2)
    for src, Q in zip(model.noise_sources, covs):
        sources.append(src.name)
        det.append(np.zeros((len(times), 9)))
        var.append(np.einsum("tij,tjk,tik->ti", H, Q, H))
    total_det = np.einsum("tij,tj->ti", H, Xt[:, :, 0])
    total_var = np.einsum("tij,tjk,tik->ti", H, Pt[0], H)
    return BudgetResult(scenario=scenario.name, times=times, sources=tuple(sources),
                        det=np.array(det).reshape(len(sources), len(times), 9),
                        var=np.array(var).reshape(len(sources), len(times), 9),
                        total_det=total_det, total_var=total_var,
                        meta={"method": used, "formulation": formulation,
                              "latitude_deg": math.degrees(scenario.latitude),
                              "vertical": scenario.vertical.mode})


# ============================================================ paper table
def with_asymmetry_convention(scenario: Scenario, convention: str) -> Scenario:
    """The scenario with every asymmetric scale factor read in ``convention``.

    rinscov stores the half-difference; the paper's files state their values
    as half-differences.  ``"full-difference"`` re-reads the same printed
    numbers as full differences, i.e. halves every ``asym``.
    """
    if convention == "half-difference":
        return scenario
    if convention != "full-difference":
        raise PropagationError(f"asymmetry convention must be half-difference or full-difference, got {convention!r}")
    imus = tuple(replace(i, gyro=replace(i.gyro, asym=i.gyro.asym / 2.0),
                         accel=replace(i.accel, asym=i.accel.asym / 2.0)) for i in scenario.imus)
    return replace(scenario, imus=imus)


def reproduction_table(scenarios: Mapping[str, Scenario],
                       latitudes_deg: Collection[float] = (0.0, 15.0, 30.0, 45.0, 60.0),
                       conventions: Collection[str] = ("half-difference", "full-difference"),
                       time: float = 259200.0, method: str = "auto",
                       progress: Callable[[int, int], object] | None = None) -> list[dict[str, str | float]]:
    """72 h horizontal position error of several scenarios (paper item 6).

    Parameters
    ----------
    scenarios : dict label -> Scenario
    latitudes_deg : latitudes at which each scenario is re-run, deg
    conventions : asymmetry conventions (see :func:`with_asymmetry_convention`)
    time : s at which the error is taken
    method : propagation method (``"auto"`` uses the fast path)
    progress : callable (done, total) or None
        Called after each scenario, convention and latitude run.

    Returns
    -------
    list of dicts: ``scenario``, ``latitude_deg``, ``convention``,
    ``det_nmi`` (deterministic horizontal error at ``time``, stated values),
    ``max_det_nmi`` (largest deterministic horizontal error on a 10 min grid
    up to ``time``), ``sigma_nmi`` (1-sigma DRMS with the values as sigmas),
    ``det_east_m``, ``det_north_m``.
    """
    rows: list[dict[str, str | float]] = []
    total = len(scenarios) * len(latitudes_deg) * len(conventions)
    done = 0
    grid = np.arange(0.0, time + 1e-9, 600.0)
    if grid[-1] != time:
        grid = np.append(grid, time)
    for label, sc in scenarios.items():
        for conv in conventions:
            for lat in latitudes_deg:
                s = replace(with_asymmetry_convention(sc, conv), latitude=math.radians(lat),
                            duration=max(sc.duration, time))
                model = ErrorModel(s)
                x0 = model.initial_state()[:, None]
                s0 = model.initial_sigma()
                Xd, _, _ = run(model, grid, x0, [], method=method, groups=[])
                Xc, Pc, _ = run(model, np.array([time]), x0, [np.diag(s0**2)], method=method)
                H = model.output_map(0.0)
                y = np.einsum("ij,tj->ti", H, Xd[:, :, 0])
                hz = np.hypot(y[:, 0], y[:, 1])
                yv = H @ Pc[0][0] @ H.T
                rows.append({"scenario": label, "latitude_deg": lat, "convention": conv,
                             "det_nmi": float(hz[-1] / earth.NMI),
                             "max_det_nmi": float(hz.max() / earth.NMI),
                             "sigma_nmi": float(math.sqrt(yv[0, 0] + yv[1, 1]) / earth.NMI),
                             "det_east_m": float(y[-1, 0]), "det_north_m": float(y[-1, 1])})
                done += 1
                if progress is not None:
                    progress(done, total)
    return rows


def reproduction_markdown(rows: Sequence[Mapping[str, Any]]) -> str:
    """Markdown of :func:`reproduction_table` rows: one table per convention,
    scenarios down, latitudes across, cells ``final / max / 1-sigma`` n mile."""
    convs = list(dict.fromkeys(r["convention"] for r in rows))
    lats = list(dict.fromkeys(r["latitude_deg"] for r in rows))
    labels = list(dict.fromkeys(r["scenario"] for r in rows))
    out = []
    for conv in convs:
        out += ["", f"Asymmetry read as **{conv}** (cells: deterministic at 72 h / largest "
                    "deterministic up to 72 h / 1-sigma DRMS at 72 h, n mile)", "",
                "| scenario | " + " | ".join(f"L = {l:g} deg" for l in lats) + " |",
                "|---|" + "---:|" * len(lats)]
        for lab in labels:
            cells = []
            for l in lats:
                r = next(r for r in rows if r["scenario"] == lab and r["latitude_deg"] == l
                         and r["convention"] == conv)
                cells.append(f"{r['det_nmi']:.2f} / {r['max_det_nmi']:.2f} / {r['sigma_nmi']:.2f}")
            out.append(f"| {lab} | " + " | ".join(cells) + " |")
    return "\n".join(out) + "\n"
