"""The paper report's cache and manifest: data only (JSON and a ``.npz``,
never a pickle), an exact round trip, and content hashes with which a
damaged report repairs itself.

The results are real :func:`rinscov.report.paper.compute` results with the
truth runs, the Monte Carlo and the latitude sweep made small (same types
and structure, shorter arrays), so that the module runs in a minute rather
than the full report's several."""
import copy
import hashlib
import io
import json
import os
import pickle
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest

from rinscov.linear import budget
from rinscov.report import paper

from conftest import ROOT

# one process computes the short results for this module and tests/test_figures.py
pytestmark = pytest.mark.xdist_group("short_paper_results")
# each of these renders the whole report again (about 10 s): make test runs them, the floors
# run (the libraries at their minimum versions) keeps the cache-format tests and one render
RENDERS = pytest.mark.slow


@pytest.fixture(scope="module")
def results(short_paper_results):
    return short_paper_results


@pytest.fixture(scope="module")
def built(results, tmp_path_factory):
    """A report built once, cold, from ``results``; each test gets a copy."""
    d = tmp_path_factory.mktemp("built") / "report"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(paper, "compute", lambda progress=None: copy.deepcopy(results))
        paper.build("paper", out_dir=str(d), progress=False)
    return d


@pytest.fixture
def report(built, tmp_path):
    d = tmp_path / "report"
    shutil.copytree(built, d)
    return d


@pytest.fixture
def computes(results, monkeypatch):
    """``compute`` hands out copies of ``results``; the list counts the calls."""
    calls = []

    def compute(progress=None):
        calls.append(1)
        return copy.deepcopy(results)
    monkeypatch.setattr(paper, "compute", compute)
    return calls


@pytest.fixture
def no_pickle(monkeypatch):
    """Every way into pickle records the call (and fails)."""
    calls = []

    def refuse(name):
        def f(*a, **k):
            calls.append(name)
            raise AssertionError(f"pickle.{name} called")
        return f
    for name in ("load", "loads", "Unpickler"):
        monkeypatch.setattr(pickle, name, refuse(name))
    return calls


def _manifest(d):
    return json.loads((d / "manifest.json").read_text())


def _key():
    return paper.cache_key(("paper", 1))


def _cache(d):
    js, npz = paper.cache_files(str(d / "cache"), _key())
    return js, npz


def _sha(path):
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def _same(a, b, where="res"):
    """Equal values of the same types, arrays bit for bit with their dtype and shape."""
    assert type(a) is type(b), (where, type(a), type(b))
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, where
        assert a.tobytes() == b.tobytes(), where
    elif isinstance(a, dict):
        assert list(a) == list(b), where
        for k in a:
            _same(k, next(x for x in b if x == k), where)
            _same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif hasattr(a, "__dataclass_fields__"):
        for f in a.__dataclass_fields__:
            _same(getattr(a, f), getattr(b, f), f"{where}.{f}")
    elif isinstance(a, float) and a != a:
        assert b != b, where
    else:
        assert a == b and repr(a) == repr(b), (where, a, b)


# ------------------------------------------------------------ the format
def test_real_results_round_trip_exactly(results, tmp_path):
    js, npz = paper.save_cache(str(tmp_path), "k", results)
    back = paper.load_cache(str(tmp_path), "k")
    _same(results, back)
    assert isinstance(back["budgets"]["joint_paper"], budget.BudgetResult)
    doc = json.loads(open(js).read())
    assert (doc["format"], doc["version"], doc["key"]) == ("rinscov-report-cache", 1, "k")
    assert doc["arrays"] == {"file": os.path.basename(npz), "sha256": _sha(npz)}


