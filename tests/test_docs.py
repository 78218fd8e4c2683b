"""The commands README.md and docs/*.md show, run as shown, and what the
text says about them checked against what they print.

Which commands (``doc_commands``):

* in a fenced code block, a line starting with ``rinscov `` or
  ``$ rinscov ``; a line ending in ``\\`` continues on the next line, and a
  line under a ``rinscov `` command that starts with white space continues
  it too (a usage synopsis wrapped over lines); ``#`` outside quotes starts
  a comment, as in a shell;
* in running text, an inline code span ``rinscov ...`` that names a file
  under ``models/`` (a complete command, not a mention of a subcommand).

A ``$ rinscov`` command shows its output: the lines under it up to the next
command or the end of the block.  Cut at every ``...``, each piece of that
text must be printed (stdout, then stderr; white space and line breaks
collapsed, so wrapped lines and aligned columns compare as words), the
pieces in order.

How a command is run: in this process (``rinscov.cli.main``), in a
temporary folder per document with ``models`` linked to the built-in
models, in document order (``rinscov models copy my_models`` makes the
files a later command validates); globs are expanded there, as a shell
would.  A synopsis runs once without its optional ``[...]`` groups and once
with each concrete alternative of each group (``[--objective cycle|ripple]``:
both objectives); alternatives with a placeholder (``[FILE]``,
``[--csv FILE]``) are left out.  A command still holding a placeholder (an
upper-case word such as ``SCENARIO``, or ``...``) must be in ``EXCEPTIONS``
with the reason, or have its placeholders filled in ``FILLED``; otherwise
``test_every_doc_command_is_run_or_excepted`` fails, so a new command in
the docs is either run or excused here.

Exit status: 2 where the shown output is a ``rinscov: error:`` line, else 0,
unless ``EXPECT`` says otherwise; never a traceback.  ``EXPECT`` adds what
the text claims next to a command (rows, counts, numbers, files written),
the arguments added to a command too long to run as shown, and which
commands are slow.  The ``rinscov: error:`` lines the docs quote without a
command are reproduced from the files in ``ERROR_CASES``, and the tables
of numbers docs/modulation.md, docs/reproduction.md and docs/design.md
quote are compared cell by cell with what the commands print.
"""
import glob
import json
import os
import re
import shlex
from dataclasses import dataclass

import pytest

from rinscov.cli import main

from conftest import MODELS, ROOT

DOCS = ["README.md"] + sorted(os.path.relpath(p, ROOT) for p in glob.glob(os.path.join(ROOT, "docs", "*.md")))
PROMPT = "$ "
PLACEHOLDER = re.compile(r"\.\.\.|\b[A-Z][A-Z_]+\b")


# ====================================================================== extraction
@dataclass(frozen=True)
class Command:
    """One command a document shows."""
    doc: str                 # path relative to the repository
    line: int                # its first line in the document
    text: str                # the command, continuation lines joined, comment removed
    comment: str = ""
    shown: str | None = None  # the output shown under a '$' command
    inline: bool = False

    @property
    def where(self):
        return f"{self.doc}:{self.line}"


def _split_comment(text):
    """(command, comment): ``#`` outside quotes, at the start of a word."""
    quote = None
    for i, ch in enumerate(text):
        if quote:
            if ch == quote:
                quote = None
        elif ch in "'\"":
            quote = ch
        elif ch == "#" and (i == 0 or text[i - 1].isspace()):
            return text[:i].rstrip(), text[i + 1:].strip()
    return text.rstrip(), ""


def _normal(text):
    return " ".join(text.split())


def _fenced_blocks(lines):
    """(first line number, lines) of every fenced code block."""
    block, start = None, 0
    for n, ln in enumerate(lines, 1):
        if ln.lstrip().startswith("```"):
            if block is None:
                block, start = [], n + 1
            else:
                yield start, block
                block = None
        elif block is not None:
            block.append(ln)


def _is_command(ln):
    return ln.startswith("rinscov ") or ln.startswith(PROMPT + "rinscov ")


def doc_commands(doc):
    """Every command of ``doc`` (path relative to the repository), in order."""
    text = open(os.path.join(ROOT, doc), encoding="utf-8").read()
    lines = text.splitlines()
    found = []
    for start, block in _fenced_blocks(lines):
        i = 0
        while i < len(block):
            ln = block[i]
            if not _is_command(ln):
                i += 1
                continue
            first = start + i
            prompt = ln.startswith(PROMPT)
            parts = [ln[len(PROMPT):] if prompt else ln]
            i += 1
            while i < len(block) and (parts[-1].endswith("\\") or (
                    not prompt and block[i][:1].isspace() and block[i].strip())):
                if parts[-1].endswith("\\"):
                    parts[-1] = parts[-1][:-1]
                parts.append(block[i].strip())
                i += 1
            cmd, comment = _split_comment(" ".join(p.strip() for p in parts))
            shown = None
            if prompt:
                out = []
                while i < len(block) and not _is_command(block[i]):
                    out.append(block[i])
                    i += 1
                shown = "\n".join(out)
            found.append(Command(doc, first, _normal(cmd), comment, shown))
    # inline code spans naming a model file (line breaks inside a span allowed)
    for m in re.finditer(r"`(rinscov [^`]*)`", text):
        span = _normal(m.group(1))
        if "models/" in span:
            found.append(Command(doc, text.count("\n", 0, m.start()) + 1, span, inline=True))
    found.sort(key=lambda c: c.line)
    return found


