"""Hostile input: every bad file, file kind or command-line option ends in
exit status 2 and one line on stderr, ``rinscov: error: ...``, naming the
file and key (or the option) and saying what was expected; never a
traceback, never a hang, never a silently wrong result.

File contents go through ``rinscov validate FILE`` (every load-time check,
including the work-size estimate of a scenario); runs that would be too
large are refused before any work starts with a message that contains
``estimate`` and names ``--allow-large``.  Cases that may hang or exhaust
memory run in a subprocess with a timeout and an address-space cap
(``hostile_cases.run_sub``); the rest call ``rinscov.cli.main`` in-process
under an alarm.
"""
import glob
import os
import re
import stat
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import MODELS, model
from hostile_cases import (
    DELETE,
    EXPECTED,
    FileCase,
    check_ok_or_refused,
    check_refused,
    describe,
    edits,
    load_model,
    model_path,
    run_main,
    run_sub,
    setk,
    toml_dumps,
)

P = "scenarios/paper_joint.toml"
S = "scenarios/sailing_6pos_imu1.toml"
F = "scenarios/paper_joint_fixes.toml"
I1 = "imu/paper_imu1.toml"
X = "schemes/six_position.toml"
J = "schemes/joint_six_position.toml"
E = "schemes/eight_position.toml"
L = "aids/em_log.toml"
DV = "aids/dvl.toml"

SIX = model("schemes", "six_position.toml")
JOINT = model("schemes", "joint_six_position.toml")
PJ = model("scenarios", "paper_joint.toml")
FIXES = model("scenarios", "paper_joint_fixes.toml")
IMU1 = model("imu", "paper_imu1.toml")
IMU2 = model("imu", "paper_imu2.toml")
EM_LOG = model("aids", "em_log.toml")
DVL = model("aids", "dvl.toml")

ESTIMATE = (r"\bestimate", r"--allow-large")
NO_FILE = (r"no such file|not found|does not exist|missing",)
NO_DIR = ((r"no such (file or )?director|does not exist|not found|missing|not writable|read-only"
           r"|permission denied|cannot (write|create)"),)

BEFORE_THE_RUN = 5.0      # s: a refusal before any work (a 72 h simulate of paper_joint takes longer)

ALL_MODELS = sorted(glob.glob(os.path.join(MODELS, "*", "*.toml")))


def _ids(cases):
    return [c.id for c in cases]


def _run(sub, argv, capsys):
    return run_sub(argv) if sub else run_main(argv, capsys)


def _validate_refuses(case, tmp_path, capsys):
    path = case.build(tmp_path)
    o = _run(case.sub, ["validate", path], capsys)
    check_refused(o, path=path, key=case.key, want=case.want)


# ============================================================ file kinds
def _write(ctx, name, data, mode="w"):
    p = os.path.join(str(ctx.tmp), name)
    with open(p, mode, **({} if "b" in mode else {"encoding": "utf-8"})) as fh:
        fh.write(data)
    return p


def _fifo(ctx):
    p = os.path.join(str(ctx.tmp), "fifo.toml")
    os.mkfifo(p)
    return p


def _directory(ctx):
    p = os.path.join(str(ctx.tmp), "dir.toml")
    os.mkdir(p)
    return p


def _sparse(ctx):
    p = os.path.join(str(ctx.tmp), "huge.toml")
    with open(p, "wb") as fh:
        fh.truncate(4 * 2**30)          # 4 GiB of zeros, sparse on disk
    return p


def _text(rel):
    with open(model_path(rel), encoding="utf-8") as fh:
        return fh.read()


def _large_valid(ctx):
    text = _text(I1)
    pad = ("# " + "x" * 1000 + "\n") * (16 * 1024)   # 16 MB of comment lines
    return _write(ctx, "large.toml", text + pad)


def _two_tables(ctx):
    return _write(ctx, "two.toml", _text(I1) + "\n" + _text(X))


SIZE = (r"large|size|bytes|\d\s*[kMG]i?B", EXPECTED)

FILE_KINDS = [
    FileCase("binary", raw=lambda c: _write(c, "binary.toml", bytes(range(256)) * 16, "wb")),
    FileCase("dev-zero", raw=lambda c: "/dev/zero", sub=True),
    FileCase("fifo", raw=_fifo, sub=True),
    FileCase("directory", raw=_directory),
    FileCase("non-utf8", raw=lambda c: _write(c, "latin1.toml", b'[imu]\nname = "caf\xe9"\n', "wb")),
    FileCase("empty", raw=lambda c: _write(c, "empty.toml", "")),
    FileCase("deep-array", raw=lambda c: _write(c, "deep.toml", "a = " + "[" * 20000 + "]" * 20000 + "\n"),
             sub=True),
    FileCase("huge-sparse", raw=_sparse, want=SIZE, sub=True),
    FileCase("large-valid", raw=_large_valid, want=SIZE),
    FileCase("no-top-table", raw=lambda c: _write(c, "none.toml", "x = 1\n[foo]\ny = 2\n"),
             want=(r"\[imu\]", r"\[scenario\]", EXPECTED)),
    FileCase("two-top-tables", raw=_two_tables, want=(r"\[imu\]", r"\[scheme\]", EXPECTED)),
]


@pytest.mark.parametrize("case", FILE_KINDS, ids=_ids(FILE_KINDS))
def test_validate_refuses_bad_file_kinds(case, tmp_path, capsys):
    _validate_refuses(case, tmp_path, capsys)


# ============================================================ quantities
def _duration(value, **kw):
    return FileCase(kw.pop("id"), P, setk("scenario.duration", value), key="scenario.duration", **kw)


QUANTITIES = [
    _duration("2**2**2**2**2 s", id="pow-overflow"),
    _duration("10**10**10 s", id="pow-hang", sub=True),
    _duration("1e400 s", id="1e400"),
    _duration("nan s", id="nan"),
    _duration("inf h", id="inf"),
    _duration("-inf s", id="minus-inf"),
    _duration(["72 h"], id="list"),
    _duration({"value": "72 h"}, id="table"),
    _duration(True, id="bool"),
    _duration(72, id="int-no-unit"),
    _duration(72.5, id="float-no-unit"),
    _duration("", id="empty-string"),
    _duration("72", id="string-no-unit"),
    _duration("72 parsec", id="length-for-time"),
    _duration("72 blorp", id="unknown-unit"),
    _duration("72 h h h (", id="garbage"),
    FileCase("arw-as-rate", I1, setk("gyro.arw", "0.0005 deg/h"), key="gyro.arw",
             want=(r"sqrt|\*\*\s*0\.5|1/2", EXPECTED)),
    FileCase("rate-as-arw", I1, setk("gyro.bias", "0.001 deg/sqrt(h)"), key="gyro.bias",
             want=(r"deg/h|rate", EXPECTED)),
    FileCase("arcsec-as-ppm", I1, setk("gyro.scale", "2 arcsec"), key="gyro.scale",
             want=(r"ppm|ratio|dimensionless", EXPECTED)),
    FileCase("ppm-as-angle", I1, setk("gyro.misalignment", "3 ppm"), key="gyro.misalignment"),
    FileCase("rate-as-accel", I1, setk("accel.bias", "10 deg/h"), key="accel.bias"),
    FileCase("accel-as-vrw", I1, setk("accel.vrw", "3 ug"), key="accel.vrw"),
    FileCase("vector-of-2", I1, setk("gyro.bias", ["1 deg/h", "1 deg/h"]), key="gyro.bias"),
    FileCase("matrix-2x2", I1, setk("gyro.misalignment", [["0", "1 arcsec"], ["1 arcsec", "0"]]),
             key="gyro.misalignment"),
    FileCase("latitude-in-metres", P, setk("scenario.latitude", "30 m"), key="scenario.latitude"),
    FileCase("bias-nan", I1, setk("gyro.bias", ["nan deg/h", "0 deg/h", "0 deg/h"]), key="gyro.bias"),
]


