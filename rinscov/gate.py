"""The CI gate and the integral tables of the CLI.

``check_files`` evaluates what every scheme or joint-schedule file declares it
cancels (``[cancels]``): scheme claims through
:func:`rinscov.modulation.check_claims`; joint-schedule claims per IMU and
per fusion policy over the data the fused navigation takes from that IMU
(:func:`rinscov.modulation.weighted_term_integrals`), plus the claims of each
member scheme.  A file that cannot be read becomes an error row (exit 2), not
a traceback.  Renderers: terminal text, JSON and JUnit XML.
"""
import json
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, cast
from xml.sax.saxutils import quoteattr

import numpy as np

from . import modulation
from .checks import FloatArray
from .earth import DEG, DEG_PER_H, G0
from .errors import RinscovError
from .fusion import Selector, policy_names
from .imu import ImuErrors
from .io import ModelFileError, kind_of, kind_of_data, load, read_toml
from .io.modelfiles import load_imu
from .schemes import JointSchedule, Scheme

if TYPE_CHECKING:
    from .modulation.quadrature import Motion
    from .scenario import Scenario
    from .timeline import Timeline

UG = 1e-6 * G0


@dataclass(frozen=True)
class GateRow:
    """One evaluated claim: file, subject (scheme, or schedule / IMU /
    policy), mode, claim, residual (dimensionless), tolerance, passed.

    With an IMU's values (:func:`physical_rows`): ``equivalent``, the constant
    error the claimed term leaves over a cycle (rad/s for a gyro term, m/s^2
    for an accelerometer term: the uncancelled cycle integral of the checked
    components times the IMU's value, over the period) and its tolerance;
    ``position``, the largest horizontal position error up to 72 h at rest
    that the term alone causes (m, the linear model), and its tolerance.
    With a scenario's turntable errors (:func:`with_turntable`):
    ``turntable_residual`` and ``turntable_equivalent``, the same with the
    true mount motion.  ``passed`` needs every tolerance given to hold."""
    file: str
    subject: str
    mode: str
    claim: str
    residual: float
    tolerance: float
    passed: bool
    sensor: str = ""
    equivalent: float | None = None
    equivalent_tolerance: float | None = None
    position: float | None = None
    position_tolerance: float | None = None
    turntable_residual: float | None = None
    turntable_equivalent: float | None = None


@dataclass
class GateReport:
    rows: list[GateRow] = field(default_factory=list)
    errors: list[tuple[str, str]] = field(default_factory=list)    # (file, message)
    lat: float = 45.0 * DEG
    scenario_files: int = 0          # scenario files, checked at their own latitude

    @property
    def passed(self) -> bool:
        return not self.errors and all(r.passed for r in self.rows)


def joint_claims(schedule: JointSchedule, lat: float, C_nb: FloatArray | None = None,
                 path: str = "") -> list[GateRow]:
    """Evaluate a joint schedule's fused-data claims for every policy it names.

    Parameters
    ----------
    schedule : JointSchedule
    lat : float, rad
        Latitude of the vehicle at rest.
    C_nb : (3, 3) array or None
        Vehicle attitude, as in :func:`rinscov.modulation.term_integrals`.
    path : str
        File name put into the rows.

    Returns
    -------
    list of :class:`GateRow`
    """
    return [GateRow(path, c.scheme, c.mode, c.claim, c.residual, c.tolerance, c.passed)
            for c in modulation.check_joint_claims(schedule, lat, C_nb)]


POSITION_HOURS = 72.0
"""Horizon of the position column of :func:`physical_rows`, h."""


def _single_term(imu: ImuErrors, term: str) -> ImuErrors:
    """``imu`` with every error zero but ``term`` (noise terms dropped)."""
    from dataclasses import replace as _replace

    from .imu import SensorErrors
    info = modulation.term_info(term)
    v = modulation.imu_value(imu, term)
    se = SensorErrors()
    if info.kind == "mis":
        m = np.zeros((3, 3))
        m[info.axis, info.input] = v
        se = _replace(se, misalignment=m)
    else:
        arr = np.zeros(3)
        arr[info.axis] = v
        kw: dict[str, object] = {info.kind: arr}
        se = _replace(se, **kw)  # type: ignore[arg-type]
    zero = SensorErrors()
    return ImuErrors(f"{imu.name}:{term}", gyro=se if info.sensor == "gyro" else zero,
                     accel=se if info.sensor == "accel" else zero)