def all_commands():
    return [c for doc in DOCS for c in doc_commands(doc)]


# ====================================================================== what to run
# Commands that are not run, and why (placeholders with nothing to put in).
EXCEPTIONS = {
    "rinscov sweep SCENARIO --set KEY=VALUES [--set KEY=VALUES ...] [--times 1h,24h,72h] [--csv FILE] "
    "[--netcdf FILE.nc] [--plot FILE.png] [--workers K | --scheduler ADDRESS] [--quiet] [--allow-large]":
        "usage synopsis of sweep; the example under it is run",
    "rinscov compare SCENARIO... [--scheme FILE...] [--imu FILE[+FILE...] ...] [--times ...] [--csv FILE] "
    "[--netcdf FILE.nc] [--plot FILE.png] [--workers K | --scheduler ADDRESS] [--quiet]":
        "usage synopsis of compare; the two examples under it are run",
    "rinscov report SCENARIO... [--compare] [--truth [--rate HZ]] [--out DIR] [--no-cache] [--allow-large] "
    "[--quiet]": "usage synopsis of report; the two examples under it are run",
    "rinscov plot SCENARIO|RESULT.nc|RESULT.mat [--out FILE.png] [--allow-large]":
        "usage synopsis of plot; the example under it is run",
    "rinscov imu from-allan FILE.csv [--rate HZ] [--out FILE.toml] [--plot FILE.png]":
        "usage synopsis of imu from-allan; the example under it is run",
}

# Placeholders filled in, per command: (placeholder, value).  '...' stands
# for the scenario and its options; 200 runs of 72 h at 100 Hz would take
# hours, so the campaign runs over 1 h at 10 Hz; '{cluster}' is the address
# of a distributed.LocalCluster started for the command.
FILLED = {
    "rinscov simulate ... --monte-carlo 200 --scheduler tcp://host:8786": (
        ("...", "models/scenarios/paper_joint.toml --duration 1h --rate 10"),
        ("tcp://host:8786", "{cluster}"),
    ),
}
CLUSTER = "{cluster}"


@dataclass
class Expect:
    """What a command must do besides exiting with the status its shown
    output implies (``status`` overrides that): words it prints, files it
    writes (relative to its folder), a check of its stdout (a function that
    asserts), and whether it is slow (a test of its own, marked slow).
    ``extra`` are arguments added to the command as shown; each use says
    why."""
    status: int | None = None
    prints: tuple = ()
    writes: tuple = ()
    check: object = None
    slow: bool = False
    extra: tuple = ()


def table_rows(out, first=None):
    """The rows (lists of cells, split on runs of 2+ spaces) under the first
    line of dashes of ``out`` (after the line containing ``first``), up to
    the first line that is not a row."""
    lines = out.splitlines()
    k = 0 if first is None else next(i for i, ln in enumerate(lines) if first in ln)
    k = next(i for i in range(k, len(lines)) if lines[i].strip().startswith("----"))
    rows = []
    for ln in lines[k + 1:]:
        cells = re.split(r"\s{2,}", ln.strip())
        if not ln.strip() or ln.strip().startswith("----") or len(cells) < 2:
            break
        rows.append(cells)
    return rows


def gate_passes(out):
    m = re.search(r"^(\d+) passed, (\d+) failed", out, re.M)
    assert m and int(m.group(1)) > 0 and m.group(2) == "0", out[-500:]


def row_times(*want):
    def check(out):
        assert [r[0] for r in table_rows(out)] == list(want), out
    return check


def n_rows(n):
    def check(out):
        assert len(table_rows(out)) == n, out
    return check


def validated_all_copied(out):
    files = sorted(glob.glob("my_models/scenarios/*.toml"))
    built_in = glob.glob(os.path.join(MODELS, "scenarios", "*.toml"))
    assert len(files) == len(built_in) >= 18 and out.count(": ok (Scenario '") == len(files), out


def junit_suites(out):
    import xml.etree.ElementTree as ET
    suites = ET.parse("gate.xml").getroot().findall("testsuite")
    assert len(suites) == len(glob.glob("models/schemes/*.toml"))
    assert sum(int(s.get("failures")) for s in suites) == 0
    gate_passes(out)