@pytest.mark.parametrize("case", QUANTITIES, ids=_ids(QUANTITIES))
def test_validate_refuses_bad_quantities(case, tmp_path, capsys):
    _validate_refuses(case, tmp_path, capsys)


# ============================================================ physical bounds
def _sc(cid, key, value, base=P, **kw):
    return FileCase(cid, base, setk(key, value), key=key, **kw)


BOUNDS = [
    _sc("height-minus-1e7", "scenario.height", "-1e7 m"),
    _sc("height-1e9", "scenario.height", "1e9 m"),
    _sc("latitude-91", "scenario.latitude", "91 deg"),
    _sc("latitude-minus-91", "scenario.latitude", "-91 deg"),
    _sc("pitch-95", "vehicle.pitch", "95 deg", base=S),
    _sc("roll-95", "vehicle.roll", "95 deg", base=S),
    _sc("pitch-amplitude-95", "vehicle.pitch_amplitude", "95 deg", base=S),
    _sc("speed-negative", "vehicle.speed", "-1 kn", base=S),
    _sc("yaw-period-negative", "vehicle.yaw_period", "-20 s", base=S),
    _sc("pitch-period-zero", "vehicle.pitch_period", "0 s", base=S),
    FileCase("time-constant-negative", S, setk("vertical", {"mode": "damped", "time_constant": "-100 s"}),
             key="vertical.time_constant"),
    FileCase("damping-negative", S, setk("vertical", {"mode": "damped", "damping": -0.5}), key="vertical.damping"),
    FileCase("vertical-mode-unknown", S, setk("vertical.mode", "sideways"), key="vertical.mode",
             want=(r"fixed", r"free", r"damped")),
    FileCase("vertical-order-4", S, setk("vertical", {"mode": "damped", "order": 4}), key="vertical.order",
             want=(r"2 or 3",)),
    FileCase("vertical-order-float", S, setk("vertical", {"mode": "damped", "order": 3.0}), key="vertical.order",
             want=(r"integer 2 or 3",)),
    FileCase("vertical-order-string", S, setk("vertical", {"mode": "damped", "order": "3"}), key="vertical.order"),
    FileCase("vertical-order-fixed", S, setk("vertical", {"mode": "fixed", "order": 3}), key="vertical.order",
             want=(r"damped",)),
    FileCase("vertical-order-without-mode", S, setk("vertical", {"order": 3}), key="vertical.order",
             want=(r"'fixed'", r"damped")),
    FileCase("vertical-order-free", S, setk("vertical", {"mode": "free", "order": 2}), key="vertical.order",
             want=(r"'free'",)),
    FileCase("correlation-time-negative", I1,
             edits(setk("gyro.bias_instability", "0.001 deg/h"), setk("gyro.correlation_time", "-1 h")),
             key="gyro.correlation_time"),
    _sc("step-zero", "scenario.step", "0 s"),
    _sc("step-negative", "scenario.step", "-1 s"),
    FileCase("step-exceeds-duration", P, edits(setk("scenario.step", "2 h"), setk("scenario.duration", "1 h")),
             key="scenario.step"),
    _sc("output-step-zero", "scenario.output_step", "0 s"),
    _sc("output-step-negative", "scenario.output_step", "-60 s"),
    _sc("budget-time-negative", "scenario.budget_times", ["1 h", "-1 h"]),
    _sc("budget-times-empty", "scenario.budget_times", []),
    _sc("fix-interval-negative", "aiding.position.interval", "-12 h", base=F),
    _sc("fix-sigma-negative", "aiding.position.sigma", "-10 m", base=F),
    _sc("fix-start-zero", "aiding.position.start", "0 s", base=F),
    FileCase("fix-end-before-start", F, edits(setk("aiding.position.start", "12 h"),
                                              setk("aiding.position.end", "1 h")), key="aiding.position.end"),
    _sc("initial-attitude-nan", "initial.attitude", "nan arcsec"),
]


@pytest.mark.parametrize("case", BOUNDS, ids=_ids(BOUNDS))
def test_validate_refuses_physically_impossible_values(case, tmp_path, capsys):
    _validate_refuses(case, tmp_path, capsys)


# ============================================================ work size
SIZES = [
    FileCase("step-1e-9", P, setk("scenario.step", "1e-9 s"), want=ESTIMATE, commands=(("propagate", "--quiet"),)),
    FileCase("fix-interval-1e-6", F, setk("aiding.position.interval", "1e-6 s"), want=ESTIMATE,
             commands=(("kalman", "--quiet"),)),
    FileCase("duration-1e6-h", P, setk("scenario.duration", "1e6 h"), want=ESTIMATE,
             commands=(("propagate", "--quiet"), ("simulate", "--quiet"))),
    FileCase("output-step-1e-3", P, setk("scenario.output_step", "1e-3 s"), want=ESTIMATE,
             commands=(("propagate", "--quiet"),)),
]


@pytest.mark.parametrize("case", SIZES, ids=_ids(SIZES))
def test_validate_refuses_runs_too_large_by_estimate(case, tmp_path, capsys):
    path = case.build(tmp_path)
    check_refused(run_main(["validate", path], capsys), path=path, want=case.want)


SIZE_RUNS = [(c, cmd) for c in SIZES for cmd in c.commands]


@pytest.mark.parametrize("case,cmd", SIZE_RUNS, ids=[f"{c.id}-{cmd[0]}" for c, cmd in SIZE_RUNS])
def test_runs_too_large_are_refused_before_any_work(case, cmd, tmp_path):
    path = case.build(tmp_path)
    o = run_sub([cmd[0], path, *cmd[1:]])
    check_refused(o, path=path, want=case.want)


