"""The pinned floors in constraints/floors.txt are setup.cfg's declared
minimums, entry for entry, so that `make test-floors` tests what setup.cfg
promises."""
import configparser
import os
import re

from packaging.version import Version

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
FLOORS = os.path.join(ROOT, "constraints", "floors.txt")

REQUIREMENT = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)(\[[A-Za-z0-9,._ -]*\])?\s*>=\s*(\S+)$")
OPTIONAL_EXTRAS = ("netcdf4", "cluster")
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)==(\S+)$")


def _canonical(name):
    return re.sub(r"[-_.]+", "-", name).lower()


def _install_requires():
    cfg = configparser.ConfigParser()
    cfg.read(os.path.join(ROOT, "setup.cfg"))
    lines = cfg["options"]["install_requires"].splitlines()
    for extra in OPTIONAL_EXTRAS:   # the optional parts are held to their floors too
        lines += cfg["options.extras_require"][extra].splitlines()
    return [line.strip() for line in lines if line.strip() and not line.strip().startswith("#")]


def _pins():
    with open(FLOORS) as f:
        return [line.split("#", 1)[0].strip() for line in f if line.split("#", 1)[0].strip()]


def test_every_dependency_declares_a_floor():
    bad = [r for r in _install_requires() if not REQUIREMENT.match(r)]
    assert not bad, f"install_requires entries without a plain 'name>=floor': {bad}"


def test_pins_are_the_declared_floors():
    declared = {}
    for r in _install_requires():
        m = REQUIREMENT.match(r)
        if m:
            declared[_canonical(m.group(1))] = Version(m.group(3))
    pinned = {}
    for p in _pins():
        m = PIN.match(p)
        assert m, f"{FLOORS}: {p!r} is not 'name==version'"
        name = _canonical(m.group(1))
        assert name not in pinned, f"{FLOORS}: {name} pinned twice"
        pinned[name] = Version(m.group(2))
    diff = {n: (str(declared.get(n)), str(pinned.get(n)))
            for n in sorted(set(declared) | set(pinned)) if declared.get(n) != pinned.get(n)}
    assert not diff, ("setup.cfg floors and constraints/floors.txt disagree "
                      f"(package: (setup.cfg, floors.txt)): {diff}")