LOOPS_DEFAULTS = (       # docs/damping.md, "Defaults": the table and the steady errors
    "latitude 30.5 deg", "g = 9.79364 m/s^2", "R = g / w_s^2 = 6367.7 km", "w_s = 1.24017e-03 rad/s",
    "Schuler period 84.44 min", "tau2 = 100 s -> tau1 = 866.1 s", "k1 = 1.24017e-03 1/s, k2 = 0",
    "0.0000e+00 +- 1.2402e-03i", "-6.6603e-04 +- 1.1536e-03i", "-8.6679e-03", "-6.2008e-04 +- 1.0740e-03i",
    "78.62", "25.02", "1.92", "26.88",
    "-0.2065", "6.376", "-0.3087", "-1111", "-8.063", "-2.612", "80.63",
)
MODES_45 = ("84.381774 min", "84.454733 min", "33.841535 h", "33.848455 h", "23.934472 h",  # docs/design.md
            "81.015009 min", "88.040500 min")
DWELL = ("Ts2          = 98.1971863 s", "cycle time   = 496.394", "ripple       = 136.394 s per unit")

# Keyed by the command as shown, or by one run of a synopsis
# ('rinscov ' + its arguments).
EXPECT = {
    # README.md
    "rinscov check models/schemes/*.toml --junit gate.xml": Expect(writes=("gate.xml",), check=junit_suites),
    "rinscov propagate models/scenarios/paper_joint.toml": Expect(check=row_times("1.00", "24.00", "72.00")),
    "rinscov propagate models/scenarios/paper_joint.toml --times 1h,6h,24h": Expect(
        prints=("3 requested output times",), check=row_times("1.00", "6.00", "24.00")),
    "rinscov budget models/scenarios/paper_joint.toml --format markdown --times 1h,24h,72h": Expect(
        prints=("**t = 1 h**", "**t = 24 h**", "**t = 72 h**")),
    'rinscov sweep models/scenarios/paper_joint.toml --set "imu1.gyro_bias_x=0.001,0.003 deg/h" '
    '--set "latitude=10:60:6 deg"': Expect(prints=("sweep of 12 points, 6 propagations",), check=n_rows(12)),
    "rinscov compare models/scenarios/paper_joint.toml models/scenarios/paper_6pos_imu1.toml --plot cmp.png":
        Expect(writes=("cmp.png",), check=n_rows(2)),
    "rinscov kalman models/scenarios/paper_joint_fixes.toml": Expect(prints=("position every 12 h",)),
    "rinscov kalman models/scenarios/paper_joint.toml --fix-table": Expect(
        prints=("none (free inertial)", "at 72 h [m]"), check=n_rows(7)),
    # 72 h at 100 Hz is a 30 s run: the same command over 6 h
    "rinscov simulate models/scenarios/paper_joint.toml --output run.nc": Expect(
        extra=("--duration", "6h"), writes=("run.nc",), prints=("6 h at 100 Hz",), check=row_times("1.00", "6.00")),
    "rinscov simulate models/scenarios/paper_joint.toml --monte-carlo 20 --duration 6h --workers 2": Expect(
        slow=True, prints=("20 Monte Carlo runs, 6 h at 100 Hz", "linear model")),
    "rinscov simulate ... --monte-carlo 200 --scheduler tcp://host:8786": Expect(
        slow=True, prints=("200 Monte Carlo runs, 1 h at 10 Hz",)),
    "rinscov design dwell models/schemes/four_position.toml": Expect(prints=DWELL),
    "rinscov design fusion models/scenarios/paper_joint.toml": Expect(
        prints=("optimal-noise", "paper", "hold", "horizontal position error at 72 h")),
    "rinscov modes models/schemes/joint_six_position.toml": Expect(
        prints=MODES_45 + ("Foucault coupling", "response to modulated constant biases")),
    "rinscov loops --plot loops.png": Expect(writes=("loops.png",), prints=LOOPS_DEFAULTS),
    "rinscov propagate models/scenarios/ship_joint_em_log.toml": Expect(check=row_times("1.00", "24.00", "72.00")),
    "rinscov modes models/scenarios/ship_joint_internal.toml": Expect(
        prints=("modes of the navigation block", "internal")),
    "rinscov report paper": Expect(slow=True, prints=("report written:",)),
    "rinscov report models/scenarios/ship_joint_em_log.toml models/scenarios/paper_joint.toml --compare": Expect(
        slow=True, writes=("reports/ship-joint-em-log+1/index.html", "reports/ship-joint-em-log+1/report.md")),
    "rinscov plot models/scenarios/ship_joint_em_log.toml --out ship.png": Expect(
        writes=("ship.png",), prints=("figure written: ship.png",)),
    "rinscov models list": Expect(prints=("scenarios/paper_joint.toml", "schemes/eight_position.toml")),
    "rinscov models copy my_models": Expect(writes=("my_models/scenarios/paper_joint.toml",)),
    "rinscov validate my_models/scenarios/*.toml": Expect(check=validated_all_copied),
    # docs/cli.md
    "rinscov compare models/scenarios/paper_joint.toml models/scenarios/paper_6pos_imu1.toml "
    "models/scenarios/paper_4pos_imu1.toml": Expect(prints=("3 cases, 3 propagations",), check=n_rows(3)),
    "rinscov compare models/scenarios/paper_6pos_imu1.toml --scheme models/schemes/four_position.toml "
    "models/schemes/six_position.toml models/schemes/joint_six_position.toml --imu models/imu/paper_imu1.toml "
    "models/imu/paper_imu2.toml": Expect(prints=("6 cases, 6 propagations",), check=n_rows(6)),
    "rinscov report models/scenarios/paper_joint.toml --truth --rate 10": Expect(
        writes=("reports/paper-joint/index.html",)),
    # docs/damping.md
    "rinscov loops": Expect(prints=LOOPS_DEFAULTS),
    "rinscov loops models/scenarios/paper_joint.toml": Expect(
        prints=("(scenario 'paper-joint'): latitude 30.5 deg, height 0 m",)),
    'rinscov loops --mode external --damping 0.7 --period "60 min" --plot loops.png': Expect(
        writes=("loops.png",), prints=("external: log damping, damping ratio 0.7, natural period 60.00 min",)),
    # docs/design.md (runs of the synopses)
    "rinscov design dwell models/schemes/four_position.toml --objective cycle": Expect(prints=DWELL),
    "rinscov design dwell models/schemes/four_position.toml --objective ripple": Expect(prints=DWELL),
    "rinscov design dwell models/schemes/four_position.toml --lat 45": Expect(prints=DWELL),
    "rinscov design fusion models/schemes/joint_six_position.toml": Expect(
        prints=("[30, 60)           0.500000      0.500000", "noise       s (unit sigmas)      540      600     600")),
    "rinscov modes": Expect(prints=MODES_45),
    "rinscov modes --lat 45": Expect(prints=MODES_45),
    # docs/reproduction.md
    "rinscov integrals models/schemes/four_position.toml --symbolic": Expect(prints=("3*pi*k33_minus",)),
    # docs/modulation.md
    "rinscov check models/schemes/*.toml": Expect(check=gate_passes),
}