# ============================================================ one message at load for every command
_PITCH = FileCase("pitch-95-1h", S, edits(setk("vehicle.pitch", "95 deg"), setk("scenario.duration", "1 h")),
                  key="vehicle.pitch")
_HEIGHT = FileCase("height-minus-1e7-2h", P, edits(setk("scenario.height", "-1e7 m"),
                                                   setk("scenario.duration", "2 h")), key="scenario.height")
_HEIGHT_UP = FileCase("height-1e9-2h", P, edits(setk("scenario.height", "1e9 m"),
                                                setk("scenario.duration", "2 h")), key="scenario.height")


_EXTERNAL_NO_LOG = FileCase("external-without-log-1h", S, edits(setk("navigation", {"horizontal": "external"}),
                                                               setk("scenario.duration", "1 h")),
                            key="navigation.horizontal")


@pytest.mark.parametrize("case", [_PITCH, _HEIGHT, _HEIGHT_UP, _EXTERNAL_NO_LOG], ids=lambda c: c.id)
def test_every_command_refuses_at_load_with_the_same_message(case, tmp_path, capsys):
    """pitch 95 deg: propagate accepted it while simulate refused it; height
    -1e7 m: propagate printed 1e200 m / NaN with exit 0.  validate,
    propagate and simulate must all refuse the file, with one message."""
    path = case.build(tmp_path)
    runs = {"validate": run_main(["validate", path], capsys)}
    for cmd in ("propagate", "simulate"):
        runs[cmd] = run_sub([cmd, path, "--quiet"])
    lines, problems = {}, []
    for cmd, o in runs.items():
        try:
            lines[cmd] = check_refused(o, path=path, key=case.key)
        except AssertionError as exc:
            problems.append(f"{cmd}: {exc}")
    assert not problems, " || ".join(problems)
    assert len(set(lines.values())) == 1, f"different messages: {lines}"


# ============================================================ bad aiding settings, every command
_F24 = setk("scenario.duration", "24 h")
AIDING_BAD = [
    FileCase("fix-sigma-zero", F, edits(_F24, setk("aiding.position.sigma", "0 m")), key="aiding.position.sigma"),
    FileCase("fix-interval-past-the-run", F, edits(_F24, setk("aiding.position.interval", "30 h")),
             key="aiding.position.interval"),
    FileCase("outage-past-the-run", F, edits(_F24, setk("aiding.position.outages", [["20 h", "30 h"]])),
             key="aiding.position.outages[0]"),
    FileCase("outage-reversed", F, edits(_F24, setk("aiding.position.outages", [["10 h", "5 h"]])),
             key="aiding.position.outages[0]"),
    FileCase("gate-one", F, edits(_F24, setk("aiding.gate", 1.0)), key="aiding.gate"),
    FileCase("zero-velocity-under-way", F, edits(_F24, setk("vehicle", {"speed": "10 kn"}),
                                                 setk("aiding.zero_velocity",
                                                      {"sigma": "0.01 m/s", "interval": "10 s"})),
             key="aiding.zero_velocity"),
]


@pytest.mark.parametrize("case", AIDING_BAD, ids=_ids(AIDING_BAD))
def test_every_command_that_reads_the_aiding_refuses_it(case, tmp_path, capsys):
    """A bad [aiding] setting: validate, kalman, simulate (which runs the real
    filter), propagate and report all exit 2 with one message naming the file and key."""
    path = case.build(tmp_path)
    lines, problems = {}, []
    for argv in (["validate", path], ["kalman", path, "--quiet"], ["simulate", path, "--quiet", "--rate", "2"],
                 ["propagate", path, "--quiet"], ["report", path, "--out", str(tmp_path / "r")]):
        try:
            lines[argv[0]] = check_refused(run_main(argv, capsys), path=path, key=case.key)
        except AssertionError as exc:
            problems.append(f"{argv[0]}: {exc}")
    assert not problems, " || ".join(problems)
    assert len(set(lines.values())) == 1, f"different messages: {lines}"


# ============================================================ structure
def _self(ctx):
    return ctx.path


def _two_table_schedule(ctx):
    """The joint schedule with a second fusion table, "quarter-split"."""
    d = load_model(J)
    d["table"].append(dict(d["table"][0], name="quarter-split"))
    return ctx.write("joint_two_tables.toml", d)