def _position_72h(obj: Scheme | JointSchedule, policy: str | None, k: int, imu: ImuErrors, term: str,
                  lat: float) -> float:
    """Largest horizontal position error (m) up to :data:`POSITION_HOURS` at
    rest at ``lat`` of the linear model with only ``term`` of IMU ``k``."""
    from .linear.propagate import propagate_scenario
    from .scenario import Scenario
    one = _single_term(imu, term)
    if isinstance(obj, Scheme):
        sc = Scenario("gate", imus=(one,), scheme=obj, latitude=lat, duration=POSITION_HOURS * 3600.0)
    else:
        n = len(obj.schemes)
        imus = tuple(one if j == k else ImuErrors("zero") for j in range(n))
        sc = Scenario("gate", imus=imus, schedule=obj, policy=policy or "paper", latitude=lat,
                      duration=POSITION_HOURS * 3600.0)
    t = np.arange(0.0, sc.duration + 1.0, 600.0)
    r = propagate_scenario(sc, times=t, covariance=False)
    return float(np.max(np.asarray(r.horizontal)))


def physical_rows(obj: Scheme | JointSchedule, claims: Sequence["modulation.ClaimResult"], path: str,
                  imus: Sequence[ImuErrors], lat: float, position: bool = True,
                  subject_prefix: str = "") -> list[GateRow]:
    """:class:`GateRow` of ``claims`` of ``obj`` with the IMU values: the
    equivalent constant error of each claimed term and, with ``position``,
    its 72 h position error; the file's physical tolerances decide too.

    Parameters
    ----------
    obj : the Scheme whose own claims these are, or the JointSchedule of
        fused-data claims (their ``imu`` names the IMU)
    claims : the evaluated claims
    path : file name put into the rows
    imus : one ImuErrors per IMU of a schedule, or one for all
    lat : rad
    position : also compute the 72 h position error (a propagation per claim)
    subject_prefix : put in front of each row's subject (a schedule's member schemes)
    """
    canc = obj.cancels
    period = obj.period
    out = []
    for c in claims:
        info = modulation.term_info(c.term)
        k = c.imu if c.imu is not None else 0
        imu = imus[k] if len(imus) > 1 else imus[0]
        val = abs(modulation.imu_value(imu, c.term))
        eq = float(np.linalg.norm(np.asarray(c.integral)[list(c.components)])) * val / period
        eq_tol = canc.drift_tolerance if info.sensor == "gyro" else canc.accel_tolerance
        pos = None
        if position and val > 0:
            policy = c.scheme.rsplit(" / ", 1)[-1] if c.imu is not None else None
            pos = _position_72h(obj, policy, k, imu, c.term, lat)
        elif position:
            pos = 0.0
        ok = c.passed and (eq_tol is None or eq <= eq_tol) and (
            canc.position_tolerance is None or pos is None or pos <= canc.position_tolerance)
        out.append(GateRow(path, subject_prefix + c.scheme, c.mode, c.claim, c.residual, c.tolerance, ok,
                           sensor=info.sensor, equivalent=eq, equivalent_tolerance=eq_tol, position=pos,
                           position_tolerance=canc.position_tolerance))
    return out


def _claims_with_motion(tl: "Timeline", motion: "Motion", pieces: Sequence[tuple[float, float, float]],
                        terms: Sequence[str], mode: str, lat: float
                        ) -> tuple[dict[str, FloatArray], dict[modulation.InputKey, float]]:
    """Integrals (3,) of ``terms`` and the input magnitudes over weighted
    ``pieces`` (a, b, w) of ``tl`` with the true ``motion``, by quadrature (one
    pass for all terms)."""
    from .modulation.quadrature import quadrature_integrals_and_magnitudes
    total = {t: np.zeros(3) for t in terms}
    absin: dict[modulation.InputKey, float] = {}
    for a, b, w in pieces:
        ints, ab = quadrature_integrals_and_magnitudes(tl, a, b, lat=lat, mode=mode, terms=tuple(terms),
                                                       motion=motion)
        for t in terms:
            total[t] += w * ints[t]
        for key, v in ab.items():
            absin[key] = absin.get(key, 0.0) + w * v
    return total, absin