# ====================================================================== running
def run(argv, capsys):
    """``rinscov argv`` in this process: (exit status, stdout, stderr)."""
    capsys.readouterr()
    try:
        status = main(argv)
    except SystemExit as exc:       # argparse
        status = exc.code
    cap = capsys.readouterr()
    return status, cap.out, cap.err


def _groups(tokens):
    """(required, groups): the tokens outside any ``[...]``, each with the
    number of groups before it, and the tokens of each outer ``[...]``,
    brackets removed."""
    required, groups, cur, depth = [], [], None, 0
    for tok in tokens:
        if depth == 0 and tok.startswith("["):
            cur = []
        depth += tok.count("[") - tok.count("]")
        if cur is None:
            required.append((len(groups), tok))
            continue
        cur.append(tok)
        if depth == 0:
            cur[0] = cur[0][1:]
            cur[-1] = cur[-1][:-1]
            groups.append([t for t in cur if t])
            cur = None
    return required, groups


def _alternatives(group):
    """The concrete alternatives of one optional group (lists of tokens):
    ``a | b`` and ``--opt x|y`` are alternatives; one with a placeholder
    is left out."""
    alts, cur = [], []
    for tok in group + ["|"]:
        if tok == "|":
            alts.append(cur)
            cur = []
        else:
            cur.append(tok)
    out = []
    for alt in alts:
        if any(PLACEHOLDER.search(t) for t in alt):
            continue
        k = next((j for j, t in enumerate(alt) if "|" in t), None)
        if k is None:
            out.append(alt)
        else:
            out += [alt[:k] + [v] + alt[k + 1:] for v in alt[k].split("|")]
    return out


def variants(cmd):
    """The argument lists (without 'rinscov') ``cmd`` is run as, its
    placeholders filled from ``FILLED``; [] when it is in ``EXCEPTIONS``."""
    if cmd.text in EXCEPTIONS:
        return []
    text = cmd.text
    for ph, value in FILLED.get(text, ()):
        text = text.replace(ph, value)
    required, groups = _groups(shlex.split(text)[1:])
    runs = [[t for _, t in required]]
    for g, group in enumerate(groups):
        before = [t for k, t in required if k <= g]
        after = [t for k, t in required if k > g]
        runs += [before + alt + after for alt in _alternatives(group)]
    return runs


def placeholders(argv):
    return [t for t in argv if t != CLUSTER and PLACEHOLDER.search(t)]


def expect(cmd, argv):
    return EXPECT.get("rinscov " + shlex.join(argv), EXPECT.get(cmd.text, Expect()))


def expand_globs(argv):
    """Words with * or ? replaced by the sorted names they match (kept as
    they are when nothing matches, as a shell does)."""
    out = []
    for t in argv:
        hits = sorted(glob.glob(t)) if any(ch in t for ch in "*?") else []
        out += hits or [t]
    return out


def pieces(shown):
    """The text of shown output cut at '...', white space collapsed."""
    return [p for p in (_normal(x) for x in shown.split("...")) if p]