STRUCTURE = [
    FileCase("rows-int", J, setk("table.0.rows", 5), key="table[1].rows"),
    FileCase("row-2-entries", J, setk("table.0.rows.0", [2, "0 s"]), key="table[1].rows[1]"),
    FileCase("row-bool-imu", J, setk("table.0.rows.0", [True, "0 s", "60 s"]), key="table[1].rows[1]"),
    FileCase("row-bare-numbers", J, setk("table.0.rows.0", [2, 0, 60]), key="table[1].rows[1]"),
    FileCase("row-string", J, setk("table.0.rows.0", "2, 0 s, 60 s"), key="table[1].rows[1]"),
    FileCase("row-imu-3", J, setk("table.0.rows.0", [3, "0 s", "60 s"]), key="table[1].rows[1]"),
    FileCase("row-end-before-start", J, setk("table.0.rows.0", [2, "60 s", "0 s"]), key="table[1].rows[1]"),
    FileCase("table-not-a-list", J, setk("table", 5), key="table"),
    FileCase("lag-angle", J, setk("member.1.lag", "60 deg"), key="member[2].lag"),
    FileCase("lag-bare-number", J, setk("member.0.lag", 60), key="member[1].lag"),
    FileCase("lag-nan", J, setk("member.1.lag", "nan s"), key="member[2].lag"),
    FileCase("member-int", J, setk("member", 5), key="member"),
    FileCase("member-scheme-is-imu", J, setk("member.0.scheme", IMU1), key="member[1].scheme",
             want=(r"\[scheme\]", EXPECTED)),
    FileCase("member-scheme-is-itself", J, setk("member.0.scheme", _self), key="member[1].scheme"),
    FileCase("member-scheme-missing", J, setk("member.0.scheme", "/nonexistent/six.toml"), key="member[1].scheme",
             want=NO_FILE),
    FileCase("member-scheme-int", J, setk("member.0.scheme", 6), key="member[1].scheme"),
    FileCase("psins-3-entries", E, setk("scheme.psins_rows.0", [3, 90, 30]), key="psins_rows"),
    FileCase("psins-string-angle", E, setk("scheme.psins_rows.0", [3, "90 deg", 30, 60]), key="psins_rows"),
    FileCase("psins-int", E, setk("scheme.psins_rows", 5), key="psins_rows"),
    FileCase("psins-axis-4", E, setk("scheme.psins_rows.0", [4, 90, 30, 60]), key="psins_rows"),
    FileCase("psins-zero-rotation-time", E, setk("scheme.psins_rows.0", [3, 90, 0, 60]), key="psins_rows"),
    FileCase("psins-nan-angle", E, setk("scheme.psins_rows.0", [3, float("nan"), 30, 60]), key="psins_rows"),
    FileCase("psins-row-bool", E, setk("scheme.psins_rows.0", [True, 90, 30, 60]), key="psins_rows"),
    FileCase("segment-zero-rate", X, setk("segment.0.rate", "0 deg/s"), key="segment[1].rate"),
    FileCase("segment-zero-accel", X, setk("segment.0.accel", "0 deg/s**2"), key="segment[1].accel"),
    FileCase("segment-axis-w", X, setk("segment.0.rotate", "w"), key="segment[1].rotate"),
    FileCase("segment-rotate-and-stop", X, setk("segment.0.stop", "60 s"), key="segment[1]"),
    FileCase("segment-stop-nan", X, setk("segment.1.stop", "nan s"), key="segment[2].stop"),
    FileCase("segment-zero-angle", X, setk("segment.2.angle", "0 deg"), key="segment[3].angle"),
    FileCase("segment-angle-metres", X, setk("segment.0.angle", "90 m"), key="segment[1].angle"),
    FileCase("segment-frame-q", X, setk("segment.0.frame", "q"), key="segment[1].frame"),
    FileCase("segment-string", X, setk("segment", "abc"), key="segment"),
    FileCase("segment-int", X, setk("segment.0", 5), key="segment[1]"),
    FileCase("closed-string", X, setk("scheme.closed", "yes"), key="scheme.closed"),
    FileCase("tolerance-negative", X, setk("cancels.tolerance", -1), key="cancels.tolerance"),
    FileCase("claim-unknown", X, setk("cancels.rest", ["gyro_bias_w"]), key="cancels.rest"),
    FileCase("policy-nonsense", P, edits(setk("scenario.schedule", _two_table_schedule),
                                         setk("scenario.policy", "nonsense")), key="scenario.policy",
             want=(r"\bpaper\b", r"\bhold\b", r"\blatest\b", r"quarter-split")),
    FileCase("policy-int", P, setk("scenario.policy", 3), key="scenario.policy"),
    FileCase("policy-without-schedule", S, setk("scenario.policy", "hold"), key="scenario.policy"),
    FileCase("imus-missing-file", P, setk("scenario.imus", ["/nonexistent/imu1.toml", IMU2]), key="scenario.imus",
             want=NO_FILE),
    FileCase("imus-one-for-two-members", P, setk("scenario.imus", [IMU1]), key="scenario.imus"),
    FileCase("imus-empty", P, setk("scenario.imus", []), key="scenario.imus"),
    FileCase("imus-int", P, setk("scenario.imus", 2), key="scenario.imus"),
    FileCase("schedule-is-imu", P, setk("scenario.schedule", IMU1), key="scenario.schedule",
             want=(r"\[schedule\]", EXPECTED)),
    FileCase("schedule-is-itself", P, setk("scenario.schedule", _self), key="scenario.schedule"),
    FileCase("scheme-is-schedule", S, setk("scenario.scheme", JOINT), key="scenario.scheme",
             want=(r"\[scheme\]", EXPECTED)),
    FileCase("imu-is-itself", S, setk("scenario.imu", _self), key="scenario.imu"),
    FileCase("imu-is-dev-zero", S, setk("scenario.imu", "/dev/zero"), key="scenario.imu", sub=True),
    FileCase("imu-is-directory", S, setk("scenario.imu", MODELS), key="scenario.imu"),
    FileCase("imu-int", S, setk("scenario.imu", 5), key="scenario.imu"),
    FileCase("filter-imus-itself", F, setk("aiding.filter", lambda c: {"imus": [c.path, c.path]}),
             key="aiding.filter.imus"),
    FileCase("filter-ignores-unknown", F, setk("aiding.filter", {"ignores": ["everything"]}),
             key="aiding.filter.ignores"),
    FileCase("aiding-position-int", F, setk("aiding.position", 5), key="aiding.position"),
    FileCase("unknown-key", P, setk("scenario.durration", "72 h"), key="durration"),
    FileCase("unknown-table", S, setk("vehicel", {"speed": "10 kn"}), key="vehicel"),
    FileCase("missing-name", P, setk("scenario.name", DELETE), key="name"),
    FileCase("name-int", I1, setk("imu.name", 5), key="imu.name"),
    FileCase("vehicle-int", S, setk("vehicle", 5), key="vehicle"),
]


@pytest.mark.parametrize("case", STRUCTURE, ids=_ids(STRUCTURE))
def test_validate_refuses_bad_structure(case, tmp_path, capsys):
    _validate_refuses(case, tmp_path, capsys)


# ============================================================ velocity logs
LOGS = [
    FileCase("log-noise-as-speed", L, setk("log.noise", "0.05 m/s"), key="log.noise",
             want=(r"sqrt\(Hz\)", r"\[length\] / \[time\] \*\* 0\.5", EXPECTED)),
    FileCase("log-noise-per-sqrt-hour", L, setk("log.noise", "0.05 m/s/sqrt(h)"), key="log.noise"),
    FileCase("log-noise-negative", L, setk("log.noise", "-0.05 m/s/sqrt(Hz)"), key="log.noise"),
    FileCase("log-scale-angle", L, setk("log.scale", "0.5 deg"), key="log.scale",
             want=(r"ratio|ppm|dimensionless", EXPECTED)),
    FileCase("log-scale-as-factor", L, setk("log.scale", "1.005"), key="log.scale"),
    FileCase("log-scale-bool", L, setk("log.scale", True), key="log.scale"),
    FileCase("log-current-as-length", L, setk("log.current_sigma", "0.3 m"), key="log.current_sigma"),
    FileCase("log-current-negative", L, setk("log.current_sigma", "-0.3 kn"), key="log.current_sigma"),
    FileCase("log-current-time-zero", L, setk("log.current_time", "0 s"), key="log.current_time"),
    FileCase("log-current-time-nan", L, setk("log.current_time", "nan h"), key="log.current_time"),
    FileCase("log-bias-accel", L, setk("log.bias", "0.02 m/s**2"), key="log.bias"),
    FileCase("log-bias-bare-number", L, setk("log.bias", 0.02), key="log.bias"),
    FileCase("log-misalignment-10-deg", L, setk("log.misalignment", "10 deg"), key="log.misalignment"),
    FileCase("log-misalignment-of-2", L, setk("log.misalignment", ["0 deg", "0 deg"]), key="log.misalignment"),
    FileCase("log-measures-air", L, setk("log.measures", "air"), key="log.measures", want=(r"water", r"ground")),
    FileCase("log-measures-missing", L, setk("log.measures", DELETE), key="measures"),
    FileCase("log-ground-with-current", DV, setk("log.current_sigma", "0.3 kn"), key="log.current_sigma"),
    FileCase("log-ground-with-current-time", DV, setk("log.current_time", "3 h"), key="log.current_time"),
    FileCase("log-unknown-key", L, setk("log.lever_arm", "1 m"), key="lever_arm"),
    FileCase("log-name-int", L, setk("log.name", 5), key="log.name"),
    FileCase("log-extra-table", L, setk("gyro", {"bias": "1 deg/h"}), key="gyro"),
]