def with_turntable(rows: Sequence[GateRow], schedule: JointSchedule, sc: "Scenario",
                   imus: Sequence[ImuErrors]) -> list[GateRow]:
    """``rows`` of a scenario's joint ``schedule`` with each claim evaluated
    again on the true mount motion of its turntable errors (adaptive
    quadrature with ``C_bp_true = (I + [eps x]) C_bp``,
    :meth:`rinscov.turntable.TurntableShapes.motion`).  A member scheme's
    claim takes the worst of the IMUs that run it with turntable errors; a
    fused-data claim its own IMU.  The file's drift / acceleration
    tolerances apply to the equivalent with the true motion too.

    Parameters
    ----------
    rows : the claims of the schedule's file, as :func:`check_files` made them
    schedule : the scenario's JointSchedule
    sc : the Scenario with the turntable errors
    imus : one ImuErrors per IMU (or one for all): the values of the equivalent
    """
    from dataclasses import replace as _replace

    from .timeline import Timeline
    canc = schedule.cancels
    sels: dict[str, Selector] = {}
    cache: dict[tuple[int, str | None, str], tuple[dict[str, FloatArray], dict[modulation.InputKey, float]]] = {}
    wanted: dict[tuple[int, str | None, str], list[str]] = {}

    def subjects(r: GateRow) -> tuple[list[int], str | None]:
        parts = r.subject.split(" / ")
        if len(parts) == 3 and parts[1].startswith("IMU "):          # fused data of one IMU under a policy
            k = int(parts[1][4:]) - 1
            return ([k] if sc.turntable_shapes(k) is not None else []), parts[2]
        return [j for j, s in enumerate(schedule.schemes) if s.name == parts[-1]     # a member scheme's claim
                and sc.turntable_shapes(j) is not None], None

    for r in rows:                   # what to integrate, grouped per (IMU, policy, mode): one pass each
        ks, policy = subjects(r)
        for k in ks:
            wanted.setdefault((k, policy, r.mode), []).append(modulation.parse_claim(r.claim)[0])
    for (k, policy, mode), terms in wanted.items():
        sh = sc.turntable_shapes(k)
        assert sh is not None
        if policy is None:
            tl = Timeline(schedule.schemes[k])
            pieces: list[tuple[float, float, float]] = [(0.0, tl.period, 1.0)]
        else:
            sel = sels.setdefault(policy, Selector(schedule, policy))
            tl = sel.timelines[k]
            pieces = [(a, b, float(w[k])) for a, b, w in sel.pieces if w[k] > 0.0]
        cache[(k, policy, mode)] = _claims_with_motion(tl, sh.motion(tl), pieces, list(dict.fromkeys(terms)), mode,
                                                       sc.latitude)
    out = []
    for r in rows:
        ks, policy = subjects(r)
        if not ks:
            out.append(r)
            continue
        term, comps = modulation.parse_claim(r.claim)
        worst = (-1.0, np.zeros(3), 0)
        for k in ks:
            ints, absin = cache[(k, policy, r.mode)]
            res = modulation.residual(ints[term], comps, absin, term)
            if res > worst[0]:
                worst = (res, ints[term], k)
        res, integral, k = worst
        imu = imus[k] if len(imus) > 1 else imus[0]
        eq = float(np.linalg.norm(integral[list(comps)])) * abs(modulation.imu_value(imu, term)) / schedule.period
        tol = canc.drift_tolerance if modulation.term_info(term).sensor == "gyro" else canc.accel_tolerance
        out.append(_replace(r, turntable_residual=res, turntable_equivalent=eq,
                            passed=r.passed and (tol is None or eq <= tol)))
    return out