def assert_shows(shown, out, err, where):
    printed = _normal(out + "\n" + err)
    pos = 0
    for piece in pieces(shown):
        k = printed.find(piece, pos)
        assert k >= 0, f"{where}: the docs show\n  {piece}\nbut the command printed\n{out}{err}"
        pos = k + len(piece)


def run_command(cmd, capsys, cluster=None, out_dir=None):
    """Run every variant of ``cmd`` in the current folder and check what it
    does against the docs and ``EXPECT``."""
    runs = variants(cmd)
    assert runs, f"{cmd.where}: {cmd.text!r} is excepted"
    for argv in runs:
        exp = expect(cmd, argv)
        status = exp.status
        if status is None:
            status = 2 if cmd.shown is not None and "rinscov: error:" in cmd.shown else 0
        argv = [cluster if t == CLUSTER else t for t in argv] + list(exp.extra)
        if out_dir is not None:
            argv += ["--out", out_dir]
        assert not placeholders(argv), f"{cmd.where}: placeholders left in {argv}"
        argv = expand_globs(argv)
        for f in exp.writes:
            assert not os.path.exists(f), f"{f} exists before the command"
        code, out, err = run(argv, capsys)
        where = f"{cmd.where}: rinscov {shlex.join(argv)}"
        assert "Traceback" not in out + err, f"{where}\n{err}"
        assert code == status, f"{where}: exit {code}, expected {status}\n{out[-3000:]}{err[-3000:]}"
        if cmd.shown is not None:
            assert_shows(cmd.shown, out, err, where)
        for word in exp.prints:
            assert _normal(word) in _normal(out + "\n" + err), f"{where}: {word!r} not printed\n{out}{err}"
        for f in exp.writes:
            assert os.path.isfile(f) and os.path.getsize(f) > 0, f"{where}: {f} not written"
            if f.endswith(".png"):
                os.remove(f)        # a later command writes the same name
        if exp.check is not None:
            exp.check(out)


def is_slow(cmd):
    return any(expect(cmd, argv).slow for argv in variants(cmd))


def slow_commands():
    """The slow commands, each once (a slow command runs alone, in a folder
    of its own, so a second place that shows it adds nothing)."""
    seen, out = set(), []
    for c in all_commands():
        if variants(c) and is_slow(c) and c.text != "rinscov report paper" and c.text not in seen:
            seen.add(c.text)
            out.append(c)
    return out


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """A folder with ``models`` linking to the built-in models."""
    os.symlink(MODELS, tmp_path / "models")
    monkeypatch.chdir(tmp_path)
    return tmp_path


# ====================================================================== the tests
def test_the_extraction_finds_what_the_docs_show():
    """Continuations, comments, prompts and inline spans, on documents that
    have each of them."""
    readme = doc_commands("README.md")
    texts = [c.text for c in readme]
    assert "rinscov integrals models/schemes/six_position.toml --symbolic" in texts
    assert readme[0].comment == "per-term cycle integrals" and not any(c.inline for c in readme)
    cli = doc_commands("docs/cli.md")
    assert ("rinscov compare models/scenarios/paper_6pos_imu1.toml --scheme models/schemes/four_position.toml "
            "models/schemes/six_position.toml models/schemes/joint_six_position.toml "
            "--imu models/imu/paper_imu1.toml models/imu/paper_imu2.toml") in [c.text for c in cli]
    assert [c.text for c in cli if c.text.startswith("rinscov sweep SCENARIO")] == list(EXCEPTIONS)[:1]
    shown = {c.text: c.shown for c in cli if c.shown is not None}
    assert shown["rinscov sweep models/scenarios/paper_joint.toml --set latitude=10,20"].startswith(
        "rinscov: error: --set latitude: expected an angle")
    inline = {c.text for c in doc_commands("docs/reproduction.md") if c.inline}
    assert inline == {"rinscov budget models/scenarios/paper_6pos_imu1.toml",
                      "rinscov budget models/scenarios/paper_joint.toml",
                      "rinscov integrals models/schemes/four_position.toml --symbolic"}


def test_synopsis_runs():
    four = "rinscov design dwell models/schemes/four_position.toml"
    base = shlex.split(four)[1:]
    assert variants(Command("x", 1, four + " [--objective cycle|ripple] [--lat 45]")) == [
        base, base + ["--objective", "cycle"], base + ["--objective", "ripple"], base + ["--lat", "45"]]
    assert variants(Command("x", 1, "rinscov modes [FILE] [--lat 45]")) == [["modes"], ["modes", "--lat", "45"]]
    assert variants(Command("x", 1, "rinscov report a.toml [--compare] [--truth [--rate HZ]] [--out DIR]")) == [
        ["report", "a.toml"], ["report", "a.toml", "--compare"]]
    assert placeholders(variants(Command("x", 1, "rinscov simulate ... --monte-carlo 2"))[0]) == ["..."]
    assert placeholders(["sweep", "SCENARIO", "--set", "KEY=VALUES", "--set", "latitude=10:60:6 deg"]) == [
        "SCENARIO", "KEY=VALUES"]


