"""An installed rinscov works outside the checkout: the wheel carries the
built-in models, and `rinscov report paper` and `rinscov check` run from it.

The wheel is built from this checkout and installed without dependencies
into a fresh virtual environment in a temporary folder; the dependencies come
from the test environment through a path file (not its site folder, so the
editable install of the checkout is not seen).  Every command runs with the
temporary folder as working directory.
"""
import glob
import os
import subprocess
import sys
import sysconfig
import zipfile

import pytest

from conftest import ROOT

# one test process builds the paper report and the wheel (their fixtures are
# per session) when the suite runs on several (pytest-xdist --dist loadgroup)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("paper_report")]


def _run(cmd, cwd, timeout=900):
    r = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, timeout=timeout,
                       env={k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)})
    assert r.returncode == 0, f"{cmd} failed ({r.returncode}):\n{r.stdout[-2000:]}\n{r.stderr[-2000:]}"
    return r


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    """A clean copy of the checkout's sources (no build folder a previous build may have left, no
    virtual environments, no reports), as a user's download would be."""
    import shutil
    src = tmp_path_factory.mktemp("source") / "rinscov"
    shutil.copytree(ROOT, src, symlinks=True,
                    ignore=shutil.ignore_patterns(".venv*", ".git", "reports", "__pycache__", "*.egg-info", "build",
                                                  "dist", ".hypothesis"))
    return src


@pytest.fixture(scope="module")
def installed(tmp_path_factory, source):
    """(python, rinscov executable, working folder) of a fresh install of the wheel."""
    base = tmp_path_factory.mktemp("wheel")
    dist = base / "dist"
    _run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(source)],
         cwd=str(base))
    wheels = glob.glob(str(dist / "rinscov-*.whl"))
    assert len(wheels) == 1, wheels
    venv = base / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=str(base))
    py = str(venv / "bin" / "python")
    site = _run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], cwd=str(base)).stdout.strip()
    with open(os.path.join(site, "rinscov_test_deps.pth"), "w") as fh:
        fh.write(sysconfig.get_paths()["purelib"] + "\n")
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "-q", wheels[0]], cwd=str(base))
    work = base / "work"
    work.mkdir()
    return py, str(venv / "bin" / "rinscov"), str(work), wheels[0]


def test_wheel_carries_every_builtin_model(installed):
    *_, wheel = installed
    names = set(zipfile.ZipFile(wheel).namelist())
    ours = {os.path.relpath(p, ROOT).replace(os.sep, "/")
            for p in glob.glob(os.path.join(ROOT, "rinscov", "models", "*", "*.toml"))}
    assert ours and ours <= names
    assert "rinscov/py.typed" in names


def test_installed_package_is_not_the_checkout(installed):
    py, _, work, _ = installed
    where = _run([py, "-c", "import rinscov; print(rinscov.__file__)"], cwd=work).stdout.strip()
    assert not where.startswith(ROOT), where


def test_installed_check_and_models(installed):
    py, exe, work, _ = installed
    out = _run([exe, "models", "list"], cwd=work).stdout
    assert "scenarios/paper_joint.toml" in out
    assert "aids/em_log.toml" in out and "aids/dvl.toml" in out
    _run([exe, "models", "copy", "mine"], cwd=work)
    copied = {os.path.relpath(p, os.path.join(work, "mine"))
              for p in glob.glob(os.path.join(work, "mine", "*", "*.toml"))}
    assert copied == {os.path.relpath(p, os.path.join(ROOT, "models"))
                      for p in glob.glob(os.path.join(ROOT, "models", "*", "*.toml"))}
    assert len([p for p in copied if p.startswith("aids" + os.sep)]) == 2     # em_log.toml, dvl.toml
    schemes = sorted(glob.glob(os.path.join(work, "mine", "schemes", "*.toml")))
    assert len(schemes) == len(glob.glob(os.path.join(ROOT, "models", "schemes", "*.toml")))
    _run([exe, "validate", *sorted(glob.glob(os.path.join(work, "mine", "aids", "*.toml")))], cwd=work)
    r = _run([exe, "check", *schemes], cwd=work)
    assert " 0 failed" in r.stdout
    # the copied scenarios find their IMU and scheme files next to them
    _run([exe, "validate", *sorted(glob.glob(os.path.join(work, "mine", "scenarios", "*.toml")))], cwd=work)


def test_installed_report_paper(installed, paper_report):
    """The installed package builds the paper report.  Its cache key hashes the
    package's source and every built-in model file, so equal keys show that the
    wheel holds exactly the checkout's code and models; the report then takes
    the checkout's computed results from the cache (rendering them anew) instead
    of computing them a second time in the test session."""
    import shutil
    py, exe, work, _ = installed
    key = "from rinscov.report import paper; print(paper.cache_key())"
    ours = _run([sys.executable, "-c", key], cwd=ROOT).stdout.strip()
    assert _run([py, "-c", key], cwd=work).stdout.strip() == ours
    out = os.path.join(work, "paper")
    shutil.copytree(os.path.join(paper_report[0], "cache"), os.path.join(out, "cache"))
    _run([exe, "report", "paper", "--out", out, "--quiet"], cwd=work)
    assert os.path.getsize(os.path.join(out, "index.html")) > 10_000
    md = open(os.path.join(out, "report.md"), encoding="utf-8").read()
    ref = open(os.path.join(paper_report[0], "report.md"), encoding="utf-8").read()
    assert "n mile" in md
    assert _numbers(md) == _numbers(ref)


def _numbers(text):
    """The report's lines but the time-stamped ones."""
    return [ln for ln in text.splitlines() if "UTC" not in ln]


def test_sdist_carries_every_builtin_model(source):
    """The source distribution too (pip builds wheels from it where no wheel fits)."""
    import tarfile
    src = source
    _run([sys.executable, "-c", "import sys; sys.argv = ['setup.py', '-q', 'sdist', '-d', 'dist']; "
          "from setuptools import setup; setup()"], cwd=str(src))
    (sdist,) = glob.glob(str(src / "dist" / "rinscov-*.tar.gz"))
    names = {n.split("/", 1)[1] for n in tarfile.open(sdist).getnames() if "/" in n}
    ours = {os.path.relpath(p, ROOT).replace(os.sep, "/")
            for p in glob.glob(os.path.join(ROOT, "rinscov", "models", "*", "*.toml"))}
    assert ours and ours <= names
    assert "rinscov/py.typed" in names
