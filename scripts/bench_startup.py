"""Start-up cost of the quick commands: wall time of ``rinscov integrals``
and ``rinscov check`` on a built-in scheme (median of ``--repeat`` runs in
fresh interpreters), beside that of ``python -c "import numpy"`` (the floor
every command pays) in the same run.

Usage: ``.venv/bin/python scripts/bench_startup.py [--repeat N]``
"""
import argparse
import os
import statistics
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SCHEME = os.path.join(ROOT, "models", "schemes", "six_position.toml")


def _wall(args, repeat):
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    a = ap.parse_args(argv)
    py = sys.executable
    base = _wall([py, "-c", "import numpy"], a.repeat)
    print(f"startup (median of {a.repeat}, wall)")
    print(f"  python -c 'import numpy'      {base:6.3f} s")
    for cmd in ("integrals", "check"):
        w = _wall([py, "-m", "rinscov.cli", cmd, SCHEME], a.repeat)
        print(f"  rinscov {cmd:<10} six_position {w:6.3f} s   ({w / base:4.1f} x numpy's import; target < 0.4 s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
