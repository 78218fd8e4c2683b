"""Clean ends on signals: SIGTERM during a write leaves no temporary file and
the old file whole; SIGTERM or Ctrl-C to a Monte Carlo ends its worker
processes with it; a finished Monte Carlo leaves no defunct process, and no
process at all once its pool is shut down (as at exit)."""
import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

from rinscov.earth import DEG, DEG_PER_H
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.truth import TruthConfig, monte_carlo, montecarlo

from conftest import ROOT

ENV = {**os.environ, "PYTHONPATH": ROOT + os.pathsep + os.environ.get("PYTHONPATH", "")}

# the command line with a writer that stops half-way through its file
SLOW_WRITER = """
import sys, time
import rinscov.atomic
from rinscov.cli.main import main

def slow_write_atomic(path, data):
    raw = data.encode() if isinstance(data, str) else data
    def write(tmp):
        with open(tmp, "wb") as fh:
            fh.write(raw[: len(raw) // 2])
            fh.flush()
            print("writing", flush=True)
            time.sleep(60)
            fh.write(raw[len(raw) // 2:])
    return rinscov.atomic.atomic_write(path, write)

rinscov.atomic.write_atomic = slow_write_atomic
sys.exit(main(sys.argv[1:]))
"""

# the command line, the machine counted as idle: the worker rule then depends on the work only
# (6 runs x 12 h at 100 Hz of two IMUs pay for two workers), not on what else runs meanwhile
IDLE_MACHINE = """
import faulthandler, signal, sys
from rinscov.truth import montecarlo
from rinscov.cli.main import main

faulthandler.register(signal.SIGUSR1, all_threads=True)     # the test asks where it is stuck
# Ctrl-C as a terminal gives it: a suite started in the background (nohup, 'cmd &' in a
# non-interactive shell) hands its children SIGINT ignored, and Python then keeps ignoring it
signal.signal(signal.SIGINT, signal.default_int_handler)

montecarlo._free_cores = lambda cpus, interval=0.1: float(cpus)
if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
"""


def _temporaries(d):
    return [f for f in os.listdir(d) if f.startswith(".") and ".tmp" in f]