def check_files(paths: Iterable[str], lat_deg: float = 45.0, imus: Sequence[ImuErrors] | None = None,
                position: bool = True) -> GateReport:
    """Evaluate every file; returns a :class:`GateReport`.

    Parameters
    ----------
    paths : sequence of str
        Scheme or schedule model files whose ``[cancels]`` claims are checked.
    lat_deg : float, deg
        Latitude of the rest-mode check, in degrees (this is the command-line
        value; it is converted to rad here); must lie in [-90, 90].
    imus : sequence of ImuErrors or None
        With IMU values: each claim also in physical units
        (:func:`physical_rows`); one set for every IMU, or one per IMU of a
        schedule.
    position : with ``imus``, also the 72 h position error of each claim
    """
    rep = GateReport(lat=lat_deg * DEG)
    if not (-90.0 <= lat_deg <= 90.0):
        rep.errors.append(("--lat", f"latitude must be within [-90, 90] deg, got {lat_deg}"))
        return rep
    for p in paths:
        try:
            obj = load(p)
            lat_here = rep.lat
            file_imus = imus
            scen = None
            if kind_of(p) == "scenario":
                # a scenario: its scheme or schedule, its IMUs (unless --imu) and its latitude
                sc = scen = cast("Scenario", obj)
                rot = sc.schedule if sc.schedule is not None else sc.scheme
                if rot is None:
                    raise ModelFileError(f"{p}: a strapdown scenario (no scheme) has nothing to cancel")
                obj = rot
                file_imus = list(imus) if imus is not None else list(sc.imus)
                lat_here = sc.latitude
                rep.scenario_files += 1
            n_sets = 0 if file_imus is None else len(file_imus)
            if isinstance(obj, JointSchedule) and n_sets not in (0, 1, len(obj.schemes)):
                raise RinscovError(f"{p}: the schedule has {len(obj.schemes)} IMUs; give one --imu for all or "
                                   f"one per IMU, not {n_sets}", key="--imu")
            if isinstance(obj, Scheme):
                cl = modulation.check_claims(obj, lat=lat_here)
                rows = (physical_rows(obj, cl, p, file_imus, lat_here, position) if file_imus is not None else
                        [GateRow(p, c.scheme, c.mode, c.claim, c.residual, c.tolerance, c.passed) for c in cl])
            elif isinstance(obj, JointSchedule):
                rows = []
                for j, s in enumerate(dict((s.name, s) for s in obj.schemes).values()):
                    cl = modulation.check_claims(s, lat=lat_here)
                    if file_imus is not None:
                        own = file_imus[:1] if len(file_imus) == 1 else [file_imus[j]]
                        rows += physical_rows(s, cl, p, own, lat_here, position, subject_prefix=f"{obj.name} / ")
                    else:
                        rows += [GateRow(p, f"{obj.name} / {c.scheme}", c.mode, c.claim, c.residual,
                                         c.tolerance, c.passed) for c in cl]
                if file_imus is not None:
                    rows += physical_rows(obj, modulation.check_joint_claims(obj, lat_here), p, file_imus,
                                          lat_here, position)
                else:
                    rows += joint_claims(obj, lat_here, path=p)
                if scen is not None and scen.has_turntable:
                    rows = with_turntable(rows, obj, scen, cast(Sequence[ImuErrors], file_imus))
            else:
                raise ModelFileError(f"{p}: 'check' takes scheme, schedule or scenario files, this is a "
                                     f"[{kind_of(p)}] file")
            if not rows:
                rows = []
                rep.errors.append((p, f"{p}: declares nothing to cancel (add a [cancels] table)"))
            rep.rows += rows
        except RinscovError as exc:
            rep.errors.append((p, str(exc)))
    return rep