@pytest.mark.parametrize("case", LOGS, ids=_ids(LOGS))
def test_validate_refuses_bad_log_files(case, tmp_path, capsys):
    _validate_refuses(case, tmp_path, capsys)


# ============================================================ damping and aids in scenarios
def _nav(nav, log=True):
    """An edit giving the sailing scenario (24 h) a [navigation] table, and the EM log in [aids.log]."""
    fns = [setk("navigation", nav)]
    if log:
        fns.append(setk("aids", {"log": {"file": EM_LOG}}))
    return edits(*fns)


def _phases(*pairs):
    return {"phases": [{"start": s, "horizontal": m} for s, m in pairs]}


NAVIGATION = [
    FileCase("external-without-log", S, _nav({"horizontal": "external"}, log=False), key="navigation.horizontal",
             want=(r"\[aids\.log\]", EXPECTED)),
    FileCase("external-phase-without-log", S, _nav(_phases(("0 h", "undamped"), ("2 h", "external")), log=False),
             key="navigation.phases[2].horizontal", want=(r"\[aids\.log\]", EXPECTED)),
    FileCase("phase-at-the-end", S, _nav(_phases(("0 h", "undamped"), ("24 h", "internal"))),
             key="navigation.phases[2].start"),
    FileCase("phase-after-the-end", S, _nav(_phases(("0 h", "undamped"), ("2 h", "external"), ("30 h", "internal"))),
             key="navigation.phases[3].start"),
    FileCase("phases-decreasing", S, _nav(_phases(("0 h", "undamped"), ("3 h", "internal"), ("2 h", "undamped"))),
             key="navigation.phases", want=(r"increase",)),
    FileCase("phases-repeated-start", S, _nav(_phases(("0 h", "undamped"), ("0 h", "internal"))),
             key="navigation.phases", want=(r"increase",)),
    FileCase("phases-first-not-zero", S, _nav(_phases(("1 h", "internal"))), key="navigation.phases",
             want=(r"0 s", EXPECTED)),
    FileCase("phase-start-negative", S, _nav(_phases(("-1 h", "internal"))), key="navigation.phases[1].start"),
    FileCase("phase-start-metres", S, _nav(_phases(("0 m", "internal"))), key="navigation.phases[1].start"),
    FileCase("phase-start-nan", S, _nav(_phases(("nan h", "internal"))), key="navigation.phases[1].start"),
    FileCase("phase-mode-unknown", S, _nav(_phases(("0 h", "damped"))), key="navigation.phases[1].horizontal",
             want=(r"undamped", r"internal", r"external")),
    FileCase("phase-mode-int", S, _nav(_phases(("0 h", 1))), key="navigation.phases[1].horizontal"),
    FileCase("phase-unknown-key", S, _nav({"phases": [{"start": "0 h", "horizontal": "internal", "end": "1 h"}]}),
             key="end"),
    FileCase("phases-int", S, _nav({"phases": 5}), key="navigation.phases"),
    FileCase("phases-empty", S, _nav({"phases": []}), key="navigation.phases"),
    FileCase("phase-int", S, _nav({"phases": [5]}), key="navigation.phases[1]"),
    FileCase("phases-and-horizontal", S, _nav({"horizontal": "internal", **_phases(("0 h", "internal"))}),
             key="navigation"),
    FileCase("navigation-without-mode", S, _nav({"internal": {"damping": 0.5}}), key="navigation"),
    FileCase("horizontal-unknown", S, _nav({"horizontal": "sideways"}), key="navigation.horizontal",
             want=(r"undamped", r"internal", r"external")),
    FileCase("lag-time-without-design", S, _nav({"horizontal": "internal", "internal": {"lag_time": "2000 s"}}),
             key="navigation.internal.lag_time", want=(r"largest lag time", EXPECTED)),
    FileCase("unused-lag-time-without-design", S,
             _nav({"horizontal": "external", "internal": {"lag_time": "1 h"}}), key="navigation.internal.lag_time"),
    FileCase("internal-damping-negative", S, _nav({"horizontal": "internal", "internal": {"damping": -0.5}}),
             key="navigation.internal.damping"),
    FileCase("internal-damping-2", S, _nav({"horizontal": "internal", "internal": {"damping": 2}}),
             key="navigation.internal.damping"),
    FileCase("internal-lag-time-bare", S, _nav({"horizontal": "internal", "internal": {"lag_time": 100}}),
             key="navigation.internal.lag_time"),
    FileCase("external-period-metres", S, _nav({"horizontal": "external", "external": {"period": "84.4 m"}}),
             key="navigation.external.period"),
    FileCase("external-period-zero", S, _nav({"horizontal": "external", "external": {"period": "0 min"}}),
             key="navigation.external.period"),
    FileCase("external-damping-inf", S, _nav({"horizontal": "external", "external": {"damping": float("inf")}}),
             key="navigation.external.damping"),
    FileCase("external-unknown-key", S, _nav({"horizontal": "external", "external": {"lag_time": "100 s"}}),
             key="lag_time"),
    FileCase("navigation-unknown-key", S, _nav({"horizontal": "internal", "vertical": "fixed"}), key="vertical"),
    FileCase("navigation-int", S, setk("navigation", 5), key="navigation"),
    FileCase("aids-log-missing-file", S, setk("aids", {"log": {"file": "/nonexistent/log.toml"}}),
             key="aids.log.file", want=NO_FILE),
    FileCase("aids-log-is-imu", S, setk("aids", {"log": {"file": IMU1}}), key="aids.log.file",
             want=(r"\[log\]", EXPECTED)),
    FileCase("aids-log-is-itself", S, setk("aids.log.file", _self), key="aids.log.file"),
    FileCase("aids-log-is-dev-zero", S, setk("aids.log.file", "/dev/zero"), key="aids.log.file", sub=True),
    FileCase("aids-log-is-directory", S, setk("aids.log.file", MODELS), key="aids.log.file"),
    FileCase("aids-log-file-int", S, setk("aids.log.file", 5), key="aids.log.file"),
    FileCase("aids-log-string", S, setk("aids", {"log": EM_LOG}), key="aids.log"),
    FileCase("aids-log-unknown-key", S, setk("aids", {"log": {"file": EM_LOG, "lever_arm": "1 m"}}),
             key="lever_arm"),
    FileCase("aids-unknown", S, setk("aids", {"dvl": {"file": EM_LOG}}), key="dvl"),
    FileCase("aids-empty", S, setk("aids", {}), key="aids"),
]