def test_every_kind_of_value_round_trips(tmp_path):
    res = {k: None for k in paper.RESULT_KEYS}
    res.update({
        "linear": {"a": np.arange(6.0).reshape(2, 3), "f": np.asfortranarray(np.ones((3, 2), np.float32)),
                   "i": np.arange(4, dtype=np.int16), "empty": np.zeros((0, 9)), "zero_d": np.array(2.5),
                   "s": np.array(["east", "north"])},
        "numeric_checks": [[float("nan"), float("inf"), -float("inf"), -0.0, 1e-300, 0.1 + 0.2],
                           [np.float64(1.5), np.float32(0.1), np.int64(-3), np.bool_(True), True, 7, 2**70]],
        "settings": {1: "int key", (2, "x"): ("tuple", ("in", "tuple")), "": [], "unicode": "1-sigma ±"},
        "budgets": {"b": budget.BudgetResult("s", np.zeros(2), ("x", "y"), np.ones((2, 2, 9)), np.ones((2, 2, 9)),
                                             np.zeros((2, 9)), np.zeros((2, 9)), {"note": [1, 2]})},
    })
    paper.save_cache(str(tmp_path), "k", res)
    _same(res, paper.load_cache(str(tmp_path), "k"))


def test_objects_the_format_does_not_know_are_not_cached(tmp_path):
    res = {k: None for k in paper.RESULT_KEYS}
    for bad in (object(), np.array([None, 1], dtype=object), {1, 2}, 1j):
        res["beyond"] = bad
        with pytest.raises(TypeError, match="cannot cache"):
            paper.save_cache(str(tmp_path), "k", res)


# --------------------------------------------------------- the manifest
def test_manifest_hashes_every_file_the_report_writes(report):
    man = _manifest(report)
    assert (man["format"], man["version"], man["key"], man["html"]) == (
        "rinscov-report-manifest", 2, _key(), "index.html")
    on_disk = {os.path.relpath(os.path.join(dp, f), report).replace(os.sep, "/")
               for dp, _, fs in os.walk(report) for f in fs} - {"manifest.json"}
    assert set(man["outputs"]) | set(man["cache"]) == on_disk
    assert {"index.html", "report.md", "fig12_position.png", "tables/headline.csv",
            "tables/headline.json"} <= set(man["outputs"])
    assert sum(f.endswith(".png") for f in man["outputs"]) >= 20
    assert set(man["cache"]) == {f"cache/results-{_key()}.json", f"cache/results-{_key()}.npz"}
    for rel, digest in {**man["outputs"], **man["cache"]}.items():
        assert _sha(report / rel) == digest, rel


def test_warm_run_touches_nothing(report, monkeypatch, no_pickle):
    def boom(*a, **k):
        raise AssertionError("recomputed or re-rendered although nothing changed")
    monkeypatch.setattr(paper, "compute", boom)
    monkeypatch.setattr(paper, "render", boom)
    before = (report / "manifest.json").read_bytes()
    assert paper.build("paper", out_dir=str(report), progress=False) == str(report / "index.html")
    assert (report / "manifest.json").read_bytes() == before and no_pickle == []


@RENDERS
def test_deleted_figure_is_restored_from_the_cache(report, computes, no_pickle):
    before = _manifest(report)
    os.unlink(report / "fig12_position.png")
    assert paper.damaged_files(str(report), before) == ["fig12_position.png"]
    paper.build("paper", out_dir=str(report), progress=False)
    assert computes == [] and no_pickle == []          # rendered from the cache, nothing recomputed
    assert _manifest(report) == before                  # the same files, byte for byte
    assert paper.damaged_files(str(report), before) == []


@RENDERS
def test_edited_tables_are_restored(report, computes):
    before = _manifest(report)
    texts = {}
    for table in ("headline.csv", "agreement.json"):
        path = report / "tables" / table
        texts[path] = path.read_text()
        path.write_text(texts[path].replace("0", "9", 1))     # a hand edit, the size unchanged
        assert len(path.read_text()) == len(texts[path]) and path.read_text() != texts[path]
    paper.build("paper", out_dir=str(report), progress=False)
    assert computes == []
    assert all(path.read_text() == text for path, text in texts.items()) and _manifest(report) == before