def _fmt_table(columns: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    w = [max(len(str(c)), *(len(str(r[i])) for r in rows)) if rows else len(str(c))
         for i, c in enumerate(columns)]
    def line(r: Sequence[str]) -> str:
        return "  ".join(str(v).ljust(w[i]) if i < 2 or not _num(v) else str(v).rjust(w[i])
                                   for i, v in enumerate(r))
    return "\n".join([line(columns), "  ".join("-" * x for x in w)] + [line(r) for r in rows])


def _num(v: str) -> bool:
    try:
        float(v)
        return True
    except (TypeError, ValueError):
        return False


def to_text(rep: GateReport) -> str:
    """Human-readable table of a gate report: one line per claim, the file
    errors, and a pass/fail summary.

    Parameters
    ----------
    rep : GateReport
        Result of :func:`check_files`.
    """
    cols = ["scheme or schedule", "mode", "claim: term cancelled", "residual [-]", "tolerance [-]", "result"]
    rows = [[r.subject, r.mode, r.claim, f"{r.residual:.3e}", f"{r.tolerance:.1e}",
             "ok" if r.passed else "FAIL"] for r in rep.rows]
    physical = any(r.equivalent is not None for r in rep.rows)
    if physical:
        cols = cols[:5] + ["left over [deg/h or ug]", "tolerance [deg/h or ug]", "72 h position [m]",
                           "tolerance [m]", "result"]
        rows = []
        for r in rep.rows:
            k = 1.0 / DEG_PER_H if r.sensor == "gyro" else 1.0 / UG
            unit = "deg/h" if r.sensor == "gyro" else "ug"
            rows.append([r.subject, r.mode, r.claim, f"{r.residual:.3e}", f"{r.tolerance:.1e}",
                         f"{(r.equivalent or 0.0) * k:.3e} {unit}",
                         "-" if r.equivalent_tolerance is None else f"{r.equivalent_tolerance * k:.3g} {unit}",
                         "-" if r.position is None else f"{r.position:.3g}",
                         "-" if r.position_tolerance is None else f"{r.position_tolerance:.3g}",
                         "ok" if r.passed else "FAIL"])
    if any(r.turntable_residual is not None for r in rep.rows):
        cols = cols[:-1] + ["with turntable [-]", "left over [deg/h or ug]", "result"]
        for r, row in zip(rep.rows, rows):
            k = 1.0 / DEG_PER_H if r.sensor == "gyro" else 1.0 / UG
            unit = "deg/h" if r.sensor == "gyro" else "ug"
            row[-1:] = (["-", "-"] if r.turntable_residual is None else
                        [f"{r.turntable_residual:.3e}", f"{(r.turntable_equivalent or 0.0) * k:.3e} {unit}"]) + [
                "ok" if r.passed else "FAIL"]
    out = [_fmt_table(cols, rows)] if rows else []
    n_fail = sum(not r.passed for r in rep.rows)
    for _f, msg in rep.errors:
        out.append(f"error: {msg}")
    out.append(f"{len(rep.rows) - n_fail} passed, {n_fail} failed"
               + (f", {len(rep.errors)} file error(s)" if rep.errors else "")
               + f" (latitude {rep.lat / DEG:g} deg"
               + ("; scenario files at their own" if rep.scenario_files else "")
               + "; residual = |uncancelled integral| / integral of |input|, dimensionless, printed as computed)")
    if physical:
        out.append("left over: the constant error the term leaves over one cycle with the IMU's value (uncancelled "
                   "cycle integral x value / period); 72 h position: the largest horizontal error up to 72 h at rest "
                   "of the linear model with that term alone; '-': no tolerance in the file's [cancels]")
    if any(r.turntable_residual is not None for r in rep.rows):
        out.append("with turntable: the same claim on the true mount motion of the scenario's [turntable] errors "
                   "(adaptive quadrature); a member scheme's claim takes the worst IMU that runs it")
    return "\n".join(out)


def to_json(rep: GateReport) -> str:
    """JSON of a gate report: ``passed``, ``latitude_deg``, the claims and the
    file errors.

    Parameters
    ----------
    rep : GateReport
        Result of :func:`check_files`.
    """
    return json.dumps({"passed": rep.passed, "latitude_deg": rep.lat / DEG,
                       "claims": [asdict(r) for r in rep.rows],
                       "errors": [{"file": f, "message": m} for f, m in rep.errors]}, indent=1)


def to_junit(rep: GateReport) -> str:
    """JUnit XML: one test suite per file, one test case per claim.

    Parameters
    ----------
    rep : GateReport
        Result of :func:`check_files`.
    """
    files = list(dict.fromkeys([r.file for r in rep.rows] + [f for f, _ in rep.errors]))
    out = ['<?xml version="1.0" encoding="UTF-8"?>', "<testsuites name=\"rinscov check\">"]
    for f in files:
        rows = [r for r in rep.rows if r.file == f]
        errs = [m for g, m in rep.errors if g == f]
        n_fail = sum(not r.passed for r in rows)
        out.append(f"  <testsuite name={quoteattr(f)} tests=\"{len(rows) + len(errs)}\" "
                   f"failures=\"{n_fail}\" errors=\"{len(errs)}\">")
        for r in rows:
            name = quoteattr(f"{r.subject}: {r.mode}: {r.claim}")
            out.append(f"    <testcase classname={quoteattr(r.subject)} name={name}>")
            if not r.passed:
                out.append(f"      <failure message={quoteattr(f'residual {r.residual:.3e} > {r.tolerance:.1e}')}/>")
            out.append("    </testcase>")
        for m in errs:
            out.append(f"    <testcase classname=\"file\" name={quoteattr(f)}>"
                       f"<error message={quoteattr(m)}/></testcase>")
        out.append("  </testsuite>")
    out.append("</testsuites>")
    return "\n".join(out) + "\n"


# ------------------------------------------------------------- integrals
def _vec(v: Iterable[float]) -> str:
    return "[" + ", ".join(f"{x: .4e}" for x in v) + "]"


_INTEGRAL_GROUPS = {
    "bias": ("bias terms: the bias's cycle integral, s (rad per rad/s of gyro bias, m/s per m/s^2 of "
             "accelerometer bias)", "[s]", "unmodulated fraction, up (z integral / period) [-]", None,
             "[rad (gyro) or m/s (accel)]"),
    "gyro": ("gyro scale factor, asymmetry and misalignment terms: rad per unit error", "[rad]",
             "up drift (z integral / period) [rad/s]", "up drift [deg/h]", "[rad]"),
    "accel": ("accelerometer scale factor, asymmetry and misalignment terms: m/s per unit error", "[m/s]",
              "up drift (z integral / period) [m/s^2]", None, "[m/s]"),
}
INTEGRAL_MODES_LINE = (
    "mode: rest = Earth rate and gravity plus the mount's rotation, as sensed at rest (eq. 8); earth = Earth "
    "rate and gravity only (eq. 14); coupling = the mount's rotation rate only (eq. 15; none for "
    "accelerometers); rows: sensor_kind_axis, mis_ij = input j into sensor i")
"""The line under the table of ``rinscov integrals`` that explains its modes and rows."""


def _integral_block(group: str, rows: Sequence[tuple[str, str, FloatArray, float, float | None,
                                                      FloatArray | None]], with_imu: bool,
                    period: float = 1.0) -> list[str]:
    """The lines of one unit group of the integrals table: headers in words
    with units, round-off printed as 0 (scale per column: the group's
    largest magnitude, :mod:`rinscov.display`)."""
    from .display import round_off, text_table
    title, unit, up_head, dh_head, imu_unit = _INTEGRAL_GROUPS[group]
    s_int = max(float(np.max(np.abs(r[2]))) for r in rows)
    ints = [round_off(r[2], s_int) for r in rows]
    ratio = [r[3] / float(r[2][2]) if r[2][2] != 0.0 else 0.0 for r in rows]        # 1 / period
    ups = [float(I[2]) * q for I, q in zip(ints, ratio)]              # from the printed z integral
    headers = ["error term", "mode", f"cycle integral [x, y, z] {unit}", up_head]
    if dh_head is not None:
        headers.append(dh_head)
    if with_imu:
        headers.append(f"with the IMU's value [x, y, z] {imu_unit}")
        headers.append("as a constant error over the cycle [x, y, z] [deg/h (gyro) or ug (accel)]")
        s_imu = {sensor: max((float(np.max(np.abs(cast(FloatArray, r[5])))) for r in rows
                              if r[0].startswith(sensor)), default=0.0) for sensor in modulation.SENSORS}
    cells = []
    for i, (term, m, _, _, up_dh, E) in enumerate(rows):
        row = [term, m, _vec(ints[i]), f"{ups[i] + 0.0:.4e}"]
        if dh_head is not None:
            dh = 0.0 if up_dh is None or ups[i] == 0.0 else up_dh
            row.append(f"{dh + 0.0:.4e}")
        if with_imu:
            Er = round_off(cast(FloatArray, E), s_imu[term.split("_")[0]])
            row.append(_vec(Er))
            k = 1.0 / DEG_PER_H if term.startswith("gyro") else 1.0 / UG
            row.append(_vec(np.asarray(Er) / period * k))
        cells.append(row)
    return [title] + text_table(headers, cells, left=2, width=20)


def _higher_block(name: str, scheme: Scheme, sel: Selector | None, k: int | None, lat: float,
                  imu: ImuErrors | None, records: list[dict[str, object]]) -> list[str]:
    """Lines (and JSON records) of the g-sensitive and K2 terms' cycle
    integrals at rest, per unit error and, with an IMU, as the constant error
    they leave (deg/h or ug)."""
    from .display import round_off, text_table
    from .modulation.higher import HIGHER_TERMS, higher_integrals
    T = scheme.period
    if sel is None:
        ints = higher_integrals(scheme, lat=lat)
    else:
        tl = sel.timelines[cast(int, k)]
        ints = {t: np.zeros(3) for t in HIGHER_TERMS}
        for a, b, w in sel.pieces:
            if w[cast(int, k)] > 0.0:
                part = higher_integrals(tl, a, b, lat=lat)
                for t in ints:
                    ints[t] = ints[t] + float(w[cast(int, k)]) * part[t]
    rows = []
    scale = {s: max(float(np.max(np.abs(I))) for t, I in ints.items() if t.startswith(s)) for s in ("gyro", "accel")}
    for t, I in ints.items():
        gyro = t.startswith("gyro")
        I = np.asarray(round_off(I, scale["gyro" if gyro else "accel"]))      # round-off printed as 0
        rec: dict[str, object] = {"subject": name, "term": t, "mode": "rest", "integral": [float(x) for x in I]}
        row = [t, _vec(I)]
        if imu is not None:
            i, j = "xyz".index(t[-2] if gyro else t[-1]), "xyz".index(t[-1])
            v = float(imu.gyro.g_sensitivity[i, j]) if gyro else float(imu.accel.k2[i])
            E = np.asarray(I) * v / T
            rec["constant_error"] = [float(x) for x in E]
            rec["constant_error_unit"] = "rad/s" if gyro else "m/s^2"
            row.append(_vec(E / (DEG_PER_H if gyro else UG)))
        records.append(rec)
        rows.append(row)
    head = ["error term", "cycle integral [x, y, z] (gyro_g: m/s per unit G -> rad; accel_k2: m^2/s^3 per unit k2)"]
    if imu is not None:
        head.append("as a constant error over the cycle [x, y, z] [deg/h (gyro) or ug (accel)]")
    return ["", "g-sensitive gyro bias and accelerometer second order, at rest (modulated like accelerometer "
            "misalignment / scale and like f^2)"] + text_table(head, rows, left=2, width=20)


def integrals_report(path: str, lat_deg: float = 45.0, symbolic: bool = False, as_json: bool = False,
                     policy: str | None = None, imu_file: str | None = None, mode: str = "all",
                     higher: bool = False) -> str:
    """Text or JSON of the per-term cycle integrals of a scheme or schedule.

    Parameters
    ----------
    path : str
        A scheme or schedule model file.
    lat_deg : float, deg
        Latitude of the vehicle at rest, in degrees (converted to rad here).
    symbolic : bool
        Print the exact sympy integrals (:mod:`rinscov.symbolic`) instead of
        numbers.
    as_json : bool
        Return JSON records instead of a text table (numeric report only).
    policy : str or None
        Fusion policy for a schedule, as in :class:`rinscov.fusion.Selector`
        (None: ``paper``); a single scheme takes none.
    imu_file : str or None
        An ``[imu]`` file; when given, each integral is also multiplied by that
        IMU's error value.
    mode : {"all", "rest", "earth", "coupling"}
        Input mode(s) of :func:`rinscov.modulation.term_integrals`.
    higher : bool
        Also the g-sensitive and K2 terms (:mod:`rinscov.modulation.higher`;
        rest mode: they need the specific force).
    """
    obj = load(path)
    lat = lat_deg * DEG
    modes = modulation.MODES if mode == "all" else (mode,)
    imu = None
    if imu_file:
        data = read_toml(imu_file)
        if kind_of_data(data, imu_file) != "imu":
            raise RinscovError(f"expected an [imu] file, {imu_file} is a [{kind_of_data(data, imu_file)}] file",
                               key="--imu")
        imu = load_imu(imu_file, data)
    subjects: list[tuple[str, Scheme, Selector | None, int | None]]     # (name, scheme, selector, IMU index)
    if isinstance(obj, Scheme):
        if policy is not None:
            raise RinscovError(f"a fusion policy applies only to a joint schedule; {path} is a single scheme",
                               key="--policy")
        subjects = [(obj.name, obj, None, None)]
    elif isinstance(obj, JointSchedule):
        policy = "paper" if policy is None else policy
        if policy not in policy_names(obj):
            raise RinscovError(f"unknown fusion policy {policy!r}; {path} accepts "
                               f"{', '.join(policy_names(obj))}", key="--policy")
        selector = Selector(obj, policy)
        subjects = [(f"{obj.name} / IMU {k + 1} / policy {policy}", obj.schemes[k], selector, k)
                    for k in range(selector.n_imu)]
    else:
        raise ModelFileError(f"{path}: 'integrals' takes scheme or schedule files, this is a "
                             f"[{kind_of(path)}] file")
    if symbolic:
        from . import symbolic as sym
        out = []
        for name, scheme, sel, k in subjects:
            out.append(f"{name}: symbolic cycle integrals (bias terms: int C_bp dt; "
                       "gyro scale/asymmetry/misalignment: rotation coupling, eq. 15)")
            if sel is None:
                table = sym.symbolic_table(scheme)
            else:
                B = sym.weighted_bias_matrix(sel, cast(int, k))       # an IMU index comes with a selector
                table = {t: sym.sp.simplify(B[:, modulation.term_info(t).axis] * sym.error_symbol(t))
                         for t in modulation.TERMS if "_bias_" in t}
                out.append("  (fused data: only stopped-IMU data is used, so every coupling integral is 0)")
            for term, expr in table.items():
                out.append(f"  {term:16s} {list(expr)}")
        return "\n".join(out)
    records, text = [], []
    for name, scheme, sel, k in subjects:
        T = scheme.period
        text.append(f"{name}: period {T:.6g} s, latitude {lat_deg:g} deg, integrals over one cycle in the "
                    "b frame, per unit error")
        groups: dict[str, list[tuple[str, str, FloatArray, float, float | None, FloatArray | None]]] = {
            g: [] for g in _INTEGRAL_GROUPS}
        for m in modes:
            if sel is None:
                ints = modulation.term_integrals(scheme, lat=lat, mode=m)
            else:
                ints = modulation.weighted_term_integrals(sel, cast(int, k), lat=lat, mode=m)
            for term, I in ints.items():
                info = modulation.term_info(term)
                if (info.kind == "bias" and m != "rest") or (info.sensor == "accel" and m == "coupling"):
                    continue
                up = float(I[2]) / T
                up_dh = None if info.sensor == "accel" else (up if info.kind == "bias" else up / DEG_PER_H)
                rec = {"subject": name, "term": term, "mode": m, "integral": [float(x) for x in I],
                       "drift_up": up, "drift_up_deg_h": up_dh}
                E = None
                if imu is not None:
                    E = np.asarray(I) * modulation.imu_value(imu, term)
                    rec["with_imu_value"] = [float(x) for x in E]
                    rec["constant_error"] = [float(x) / T for x in E]
                    rec["constant_error_unit"] = "rad/s" if info.sensor == "gyro" else "m/s^2"
                records.append(rec)
                group = "bias" if info.kind == "bias" else info.sensor
                groups[group].append((term, m, np.asarray(I, dtype=float), up, up_dh, E))
        for g, rows in groups.items():
            if rows:
                text.append("")
                text += _integral_block(g, rows, imu is not None, T)
        if higher:
            text += _higher_block(name, scheme, sel, k, lat, imu, records)
        text.append("")
        text.append(INTEGRAL_MODES_LINE)
    if as_json:
        return json.dumps({"file": path, "latitude_deg": lat_deg, "rows": records}, indent=1)
    return "\n".join(text)