def test_every_doc_command_is_run_or_excepted():
    """A command left with a placeholder fails here unless it is excepted,
    so the docs cannot show a command this file neither runs nor excuses."""
    unknown = [f"{c.where}: {c.text}" for c in all_commands()
               if any(placeholders(argv) for argv in variants(c))]
    assert not unknown, "commands neither run nor in EXCEPTIONS:\n" + "\n".join(unknown)


def test_the_lists_name_commands_the_docs_show():
    cmds = all_commands()
    shown = {c.text for c in cmds} | {"rinscov " + shlex.join(a) for c in cmds for a in variants(c)}
    stale = [t for t in [*EXCEPTIONS, *FILLED, *EXPECT] if t not in shown]
    assert not stale, stale


@pytest.mark.parametrize("doc", DOCS)
def test_doc_commands(doc, workdir, capsys):
    """Every command of one document, in order, in one folder (slow ones and
    the paper report apart)."""
    for cmd in doc_commands(doc):
        if variants(cmd) and not is_slow(cmd):
            run_command(cmd, capsys)


@pytest.mark.slow
@pytest.mark.parametrize("cmd", slow_commands(), ids=lambda c: c.where)
def test_slow_doc_command(cmd, workdir, capsys):
    if CLUSTER not in " ".join(a for argv in variants(cmd) for a in argv):
        run_command(cmd, capsys)
        return
    distributed = pytest.importorskip("distributed")
    # worker processes and a tcp:// address, as on a real cluster
    with distributed.LocalCluster(n_workers=1, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        run_command(cmd, capsys, cluster=cluster.scheduler_address)


@pytest.mark.slow
@pytest.mark.xdist_group("paper_report")
def test_report_paper_command(paper_report, workdir, capsys):
    """'rinscov report paper' as shown, written to the session's report
    folder (--out), whose cache is warm: it checks the report and writes
    nothing that is intact."""
    cmds = [c for c in all_commands() if c.text == "rinscov report paper"]
    assert cmds
    for cmd in cmds:
        run_command(cmd, capsys, out_dir=paper_report[0])
# ====================================================================== quoted error messages
# The 'rinscov: error:' lines the docs quote without a command, each with the
# scenario file s.toml that makes it (in a scenarios/ folder beside the
# built-in imu/, schemes/ and aids/ folders), checked by 'rinscov validate
# s.toml'.  The docs' template line is not an example.
TEMPLATE = "rinscov: error: FILE: KEY: what is wrong; what was expected"


def _scenario(extra="", duration="6 h"):
    return ('[scenario]\nname = "t"\nimu = "../imu/paper_imu1.toml"\nscheme = "../schemes/six_position.toml"\n'
            f'latitude = "30 deg"\nduration = "{duration}"\n' + extra)


def _phases(*pairs):
    return "".join(f'[[navigation.phases]]\nstart = "{s}"\nhorizontal = "{m}"\n' for s, m in pairs)


DVL = '[aids.log]\nfile = "../aids/dvl.toml"\n'

FIX = '[aiding.position]\nsigma = "10 m"\ninterval = "6 h"\n'

ERROR_CASES = {
    'aiding.gate: expected a probability strictly between 0 and 1, such as 0.999 or "99.9 %" (the chi-square '
    "quantile of the innovation gate), got 1.5":
        _scenario('[aiding]\ngate = 1.5\n' + FIX, duration="24 h"),
    "aiding.position.outages[0]: the outage '30 h' to '40 h' reaches past the end of the run (86400 s); give one "
    "inside the run":
        _scenario(FIX + 'outages = [["30 h", "40 h"]]\n', duration="24 h"),
    "aiding.position.outages[0]: an outage must end after it starts, got '10 h' to '5 h'":
        _scenario(FIX + 'outages = [["10 h", "5 h"]]\n', duration="24 h"),
    "navigation.phases[2].horizontal: external damping needs a velocity log as its reference; give one in "
    '[aids.log] file = "..."':
        _scenario(_phases(("0 h", "undamped"), ("2 h", "external"))),
    "navigation.phases[2].start: scenario 't': a navigation phase starts at 21600 s, not before the end of the "
    "run (21600 s)":
        _scenario(_phases(("0 h", "undamped"), ("6 h", "internal"))),
    "navigation.phases: navigation phase starts must increase: 7200 s follows 10800 s":
        _scenario(_phases(("0 h", "undamped"), ("3 h", "internal"), ("2 h", "undamped"))),
    "navigation.internal.lag_time: internal damping: no network with damping ratio 0.5 for lag_time 2000 s; "
    "the largest lag time is 310.4 s: give a lag_time at most that, or a smaller damping ratio":
        _scenario('[navigation]\nhorizontal = "internal"\n[navigation.internal]\nlag_time = "2000 s"\n'),
    'navigation: give exactly one of horizontal = "undamped" | "internal" | "external" (one mode from t = 0) '
    "or [[navigation.phases]] tables (a timeline)":
        _scenario('[navigation.internal]\nlag_time = "100 s"\n'),
    "aids.log.file: '../imu/paper_imu1.toml' is a [imu] file, expected [log]":
        _scenario('[aids.log]\nfile = "../imu/paper_imu1.toml"\n'),
    "vertical.order: expected the integer 2 or 3 (the order of the damped loop), got 4":
        _scenario('[vertical]\nmode = "damped"\norder = 4\n'),
    "vertical.order: a loop order applies to mode = \"damped\" only; the mode is 'fixed'; remove the order or "
    'give mode = "damped"':
        _scenario('[vertical]\norder = 3\n'),
    "aiding.velocity_log: velocity-log aiding needs the log's model; give one in [aids.log] file = \"...\"":
        _scenario('[aiding.velocity_log]\ninterval = "5 s"\n'),
    "aiding.velocity_log.sigma: aiding velocity_log: sigma and filter_sigma must be positive":
        _scenario(DVL + '[aiding.velocity_log]\ninterval = "5 s"\nsigma = "0 m/s"\n'),
    "aiding.velocity_log.interval: the first update at 90000 s comes after the end of the run (86400 s); give "
    "a shorter interval or a longer scenario.duration":
        _scenario(DVL + '[aiding.velocity_log]\ninterval = "25 h"\n', duration="24 h"),
}


def quoted_errors():
    """(where, line) of every 'rinscov: error:' line of a fenced block that
    is not the shown output of a '$' command."""
    out = []
    for doc in DOCS:
        lines = open(os.path.join(ROOT, doc), encoding="utf-8").read().splitlines()
        for start, block in _fenced_blocks(lines):
            shown = False
            for k, ln in enumerate(block):
                if _is_command(ln):
                    shown = ln.startswith(PROMPT)
                elif ln.startswith("rinscov: error:") and not shown:
                    out.append((f"{doc}:{start + k}", ln.strip()))
    return out


def test_every_quoted_error_has_its_case():
    prefix = "rinscov: error: s.toml: "
    missing = [f"{w}: {ln}" for w, ln in quoted_errors()
               if ln != TEMPLATE and ln.removeprefix(prefix) not in ERROR_CASES]
    assert not missing, "quoted errors without a case in ERROR_CASES:\n" + "\n".join(missing)
    quoted = {ln for _, ln in quoted_errors()}
    assert not [m for m in ERROR_CASES if prefix + m not in quoted]


@pytest.fixture(scope="module")
def models_beside(tmp_path_factory):
    """A scenarios/ folder next to links to the built-in imu/, schemes/, aids/."""
    d = tmp_path_factory.mktemp("m")
    for sub in ("imu", "schemes", "aids"):
        os.symlink(os.path.join(MODELS, sub), d / sub)
    (d / "scenarios").mkdir()
    return d / "scenarios"


@pytest.mark.parametrize("message", sorted(ERROR_CASES))
def test_quoted_error(message, models_beside, monkeypatch, capsys):
    monkeypatch.chdir(models_beside)
    (models_beside / "s.toml").write_text(ERROR_CASES[message])
    code, out, err = run(["validate", "s.toml"], capsys)
    assert (code, err) == (2, f"rinscov: error: s.toml: {message}\n"), out


# ====================================================================== tables of docs/modulation.md
def _markdown_table(doc, heading):
    """The rows (lists of cells) of the first table under ``heading``."""
    lines = open(os.path.join(ROOT, doc), encoding="utf-8").read().splitlines()
    k = lines.index(heading)
    rows = []
    for ln in lines[k + 1:]:
        if ln.startswith("|"):
            rows.append([c.strip() for c in ln.strip().strip("|").split("|")])
        elif rows:
            break
    return rows[2:]


def test_modulation_scheme_table_is_what_check_prints(capsys):
    """docs/modulation.md, "The scheme files": each file's passed / claimed
    count and its worst residual, against 'rinscov check --json'."""
    rows = _markdown_table("docs/modulation.md", "### The scheme files (at 45 deg, level)")
    files = [os.path.join(MODELS, "schemes", f"{r[0]}.toml") for r in rows]
    code, out, _ = run(["check", *files, "--json"], capsys)
    claims = json.loads(out)["claims"]
    assert code == (0 if all(c["passed"] for c in claims) else 1)
    for row, path in zip(rows, files):
        mine = [c for c in claims if os.path.samefile(c["file"], path)]
        passed = sum(c["passed"] for c in mine)
        assert row[3].strip("*") == f"{passed}/{len(mine)}", row
        worst = max(c["residual"] for c in mine)
        doc = row[4]
        if doc.startswith("<"):
            assert worst < float(doc.lstrip("< ")), (row, worst)
        else:
            assert f"{worst:.2g}" == doc, (row, worst)


def printed_like(doc, value):
    """``value`` printed with as many decimals as the number ``doc``
    (for example '7565', '0.1', '5.41', '3.757e-11') has."""
    m = re.fullmatch(r"-?\d+(?:\.(\d+))?(e[-+]\d+)?", doc)
    assert m, doc
    decimals = len(m.group(1) or "")
    if m.group(2):
        return f"{value:.{decimals}e}"
    return f"{value:.{decimals}f}"


def test_printed_like():
    assert printed_like("7565", 7564.82) == "7565" and printed_like("0.1", 0.0875) == "0.1"
    assert printed_like("3.757e-11", 3.75725e-11) == "3.757e-11" and printed_like("-8", -7.82) == "-8"
    assert printed_like("2.487e-07", 2.48748e-07) == "2.487e-07"


def test_reproduction_budget_table_is_what_budget_prints(capsys):
    """docs/reproduction.md, "What drives the numbers": the deterministic east
    error at 72 h per source kind (per IMU for the joint scheme), the
    horizontal total and the white-noise 1-sigma, against 'rinscov budget
    --format json' of the two scenarios."""
    groups = {"gyro asymmetric scale factor": ("gyro_asym",), "gyro bias": ("gyro_bias",),
              "gyro scale factor": ("gyro_scale",), "gyro misalignment": ("gyro_mis",),
              "accelerometers": ("accel_bias", "accel_scale", "accel_asym", "accel_mis")}
    rows = _markdown_table("docs/reproduction.md", "## What drives the numbers")
    assert [r[0] for r in rows] == [*groups, "total (horizontal)", "ARW + VRW, 1-sigma"]
    for col, scenario, n_imu in ((1, "paper_6pos_imu1", 1), (2, "paper_joint", 2)):
        code, out, _ = run(["budget", os.path.join(MODELS, "scenarios", f"{scenario}.toml"), "--format", "json"],
                           capsys)
        assert code == 0
        at72 = {r["source"]: r for r in json.loads(out)["rows"] if r["time_s"] == 259200.0}
        for row in rows:
            doc = re.findall(r"-?\d+(?:\.\d+)?", row[col])
            if row[0] in groups:
                got = [sum(at72[f"imu{k}.{g}"]["pos_E"] for g in groups[row[0]]) for k in range(1, n_imu + 1)]
            elif row[0] == "total (horizontal)":
                got = [at72["total"]["pos_H_nmi"]]
            else:
                got = [sum(at72[f"imu{k}.{w}"]["pos_H_nmi_sigma"] ** 2 for k in range(1, n_imu + 1)
                           for w in ("arw", "vrw")) ** 0.5]
            assert [printed_like(d, g) for d, g in zip(doc, got)] == doc and len(doc) == len(got), (row, got)


def _design_fusion(objective, capsys):
    code, out, err = run(["design", "fusion", os.path.join(MODELS, "scenarios", "paper_joint.toml"),
                          "--objective", objective], capsys)
    assert code == 0, err
    criteria = {r[0]: r[2:] for r in table_rows(out, "criteria:")} if "criteria:" in out else {}
    # criteria: name -> (design, paper, hold); position: policy -> (deterministic, 1-sigma) in m
    position = {r[0]: r[1:] for r in table_rows(out, "horizontal position error at 72 h")}
    return criteria, position


def test_design_fusion_tables_are_what_design_fusion_prints(capsys):
    """docs/design.md, "Criteria of the paper IMUs" and "Horizontal position
    error at 72 h": every cell against 'rinscov design fusion
    models/scenarios/paper_joint.toml --objective ...'."""
    objectives = ("noise", "ripple", "ripple_rms", "vertical", "position", "position_det")
    runs = {o: _design_fusion(o, capsys) for o in objectives}
    crit = _markdown_table("docs/design.md", "Criteria of the paper IMUs (section 4.1), per 600 s cycle:")
    assert [r[0] for r in crit] == ["optimal for that criterion", "`paper`", "`hold`"]
    names = ("noise", "ripple", "ripple_rms", "vertical")
    for row in crit:
        for name, doc in zip(names, row[1:]):
            criteria = runs[name][0]
            col = {"optimal for that criterion": 0, "`paper`": 1, "`hold`": 2}[row[0]]
            assert printed_like(doc, float(criteria[name][col])) == doc, (row[0], name, criteria[name])
    pos = _markdown_table("docs/design.md", "Horizontal position error at 72 h, `models/scenarios/paper_joint.toml`")
    assert len(pos) == 7
    for row in pos:
        m = re.fullmatch(r"(?:optimal )?`(\w+)`(?: \(= `hold`\))?", row[0])
        assert m, row
        name = m.group(1)
        if name in ("paper", "hold"):
            got = runs["noise"][1][name]
        else:
            got = next(iter(runs[name][1].values()))      # the design's row comes first
        for doc, printed in zip(row[1:], got):
            cell = re.fullmatch(r"\**([\d.]+) m\**(?: \(([\d.]+) n mile\))?", doc)
            assert cell and cell.group(1) == printed, (row, got)
            if cell.group(2):
                assert printed_like(cell.group(2), float(printed) / 1852.0) == cell.group(2), (row, got)