@RENDERS
def test_truncated_cache_is_recomputed_with_the_same_numbers(report, computes, results):
    before = _manifest(report)
    js, npz = _cache(report)
    raw = open(npz, "rb").read()
    with open(npz, "wb") as fh:
        fh.write(raw[: len(raw) // 2])
    assert paper.load_cache(str(report / "cache"), _key()) is None
    paper.build("paper", out_dir=str(report), progress=False)
    assert computes == [1]
    after = _manifest(report)
    assert after["outputs"] == before["outputs"]         # every table, figure and page the same
    _same(paper.load_cache(str(report / "cache"), _key()), results)
    assert paper.damaged_files(str(report), after) == []


@RENDERS
def test_damaged_manifest_is_rewritten(report, computes):
    before = _manifest(report)
    for text in ("{\"format\": \"rinscov-report-man", json.dumps({"key": _key(), "html": "index.html"})):
        (report / "manifest.json").write_text(text)     # truncated; the format before content hashes
        paper.build("paper", out_dir=str(report), progress=False)
        assert _manifest(report) == before
    assert computes == []


@RENDERS
def test_other_key_recomputes(report, computes, monkeypatch):
    monkeypatch.setattr(paper, "cache_key", lambda extra=(): "0123456789abcdef")
    paper.build("paper", out_dir=str(report), progress=False)
    assert computes == [1]
    assert sorted(os.listdir(report / "cache")) == ["results-0123456789abcdef.json", "results-0123456789abcdef.npz"]


# ------------------------------------------------- caches that are not used
class _Payload:
    """Unpickling this creates the file ``marker``: code run by a load."""

    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def _damage(kind, js, npz, marker):
    good_js, good_npz = open(js, "rb").read(), open(npz, "rb").read()
    doc = json.loads(good_js)

    def with_npz(raw):
        with open(npz, "wb") as fh:
            fh.write(raw)
        doc["arrays"]["sha256"] = hashlib.sha256(raw).hexdigest()
        with open(js, "w") as fh:
            json.dump(doc, fh)
    payload = pickle.dumps(_Payload(marker))
    if kind == "missing json":
        os.unlink(js)
    elif kind == "missing npz":
        os.unlink(npz)
    elif kind == "empty json":
        open(js, "wb").close()
    elif kind == "truncated json":
        with open(js, "wb") as fh:
            fh.write(good_js[: len(good_js) // 2])
    elif kind == "truncated npz":
        with open(npz, "wb") as fh:
            fh.write(good_npz[:-100])
    elif kind == "garbage":
        with open(js, "wb") as fh:
            fh.write(os.urandom(2000))
    elif kind == "other version":
        doc["version"] = 99
        with open(js, "w") as fh:
            json.dump(doc, fh)
    elif kind == "other key":
        doc["key"] = "0123456789abcdef"
        with open(js, "w") as fh:
            json.dump(doc, fh)
    elif kind == "edited npz":
        with open(npz, "r+b") as fh:
            fh.seek(len(good_npz) // 2)
            fh.write(b"\x00\x01\x02\x03")
    elif kind == "unknown node":
        doc["data"] = {"t": "import", "module": "os", "name": "system"}
        with open(js, "w") as fh:
            json.dump(doc, fh)
    elif kind == "missing fields":
        doc["data"] = {"t": "dict", "items": [["version", "1"]]}
        with open(js, "w") as fh:
            json.dump(doc, fh)
    elif kind == "pickle as json":
        with open(js, "wb") as fh:
            fh.write(payload)
    elif kind == "pickle as npz":
        with_npz(payload)                               # with its hash, as an attacker would write it
    elif kind == "npy pickle":
        buf = io.BytesIO()
        np.save(buf, np.array([_Payload(marker)], dtype=object), allow_pickle=True)
        with_npz(buf.getvalue())
    elif kind == "object array in npz":
        buf = io.BytesIO()
        np.savez(buf, a0=np.array([_Payload(marker)], dtype=object), allow_pickle=True)
        with_npz(buf.getvalue())
    else:
        raise ValueError(kind)


DAMAGE = ["missing json", "missing npz", "empty json", "truncated json", "truncated npz", "garbage",
          "other version", "other key", "edited npz", "unknown node", "missing fields", "pickle as json",
          "pickle as npz", "npy pickle", "object array in npz"]


@pytest.mark.parametrize("kind", DAMAGE)
def test_unusable_cache_is_ignored_without_running_code(report, kind, tmp_path, no_pickle):
    js, npz = _cache(report)
    marker = tmp_path / "code-ran"
    _damage(kind, js, npz, str(marker))
    assert paper.load_cache(str(report / "cache"), _key()) is None
    assert no_pickle == [] and not marker.exists()


@RENDERS
@pytest.mark.parametrize("kind", ["truncated json", "pickle as npz"])
def test_build_recomputes_over_an_unusable_cache(report, kind, tmp_path, computes, no_pickle):
    before = _manifest(report)
    js, npz = _cache(report)
    marker = tmp_path / "code-ran"
    _damage(kind, js, npz, str(marker))
    paper.build("paper", out_dir=str(report), progress=False)
    assert computes == [1] and no_pickle == [] and not marker.exists()
    assert _manifest(report)["outputs"] == before["outputs"]
    assert paper.load_cache(str(report / "cache"), _key()) is not None


@RENDERS
def test_a_pickled_cache_of_the_old_format_is_ignored_and_removed(report, tmp_path, computes, no_pickle):
    marker = tmp_path / "code-ran"
    js, npz = _cache(report)
    os.unlink(js)
    os.unlink(npz)
    old = report / "cache" / f"results-{_key()}.pkl"
    old.write_bytes(pickle.dumps(_Payload(str(marker))))
    paper.build("paper", out_dir=str(report), progress=False)
    assert computes == [1] and no_pickle == [] and not marker.exists()
    assert not old.exists() and os.path.exists(js) and os.path.exists(npz)


def test_loading_a_good_cache_never_calls_pickle(report, results, no_pickle):
    _same(paper.load_cache(str(report / "cache"), _key()), results)
    assert no_pickle == []


@RENDERS
def test_cached_results_that_do_not_render_are_recomputed(report, computes, results):
    before = _manifest(report)
    broken = dict(results, linear={})                   # well-formed data, not what render needs
    paper.save_cache(str(report / "cache"), _key(), broken)
    os.unlink(report / "index.html")
    paper.build("paper", out_dir=str(report), progress=False)
    assert computes == [1]
    assert _manifest(report)["outputs"] == before["outputs"]
    _same(paper.load_cache(str(report / "cache"), _key()), results)


# the command line, with the report's last write (the manifest) stopping half-way
SLOW_MANIFEST = """
import os, sys, time
import rinscov.atomic
from rinscov.cli.main import main

fast = rinscov.atomic.write_atomic

def write_atomic(path, data):
    if os.path.basename(path) != "manifest.json":
        return fast(path, data)
    raw = data.encode() if isinstance(data, str) else data
    def write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(raw[: len(raw) // 2])
            fh.flush()
            print("writing", flush=True)
            time.sleep(60)
            fh.write(raw[len(raw) // 2:])
    return rinscov.atomic.atomic_write(path, write)

rinscov.atomic.write_atomic = write_atomic       # before rinscov.report imports it
sys.exit(main(sys.argv[1:]))
"""


@RENDERS
def test_sigterm_during_the_final_write_leaves_the_report_whole(report, tmp_path, computes):
    driver = tmp_path / "driver.py"
    driver.write_text(SLOW_MANIFEST)
    before = (report / "manifest.json").read_bytes()
    os.unlink(report / "fig12_position.png")
    env = {**os.environ, "PYTHONPATH": ROOT + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen([sys.executable, str(driver), "report", "paper", "--out", str(report), "--quiet"],
                            cwd=ROOT, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline() == "writing\n", proc.communicate(timeout=60)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143 and "Traceback" not in err, err
    temporaries = [os.path.join(dp, f) for dp, _, fs in os.walk(report) for f in fs if ".tmp" in f]
    assert temporaries == []
    assert (report / "manifest.json").read_bytes() == before       # the old manifest, whole
    man = _manifest(report)
    assert paper.damaged_files(str(report), man) == []           # the figure was restored before the signal
    paper.build("paper", out_dir=str(report), progress=False)
    assert computes == [] and (report / "manifest.json").read_bytes() == before
