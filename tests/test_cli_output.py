"""What the commands print (issue 14 item 4): progress bars only on a
terminal, every requested time, round-off as 0, headers in words with
units, the explanations under the tables (docs/cli.md)."""
import fcntl
import os
import struct
import subprocess
import sys
import termios

from conftest import model

ENV = {**os.environ, "OPENBLAS_NUM_THREADS": "1",
       "PYTHONPATH": os.pathsep.join(p for p in (os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                                 os.environ.get("PYTHONPATH")) if p)}
SIX = model("scenarios", "paper_6pos_imu1.toml")


def run_cli(*args, stderr=subprocess.PIPE):
    """``python -m rinscov ARGS`` in a fresh process (stdout a pipe)."""
    return subprocess.run([sys.executable, "-m", "rinscov", *args], stdout=subprocess.PIPE, stderr=stderr,
                          env=ENV, timeout=120)


# ------------------------------------------------------------ progress bars
def test_no_progress_bar_updates_into_a_redirected_stderr():
    """stderr a pipe: not one bar redraw (carriage return), not even the
    bar's name; the table still goes to stdout."""
    r = run_cli("propagate", SIX, "--times", "10min,30min")
    assert r.returncode == 0, r.stderr
    assert b"\r" not in r.stderr and b"propagate:" not in r.stderr and b"%|" not in r.stderr
    assert b"paper-6pos-imu1" in r.stdout


def test_progress_bar_on_a_terminal_and_quiet_there():
    """stderr a terminal (a pseudo-terminal): the bar is drawn; with
    --quiet it is not."""
    def stderr_on_a_terminal(*args):
        master, slave = os.openpty()
        fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))  # tqdm draws nothing in 0 columns
        proc = subprocess.Popen([sys.executable, "-m", "rinscov", *args], stdout=subprocess.PIPE, stderr=slave,
                                env=ENV)
        os.close(slave)
        chunks = []
        while True:                     # read while it runs: the terminal's buffer is not kept after it ends
            try:
                data = os.read(master, 65536)
            except OSError:             # EIO: every writer has closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        os.close(master)
        proc.communicate(timeout=120)
        assert proc.returncode == 0
        return b"".join(chunks)
    err = stderr_on_a_terminal("propagate", SIX, "--times", "10min,30min")
    assert b"propagate:" in err and b"\r" in err
    assert b"propagate:" not in stderr_on_a_terminal("propagate", SIX, "--times", "10min,30min", "--quiet")


def test_report_stages_draw_no_bar_when_stderr_is_not_a_terminal(capsys):
    from rinscov.report.paper import _Stages
    stages = _Stages(["a", "b"], enabled=True)         # capsys: stderr is not a terminal
    assert stages.bar is None
    stages.step("a")
    stages.close()
    assert capsys.readouterr().err == ""
