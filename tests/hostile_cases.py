"""Helpers of tests/test_hostile.py: running the ``rinscov`` command on bad
input (in-process or in a bounded subprocess), checking the one-line error
contract, building bad model files from the real ones, and a tiny TOML
writer (tomllib only reads).

The contract for bad input: exit status 2; stderr is exactly one non-empty
line starting with ``rinscov: error: ``; it names the file and the key (or
the option) and says what was expected; no traceback; no hang.
"""
import copy
import math
import os
import re
import resource
import signal
import subprocess
import sys
import tomllib
import traceback
from dataclasses import dataclass

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MODELS = os.path.join(ROOT, "models")
PKG = os.path.join(ROOT, "rinscov") + os.sep

PREFIX = "rinscov: error: "
SUB_TIMEOUT = 10.0        # s, wall clock of one subprocess case
INPROC_TIMEOUT = 20.0     # s, alarm guard of one in-process case
MEM_LIMIT = 2 * 2**30     # bytes of address space of one subprocess case

# what "says what was expected" looks like
# (a constraint or the alternatives: "expected a time such as '60 s'", "must be
# positive", "one of paper, hold", "outside 1..2", "exceeds the duration")
EXPECTED = (r"expect|must|should|\bneeds?\b|between|within|at most|at least|one of|allowed|choose"
            r"|\bvalid\b|\buse\b|\bgive\b|\bonly\b|\blimit|such as|e\.g\.|\bfinite|\bpositive|missing"
            r"|exceeds|outside|\d\.\.\d|\bbefore\b|\bafter\b|\bthan\b|terms are|\bare:")


# ------------------------------------------------------------------ running
@dataclass
class Outcome:
    """What one run of the command did."""
    argv: list
    code: object = None          # exit status (None: did not exit)
    out: str = ""
    err: str = ""
    exc: BaseException = None    # in-process: the exception main() let through
    where: str = ""              # where that exception (or a printed traceback) came from
    hung: bool = False
    seconds: float = 0.0
    killed: int = 0              # subprocess: the signal that ended it

    def error_lines(self):
        return [ln for ln in self.err.splitlines() if ln.strip()]


class _Hang(BaseException):
    """Raised by the alarm guard of an in-process run."""


def _frame(fs):
    fn = fs.filename
    short = os.path.relpath(fn, ROOT) if fn.startswith(ROOT) else fn.split("site-packages/")[-1]
    return f"{short}:{fs.lineno} ({fs.name})"


def _locate(tb):
    """'rinscov/x.py:N (func)' of the deepest rinscov frame of a traceback,
    with the deepest frame overall when that lies outside rinscov."""
    frames = traceback.extract_tb(tb)
    ours = [f for f in frames if f.filename.startswith(PKG)]
    s = _frame(ours[-1]) if ours else "outside rinscov"
    if frames and (not ours or frames[-1] is not ours[-1]):
        s += f" via {_frame(frames[-1])}"
    return s


def _locate_text(text):
    """The same for a traceback printed on stderr."""
    frames = re.findall(r'File "([^"]+)", line (\d+), in (\S+)', text)
    if not frames:
        return ""
    ours = [f for f in frames if f[0].startswith(PKG)]

    def fmt(f):
        fn = os.path.relpath(f[0], ROOT) if f[0].startswith(ROOT) else f[0].split("site-packages/")[-1]
        return f"{fn}:{f[1]} ({f[2]})"
    s = fmt(ours[-1]) if ours else "outside rinscov"
    if not ours or frames[-1] != ours[-1]:
        s += f" via {fmt(frames[-1])}"
    return s


def run_main(argv, capsys, timeout=INPROC_TIMEOUT):
    """``rinscov.cli.main(argv)`` in this process, bounded by an alarm."""
    import time

    from rinscov.cli import main
    argv = [str(a) for a in argv]
    capsys.readouterr()
    o = Outcome(argv)

    def on_alarm(signum, frame):
        raise _Hang()
    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout)
    t0 = time.monotonic()
    try:
        o.code = main(argv)
    except SystemExit as e:
        if e.code is None or isinstance(e.code, int):
            o.code = e.code or 0
        else:
            print(e.code, file=sys.stderr)
            o.code = 1
    except _Hang:
        o.hung = True
    except BaseException as e:     # noqa: B036 - the point is to see everything
        if isinstance(e, KeyboardInterrupt):
            raise
        o.exc = e
        o.where = _locate(e.__traceback__)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    o.seconds = time.monotonic() - t0
    o.out, o.err = capsys.readouterr()
    if o.hung:
        o.where = f"no return within {timeout:g} s"
    return o