@pytest.mark.parametrize("case", NAVIGATION, ids=_ids(NAVIGATION))
def test_validate_refuses_bad_damping_and_aids_sections(case, tmp_path, capsys):
    _validate_refuses(case, tmp_path, capsys)


# ============================================================ velocity-log aiding
def _dvl(table, log=DVL):
    """An edit giving the sailing scenario (24 h) [aiding.velocity_log] = table, and [aids.log] = log."""
    fns = [setk("aiding", {"velocity_log": table})]
    if log is not None:
        fns.append(setk("aids", {"log": {"file": log}}))
    return edits(*fns)


VELOCITY_LOG = [
    FileCase("velocity-log-without-log", S, _dvl({"interval": "1 s"}, log=None), key="aiding.velocity_log",
             want=(r"\[aids\.log\]", EXPECTED)),
    FileCase("velocity-log-sigma-negative", S, _dvl({"interval": "1 s", "sigma": "-0.01 m/s"}),
             key="aiding.velocity_log.sigma", want=(r"positive",)),
    FileCase("velocity-log-sigma-zero", S, _dvl({"interval": "1 s", "sigma": "0 m/s"}),
             key="aiding.velocity_log.sigma"),
    FileCase("velocity-log-sigma-metres", S, _dvl({"interval": "1 s", "sigma": "0.01 m"}),
             key="aiding.velocity_log.sigma"),
    FileCase("velocity-log-sigma-density", S, _dvl({"interval": "1 s", "sigma": "0.01 m/s/sqrt(Hz)"}),
             key="aiding.velocity_log.sigma"),
    FileCase("velocity-log-filter-sigma-negative", S, _dvl({"interval": "1 s", "filter_sigma": "-1 cm/s"}),
             key="aiding.velocity_log.filter_sigma"),
    FileCase("velocity-log-interval-beyond-run", S, _dvl({"interval": "25 h"}),
             key="aiding.velocity_log.interval", want=(r"after the end of the run", EXPECTED)),
    FileCase("velocity-log-start-beyond-run", S, _dvl({"interval": "1 s", "start": "30 h"}),
             key="aiding.velocity_log.start", want=(r"after the end of the run", EXPECTED)),
    FileCase("velocity-log-interval-zero", S, _dvl({"interval": "0 s"}), key="aiding.velocity_log.interval"),
    FileCase("velocity-log-interval-missing", S, _dvl({"sigma": "1 cm/s"}), key="aiding.velocity_log",
             want=(r"missing", r"interval")),
    FileCase("velocity-log-unknown-key", S, _dvl({"interval": "1 s", "beams": 4}), key="beams"),
    FileCase("velocity-log-filter-ignores-gyro-log", S,
             edits(_dvl({"interval": "1 s"}), setk("aiding.filter", {"ignores": ["gyro_log"]})),
             key="aiding.filter.ignores"),
    FileCase("velocity-log-1e-6-s", S, _dvl({"interval": "1e-6 s"}), want=ESTIMATE),
]


@pytest.mark.parametrize("case", VELOCITY_LOG, ids=_ids(VELOCITY_LOG))
def test_validate_refuses_bad_velocity_log_aiding(case, tmp_path, capsys):
    _validate_refuses(case, tmp_path, capsys)


def test_kalman_refuses_velocity_log_without_log(tmp_path):
    case = VELOCITY_LOG[0]
    path = case.build(tmp_path)
    check_refused(run_sub(["kalman", path, "--quiet"]), path=path, key=case.key, want=case.want)


def test_validate_accepts_a_damped_scenario_with_a_log(tmp_path, capsys):
    path = FileCase("damped", S, _nav({**_phases(("0 h", "undamped"), ("1 h", "internal"), ("2 h", "external")),
                                       "internal": {"damping": 0.7, "lag_time": "100 s"},
                                       "external": {"damping": 0.5, "period": "84.4 min"}})).build(tmp_path)
    o = run_main(["validate", path], capsys)
    assert o.code == 0 and o.exc is None and "rinscov: error" not in o.err, describe(o)


# ============================================================ validate: the good files, several files
@pytest.mark.parametrize("path", ALL_MODELS, ids=[os.path.relpath(p, MODELS) for p in ALL_MODELS])
def test_validate_accepts_every_model_file(path, capsys):
    o = run_main(["validate", path], capsys)
    assert o.code == 0 and o.exc is None and "rinscov: error" not in o.err, describe(o)


def test_validate_accepts_all_model_files_at_once(capsys):
    o = run_main(["validate", *ALL_MODELS], capsys)
    assert o.code == 0 and o.exc is None and "rinscov: error" not in o.err, describe(o)


def test_validate_names_the_one_bad_file_among_good_ones(tmp_path, capsys):
    bad = FileCase("bad-among-good", P, setk("scenario.height", "-1e7 m")).build(tmp_path)
    o = run_main(["validate", SIX, bad, IMU1], capsys)
    line = check_refused(o, path=bad, key="scenario.height")
    assert SIX not in line and IMU1 not in line, line


def test_validate_refuses_a_missing_file(tmp_path, capsys):
    path = str(tmp_path / "nothing.toml")
    check_refused(run_main(["validate", path], capsys), path=path, want=NO_FILE)


# ============================================================ options
LATS = ["91", "-100", "nan", "inf"]
LAT_COMMANDS = {"integrals": ["integrals", SIX], "design-dwell": ["design", "dwell", SIX],
                "check": ["check", SIX], "modes": ["modes"]}
OPTIONS = [(f"{name}-lat-{lat}", [*argv, "--lat", lat], "--lat", (EXPECTED,), False)
           for name, argv in LAT_COMMANDS.items() for lat in LATS]