def test_sigterm_during_a_write_leaves_no_temporary_file(tmp_path):
    driver = tmp_path / "driver.py"
    driver.write_text(SLOW_WRITER)
    out = tmp_path / "out"
    out.mkdir()
    target = out / "gate.xml"
    target.write_text("old contents")
    proc = subprocess.Popen([sys.executable, str(driver), "check", os.path.join("models", "schemes",
                             "six_position.toml"), "--junit", str(target)], cwd=ROOT, env=ENV,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline() == "writing\n", proc.communicate(timeout=30)
        assert len(_temporaries(out)) == 1            # half a file, beside the target
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 143, err
    assert "rinscov: terminated" in err and "Traceback" not in err
    assert _temporaries(out) == []
    assert target.read_text() == "old contents"


def _cmdline(p):
    try:
        return " ".join(p.cmdline())
    except psutil.Error:
        return ""


def _alive(p):
    try:
        return p.is_running() and p.status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def _ignores_sigint(pid):
    """The worker initializer has run (Linux: the SigIgn mask of /proc)."""
    try:
        with open(f"/proc/{pid}/status") as fh:
            mask = next(int(line.split()[1], 16) for line in fh if line.startswith("SigIgn:"))
    except (OSError, StopIteration):
        return False
    return bool(mask & (1 << (signal.SIGINT - 1)))


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("how", ["sigterm", "ctrl-c"])
def test_interrupted_monte_carlo_ends_its_workers(how, tmp_path):
    driver = tmp_path / "driver.py"
    driver.write_text(IDLE_MACHINE)
    # many short runs (40 x 12 h, about 30 s): still running when its workers
    # are up, even where they start slowly (a loaded machine) while this
    # process runs runs itself meanwhile; and a run in this process, which a
    # signal cannot cut short, ends within a second or so
    cmd = [sys.executable, str(driver), "simulate", os.path.join("models", "scenarios", "paper_joint.toml"),
           "--monte-carlo", "40", "--duration", "12h", "--workers", "2", "--quiet"]
    proc = subprocess.Popen(cmd, cwd=ROOT, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=True)       # its own process group, as a terminal gives it
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 180
        while True:
            workers = [p for p in parent.children(recursive=True) if "spawn_main" in _cmdline(p)]
            if len(workers) == 2 and all(_ignores_sigint(p.pid) for p in workers):
                break
            assert proc.poll() is None, proc.communicate()
            assert time.monotonic() < deadline, "no worker processes"
            time.sleep(0.2)
        everyone = parent.children(recursive=True)        # workers and multiprocessing's resource tracker
        t0 = time.monotonic()
        if how == "sigterm":
            proc.send_signal(signal.SIGTERM)              # to the parent only
        else:
            os.killpg(proc.pid, signal.SIGINT)            # Ctrl-C: the whole process group
        try:
            _, err = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            states = {p.pid: (p.status() if _alive(p) else "ended") for p in everyone}
            proc.send_signal(signal.SIGUSR1)              # the driver prints the stack of every thread
            time.sleep(1.0)
            os.killpg(proc.pid, signal.SIGKILL)
            _, err = proc.communicate()
            # as a warning: pytest's summary shows it even for this expected failure (the defect is open)
            import warnings
            warnings.warn(f"signal test: not ended 10 s after {how}; children {states}; stacks:\n{err}",
                          stacklevel=1)
            pytest.fail(f"not ended 10 s after the signal; children {states}; stacks:\n{err}")
        _, alive = psutil.wait_procs(everyone, timeout=max(0.5, 10 - (time.monotonic() - t0)))
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    assert proc.returncode == (143 if how == "sigterm" else 130), err
    assert [p.pid for p in alive if _alive(p)] == []
    assert "Traceback" not in err, "\n" + err


def _zombie_children(pid):
    """Defunct children of ``pid``, from /proc (state Z)."""
    out = []
    for task in os.listdir(f"/proc/{pid}/task"):
        try:
            with open(f"/proc/{pid}/task/{task}/children") as fh:
                kids = [int(c) for c in fh.read().split()]
        except OSError:
            continue
        for c in kids:
            try:
                with open(f"/proc/{c}/stat") as fh:
                    state = fh.read().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if state == "Z":
                out.append(c)
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_finished_monte_carlo_leaves_no_process(monkeypatch):
    monkeypatch.setattr(montecarlo, "choose_workers", lambda n_runs, run_s, workers=None, **kw: workers or 2)
    sig = ImuErrors("sig", gyro=SensorErrors(bias=[0.01 * DEG_PER_H, 0.01 * DEG_PER_H, 0.0]))
    cfg = TruthConfig(imus=(sig,), latitude=30 * DEG, duration=600.0, sample_rate=5.0, output_interval=300.0,
                      noise=False)
    me = psutil.Process()
    montecarlo.shutdown_pool()
    before = {p.pid for p in me.children(recursive=True)}
    for _ in range(2):
        res = monte_carlo(cfg, 3, workers=2, seed=1)
        assert res.metadata["executed_on"] == "processes:2"
        assert _zombie_children(os.getpid()) == []
        new = [p for p in me.children(recursive=True) if p.pid not in before]
        # the two started workers wait for the next Monte Carlo, and nothing is defunct
        assert len([p for p in new if "spawn_main" in _cmdline(p)]) == 2
        assert [p.pid for p in new if not _alive(p)] == []
    montecarlo.shutdown_pool()
    assert _zombie_children(os.getpid()) == []
    new = [p for p in me.children(recursive=True) if p.pid not in before]
    # multiprocessing's resource tracker lives as long as this process; nothing else may stay, not even defunct
    left = [(p.pid, p.status(), _cmdline(p)) for p in new if "resource_tracker" not in _cmdline(p) or not _alive(p)]
    assert left == []