def _limit_memory():
    resource.setrlimit(resource.RLIMIT_AS, (MEM_LIMIT, MEM_LIMIT))


def run_sub(argv, timeout=SUB_TIMEOUT, cwd=ROOT):
    """``python -m rinscov.cli argv`` in a subprocess with a wall-clock
    timeout and an address-space cap; the whole process group is killed
    when the time is up."""
    import time
    argv = [str(a) for a in argv]
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    o = Outcome(argv)
    t0 = time.monotonic()
    p = subprocess.Popen([sys.executable, "-m", "rinscov.cli", *argv], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, stdin=subprocess.DEVNULL, text=True, errors="replace",
                         cwd=cwd, env=env, preexec_fn=_limit_memory, start_new_session=True)
    try:
        o.out, o.err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        o.out, o.err = p.communicate()
        o.hung = True
    else:
        try:                         # leftovers of the group (workers), if any
            os.killpg(p.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    o.seconds = time.monotonic() - t0
    o.code = p.returncode
    if o.hung:
        o.where = f"no exit within {timeout:g} s (killed)"
    elif p.returncode is not None and p.returncode < 0:
        o.killed = -p.returncode
        o.where = f"killed by signal {o.killed} (address space capped at {MEM_LIMIT >> 20} MB)"
    elif "Traceback" in o.err:
        o.where = _locate_text(o.err)
    return o


# ------------------------------------------------------------------ checking
def _one_line(s, n=300):
    s = " | ".join(x for x in s.strip().splitlines() if x.strip())
    return s if len(s) <= n else s[:n] + "..."


def describe(o):
    """One line saying what happened (for failure messages)."""
    if o.hung:
        return f"HANG: {o.where}"
    if o.killed:
        return f"KILLED: {o.where}; stderr: {_one_line(o.err, 200)}"
    if o.exc is not None:
        msg = str(o.exc).splitlines()[0] if str(o.exc) else ""
        return f"TRACEBACK {type(o.exc).__name__}: {msg[:200]!s} at {o.where}"
    if "Traceback" in o.out + o.err:
        last = [ln for ln in o.err.splitlines() if ln.strip()]
        return f"TRACEBACK {last[-1][:200] if last else ''} at {o.where}"
    if "invalid choice: 'validate'" in o.err:
        return "exit 2 but there is no 'validate' command (argparse usage message)"
    return f"exit {o.code}; stderr: {_one_line(o.err) or '(empty)'}; stdout: {_one_line(o.out, 150) or '(empty)'}"


def check_refused(o, path=None, key=None, option=None, want=(EXPECTED,), max_seconds=None):
    """Assert the bad-input contract on an :class:`Outcome`; returns the
    error line.  ``path``/``key``/``option`` must appear verbatim; every
    regex of ``want`` must match (case-insensitive)."""
    what = describe(o)
    assert not o.hung, what
    assert not o.killed, what
    assert o.exc is None, what
    assert "Traceback" not in o.out + o.err, what
    assert o.code == 2, what
    assert "invalid choice: 'validate'" not in o.err, what
    lines = o.error_lines()
    assert len(lines) == 1, f"expected one line on stderr, got {len(lines)}: {_one_line(o.err)}"
    line = lines[0]
    if max_seconds is not None:
        assert o.seconds <= max_seconds, (f"refused only after {o.seconds:.1f} s (expected before any work, "
                                          f"within {max_seconds:g} s): {line[:200]}")
    assert line.startswith(PREFIX), f"the line does not start with {PREFIX!r}: {line[:300]}"
    if path is not None:
        assert str(path) in line, f"the line does not name the file {str(path)!r}: {line[:300]}"
    if key is not None:
        assert key in line, f"the line does not name the key {key!r}: {line[:300]}"
    if option is not None:
        assert option in line, f"the line does not name the option {option!r}: {line[:300]}"
    for rx in want:
        assert re.search(rx, line, re.IGNORECASE), f"the line does not say /{rx}/: {line[:300]}"
    return line


def check_ok_or_refused(o, path):
    """Exit 0, or the bad-input contract naming ``path``; never anything else."""
    if o.code == 0 and o.exc is None and not o.hung and "Traceback" not in o.out + o.err:
        return None
    return check_refused(o, path=path, want=(EXPECTED + r"|no such file|not found|does not exist",))


# --------------------------------------------------------------- TOML files
_BARE = re.compile(r"[A-Za-z0-9_-]+")


def _str(s):
    out = ['"']
    for ch in s:
        c = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif c < 0x20 or c == 0x7F:
            out.append(f"\\u{c:04X}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def _key(k):
    return k if _BARE.fullmatch(k) else _str(k)


def toml_value(v):
    """One TOML value (inline: tables become inline tables)."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _str(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(str(k))} = {toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(f"no TOML for {type(v).__name__}")


def toml_dumps(data):
    """A TOML document of ``data`` (dict): top-level tables as ``[table]``
    sections of ``key = inline value`` lines, everything else inline."""
    lines = []
    for k, v in data.items():
        if not isinstance(v, dict):
            lines.append(f"{_key(str(k))} = {toml_value(v)}")
    for k, v in data.items():
        if isinstance(v, dict):
            lines.append(f"[{_key(str(k))}]")
            lines.extend(f"{_key(str(kk))} = {toml_value(vv)}" for kk, vv in v.items())
    return "\n".join(lines) + "\n"


def model_path(rel):
    return os.path.join(MODELS, rel)


def absolutise(data, src):
    """Rewrite the file references of a parsed model file (read from
    ``src``) as absolute paths, so that the data can be written anywhere."""
    d = os.path.dirname(os.path.abspath(src))

    def ab(p):
        return p if not isinstance(p, str) or os.path.isabs(p) else os.path.normpath(os.path.join(d, p))
    sc = data.get("scenario")
    if isinstance(sc, dict):
        for k in ("imu", "scheme", "schedule"):
            if k in sc:
                sc[k] = ab(sc[k])
        if isinstance(sc.get("imus"), list):
            sc["imus"] = [ab(x) for x in sc["imus"]]
    filt = data.get("aiding", {}).get("filter") if isinstance(data.get("aiding"), dict) else None
    if isinstance(filt, dict):
        if "imu" in filt:
            filt["imu"] = ab(filt["imu"])
        if isinstance(filt.get("imus"), list):
            filt["imus"] = [ab(x) for x in filt["imus"]]
    log = data.get("aids", {}).get("log") if isinstance(data.get("aids"), dict) else None
    if isinstance(log, dict) and "file" in log:
        log["file"] = ab(log["file"])
    for m in data.get("member", []) if isinstance(data.get("member"), list) else []:
        if isinstance(m, dict) and "scheme" in m:
            m["scheme"] = ab(m["scheme"])
    return data


def load_model(rel):
    """Parsed ``models/<rel>`` with absolute file references (a fresh copy)."""
    src = model_path(rel)
    with open(src, "rb") as fh:
        return absolutise(tomllib.load(fh), src)


@dataclass
class Ctx:
    """What a file edit may use: the test's tmp_path and the case file's path."""
    tmp: object
    path: str

    def write(self, name, data):
        """Write another TOML file next to the case file; returns its path."""
        p = os.path.join(str(self.tmp), name)
        with open(p, "w", encoding="utf-8") as fh:
            fh.write(toml_dumps(data) if isinstance(data, dict) else data)
        return p


DELETE = object()


def setk(dotted, value):
    """An edit that sets (or, with DELETE, removes) ``a.b.0.c`` (integers
    index lists, 0-based) of the parsed data."""
    parts = [int(p) if p.isdigit() else p for p in dotted.split(".")]

    def edit(d, ctx):
        node = d
        for p in parts[:-1]:
            if isinstance(p, str) and p not in node:
                node[p] = {}
            node = node[p]
        if value is DELETE:
            del node[parts[-1]]
        else:
            node[parts[-1]] = copy.deepcopy(value(ctx) if callable(value) else value)
    return edit


def edits(*fns):
    def edit(d, ctx):
        for f in fns:
            f(d, ctx)
    return edit


@dataclass
class FileCase:
    """A bad model file: ``base`` (a file under models/) changed by
    ``edit(data, ctx)``, or ``raw(ctx)`` returning the path of a file it
    made; the error line must name ``key`` and match every ``want``."""
    id: str
    base: str = None
    edit: object = None
    key: str = None
    want: tuple = (EXPECTED,)
    raw: object = None
    sub: bool = False            # run in a subprocess (may hang or eat memory)
    commands: tuple = ()         # run commands (argv without the file) that must refuse it too

    def build(self, tmp):
        ctx = Ctx(tmp, os.path.join(str(tmp), f"{self.id}.toml"))
        if self.raw is not None:
            return self.raw(ctx)
        data = load_model(self.base)
        if self.edit is not None:
            self.edit(data, ctx)
        with open(ctx.path, "w", encoding="utf-8") as fh:
            fh.write(toml_dumps(data))
        return ctx.path