SIM = ["simulate", PJ, "--quiet"]
OPTIONS += [
    ("simulate-workers-0", [*SIM, "--monte-carlo", "2", "--workers", "0"], "--workers", (EXPECTED,), False),
    ("simulate-workers-minus-1", [*SIM, "--monte-carlo", "2", "--workers", "-1"], "--workers", (EXPECTED,), False),
    ("simulate-scheduler-nonsense", [*SIM, "--monte-carlo", "2", "--scheduler", "nonsense://"], "--scheduler",
     (EXPECTED,), True),
    ("simulate-rate-inf", [*SIM, "--rate", "inf"], "--rate", (EXPECTED,), False),
    ("simulate-rate-0", [*SIM, "--rate", "0"], "--rate", (EXPECTED,), False),
    ("simulate-rate-nan", [*SIM, "--rate", "nan"], "--rate", (EXPECTED,), False),
    ("simulate-rate-1e9", [*SIM, "--rate", "1e9"], None,
     (r"--rate|\bestimate.*--allow-large|--allow-large.*\bestimate",), True),
    ("simulate-duration-10s", [*SIM, "--duration", "10s"], "--duration",
     (r"shorter than the output (interval|step)",), False),
    ("simulate-duration-minus-1h", [*SIM, "--duration", "-1h"], "--duration", (EXPECTED,), False),
    ("simulate-duration=-1h", [*SIM, "--duration=-1h"], "--duration", (EXPECTED,), False),
    ("simulate-duration-abc", [*SIM, "--duration", "abc"], "--duration", (EXPECTED,), False),
    ("simulate-monte-carlo-0", [*SIM, "--monte-carlo", "0"], "--monte-carlo", (EXPECTED,), True),
    ("simulate-workers-without-monte-carlo", [*SIM, "--workers", "2"], "--workers", (r"--monte-carlo",), True),
    ("simulate-scheduler-without-monte-carlo", [*SIM, "--scheduler", "tcp://127.0.0.1:1"], "--scheduler",
     (r"--monte-carlo",), True),
    ("simulate-seed-negative", [*SIM, "--seed", "-1"], "--seed", (EXPECTED,), True),
    ("simulate-output-extension", [*SIM, "--output", "out.txt"], "--output", (r"\.nc", r"\.mat"), False),
    ("propagate-times-abc", ["propagate", PJ, "--quiet", "--times", "1e-3s,abc"], "--times", (EXPECTED,), False),
    ("propagate-times-negative", ["propagate", PJ, "--quiet", "--times=-1h"], "--times", (EXPECTED,), False),
    ("propagate-times-nan", ["propagate", PJ, "--quiet", "--times", "nan h"], "--times", (EXPECTED,), False),
    ("kalman-intervals-1ms", ["kalman", FIXES, "--quiet", "--fix-table", "--intervals", "1e-3 s"], None, ESTIMATE,
     True),
    ("kalman-sigma-angle", ["kalman", FIXES, "--quiet", "--fix-table", "--sigma", "5 deg"], "--sigma",
     (EXPECTED,), False),
    ("integrals-policy-single-imu", ["integrals", SIX, "--policy", "hold"], "--policy", (EXPECTED,), False),
    ("integrals-policy-nonsense", ["integrals", JOINT, "--policy", "nonsense"], "--policy",
     (r"\bpaper\b", r"\bhold\b", r"\blatest\b"), False),
    ("integrals-imu-wrong-kind", ["integrals", SIX, "--imu", JOINT], JOINT, (r"--imu", r"\[imu\]"), False),
    ("design-min-dwell-negative", ["design", "dwell", SIX, "--min-dwell", "-1"], "--min-dwell", (EXPECTED,), False),
    ("design-min-dwell-nan", ["design", "dwell", SIX, "--min-dwell", "nan"], "--min-dwell", (EXPECTED,), False),
    ("loops-damping-negative", ["loops", "--damping", "-0.5"], "--damping", (EXPECTED,), False),
    ("loops-damping-0", ["loops", "--damping", "0"], "--damping", (EXPECTED,), False),
    ("loops-damping-nan", ["loops", "--damping", "nan"], "--damping", (EXPECTED,), False),
    ("loops-damping-internal-2", ["loops", "--mode", "internal", "--damping", "2"], "--damping",
     (r"below 1\.5",), False),
    ("loops-damping-undamped", ["loops", "--mode", "undamped", "--damping", "0.5"], "--damping",
     (r"--mode internal",), False),
    ("loops-lag-time-no-design", ["loops", "--lag-time", "1000 s"], "--lag-time",
     (r"no network", r"largest lag time"), False),
    ("loops-lag-time-no-design-with-damping", ["loops", "--mode", "internal", "--damping", "1.4",
                                               "--lag-time", "150"], "--lag-time", (r"largest lag time",), False),
    ("loops-lag-time-external-mode", ["loops", "--mode", "external", "--lag-time", "100 s"], "--lag-time",
     (r"--mode internal",), False),
    ("loops-lag-time-negative", ["loops", "--lag-time=-100"], "--lag-time", (EXPECTED,), False),
    ("loops-lag-time-angle", ["loops", "--lag-time", "5 deg"], "--lag-time", (EXPECTED,), False),
    ("loops-period-zero", ["loops", "--period", "0"], "--period", (EXPECTED,), False),
    ("loops-period-list", ["loops", "--period", "60 min,70 min"], "--period", (EXPECTED,), False),
    ("loops-period-internal-mode", ["loops", "--mode", "internal", "--period", "60 min"], "--period",
     (r"--mode external",), False),
    ("loops-mode-nonsense", ["loops", "--mode", "damped"], "--mode", (r"undamped", r"internal", r"external"), False),
    ("loops-latitude-90", ["loops", "--latitude", "90"], "--latitude", (EXPECTED,), False),
    ("loops-latitude-nan", ["loops", "--latitude", "nan"], "--latitude", (EXPECTED,), False),
    ("loops-plot-extension", ["loops", "--plot", "loops.pdf"], "--plot", (r"\.png",), False),
    ("loops-scheme-not-scenario", ["loops", SIX], SIX, (EXPECTED,), False),
]


@pytest.mark.parametrize("argv,option,want,sub", [o[1:] for o in OPTIONS], ids=[o[0] for o in OPTIONS])
def test_bad_option_values_are_refused(argv, option, want, sub, capsys):
    o = _run(sub, argv, capsys)
    check_refused(o, option=option, want=want)


# ============================================================ output paths
def _listing(d):
    return sorted(os.path.relpath(os.path.join(r, f), d) for r, ds, fs in os.walk(d) for f in fs + ds)


def _readonly_dir(tmp_path):
    """A directory this process cannot write (a chmod-ed one; as root,
    where modes do not bind, /sys)."""
    d = tmp_path / "ro"
    d.mkdir()
    d.chmod(stat.S_IRUSR | stat.S_IXUSR)
    probe = d / ".probe"
    try:
        probe.write_text("x")
    except OSError:
        return str(d)
    probe.unlink()
    d.chmod(0o755)
    try:
        open("/sys/.rinscov-probe", "w").close()
    except OSError:
        return "/sys"
    pytest.skip("no directory that this process cannot write")


def test_simulate_output_into_missing_directory_fails_before_the_run(tmp_path):
    out = str(tmp_path / "missing" / "run.nc")
    before = _listing(str(tmp_path))
    o = run_sub(["simulate", PJ, "--duration", "72h", "--quiet", "--output", out])
    check_refused(o, path=out, want=NO_DIR, max_seconds=BEFORE_THE_RUN)
    assert _listing(str(tmp_path)) == before, "files left behind"


def test_simulate_output_into_read_only_directory_fails_before_the_run(tmp_path):
    d = _readonly_dir(tmp_path)
    out = os.path.join(d, "run.nc")
    ours = d.startswith(str(tmp_path))
    before = _listing(d) if ours else None
    o = run_sub(["simulate", PJ, "--duration", "72h", "--quiet", "--output", out])
    try:
        check_refused(o, path=out, want=NO_DIR, max_seconds=BEFORE_THE_RUN)
        if ours:
            assert _listing(d) == before, "files left behind"
    finally:
        if ours:
            os.chmod(d, 0o755)


@pytest.mark.parametrize("argv,sub", [
    (["propagate", PJ, "--quiet", "--csv", "{tmp}/missing/p.csv"], True),
    (["kalman", FIXES, "--quiet", "--csv", "{tmp}/missing/k.csv"], True),
    (["check", SIX, "--junit", "{tmp}/missing/gate.xml"], False),
    (["loops", "--plot", "{tmp}/missing/loops.png"], False),
], ids=["propagate-csv", "kalman-csv", "check-junit", "loops-plot"])
def test_outputs_into_missing_directory_are_refused(argv, sub, tmp_path, capsys):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    out = argv[-1]
    before = _listing(str(tmp_path))
    o = _run(sub, argv, capsys)
    check_refused(o, path=out, want=NO_DIR)
    assert _listing(str(tmp_path)) == before, "files left behind"


def test_budget_output_into_proc_is_refused_before_the_run():
    o = run_sub(["budget", PJ, "--output", "/proc/x"])
    check_refused(o, path="/proc/x", want=NO_DIR, max_seconds=BEFORE_THE_RUN)


# ============================================================ hypothesis: mutated real files
def _files(kind):
    return sorted(os.path.relpath(p, MODELS) for p in glob.glob(os.path.join(MODELS, kind, "*.toml")))


NUMBERS = ["1", "-1", "0", "-0", "1e400", "-1e400", "nan", "inf", "-inf", "1e-300", "1e300", "1e-9", "1e9",
           "0x10", "1_000", "1/0", "", "(", "1e", "--1", "\u0662", "3.", ".5", "1e308 * 10"]
UNITS = ["s", "h", "deg", "deg/h", "deg/sqrt(h)", "deg/h/sqrt(h)", "ppm", "ug", "ug/sqrt(Hz)", "m", "kn", "m/s",
         "arcsec", "Hz", "furlong", "deg/s**2", "1/0", "sqrt(", "**2", "g", "\u00b0", "\u00b5g", "rad/s/s", "",
         "s s", "m**0.5", "dimensionless"]
quantity = st.builds(lambda n, u: f"{n} {u}".strip(), st.sampled_from(NUMBERS), st.sampled_from(UNITS))
scalar = (st.booleans() | st.integers(-2**63, 2**63 - 1) | st.floats() | st.text(max_size=12) | quantity)
toml_values = st.recursive(scalar, lambda c: st.lists(c, max_size=3)
                           | st.dictionaries(st.text(min_size=1, max_size=8), c, max_size=3), max_leaves=6)
_QTY = re.compile(r"^\s*[-+0-9.eE_]+\s*(.*)$")


def _paths(node, prefix=()):
    items = node.items() if isinstance(node, dict) else enumerate(node) if isinstance(node, list) else ()
    for k, v in items:
        yield prefix + (k,)
        yield from _paths(v, prefix + (k,))


def _get(d, path):
    for k in path:
        d = d[k]
    return d


def _mutate(d, draw):
    paths = list(_paths(d))
    op = draw(st.sampled_from(["delete", "retype", "unit", "number", "unknown", "nest"]))
    if op == "unknown" or not paths:
        tables = [()] + [p for p in paths if isinstance(_get(d, p), dict)]
        t = _get(d, draw(st.sampled_from(tables)))
        t[draw(st.sampled_from(["hostile", "Name", "nme", "scenario", "rate", ""]) | st.text(max_size=6))] = \
            draw(toml_values)
        return
    path = draw(st.sampled_from(paths))
    parent, k = _get(d, path[:-1]), path[-1]
    old = parent[k]
    if op == "delete":
        del parent[k]
    elif op == "retype":
        parent[k] = draw(toml_values.filter(lambda v: type(v) is not type(old)))
    elif op == "unit":
        parent[k] = draw(quantity)
    elif op == "number":
        m = _QTY.match(old) if isinstance(old, str) else None
        parent[k] = f"{draw(st.sampled_from(NUMBERS))} {m.group(1) if m else draw(st.sampled_from(UNITS))}"
    else:
        parent[k] = draw(st.sampled_from([[old], {"value": old}]))


def _damped_sailing():
    """The sailing scenario with a damping timeline, both designs and the EM log (parsed, absolute paths)."""
    d = load_model(S)
    d["navigation"] = {"phases": [{"start": "0 h", "horizontal": "undamped"},
                                  {"start": "1 h", "horizontal": "internal"},
                                  {"start": "2 h", "horizontal": "external"}],
                       "internal": {"damping": 0.7, "lag_time": "100 s"},
                       "external": {"damping": 0.5, "period": "84.4 min"}}
    d["aids"] = {"log": {"file": EM_LOG}}
    return d


def _mutation_run(kind, data, tmp_path, capsys):
    if kind == "damped-scenario":
        d = _damped_sailing()
    else:
        rel = data.draw(st.sampled_from(_files(kind)), label="file")
        d = load_model(rel)
    for _ in range(data.draw(st.integers(1, 3), label="mutations")):
        _mutate(d, data.draw)
    text = toml_dumps(d)
    assert tomllib.loads(text) is not None
    path = str(tmp_path / "mutated.toml")
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    o = run_main(["validate", path], capsys)
    check_ok_or_refused(o, path)


_HYP = settings(max_examples=40, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                       HealthCheck.filter_too_much, HealthCheck.data_too_large])


@_HYP
@given(data=st.data())
def test_mutated_imu_files_validate_or_are_refused_in_one_line(data, tmp_path, capsys):
    _mutation_run("imu", data, tmp_path, capsys)


@_HYP
@given(data=st.data())
def test_mutated_scheme_files_validate_or_are_refused_in_one_line(data, tmp_path, capsys):
    _mutation_run("schemes", data, tmp_path, capsys)


@_HYP
@given(data=st.data())
def test_mutated_scenario_files_validate_or_are_refused_in_one_line(data, tmp_path, capsys):
    _mutation_run("scenarios", data, tmp_path, capsys)


@_HYP
@given(data=st.data())
def test_mutated_log_files_validate_or_are_refused_in_one_line(data, tmp_path, capsys):
    _mutation_run("aids", data, tmp_path, capsys)


@_HYP
@given(data=st.data())
def test_mutated_damped_scenarios_validate_or_are_refused_in_one_line(data, tmp_path, capsys):
    _mutation_run("damped-scenario", data, tmp_path, capsys)
