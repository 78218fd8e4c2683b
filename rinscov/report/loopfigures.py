"""Figure of the horizontal (Schuler) loops: Bode plot of the velocity
response to the reference (log) error and step responses, per damping mode
(``rinscov loops --plot``).  It draws arrays computed by
:mod:`rinscov.linear.loops`; nothing here computes navigation numbers."""
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from .figures import COLORS, plt

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from ..checks import FloatArray

MODE_STYLES: dict[str, dict[str, Any]] = {"undamped": dict(color=COLORS[0], ls="-"),
                                          "internal": dict(color=COLORS[1], ls="--"),
                                          "external": dict(color=COLORS[2], ls="-.")}
"""Colour and dashes of each horizontal mode."""


def loop_figure(bode: Mapping[str, tuple["FloatArray", "FloatArray", "FloatArray"]],
                velocity_steps: Mapping[str, tuple["FloatArray", "FloatArray"]],
                position_steps: Mapping[str, tuple["FloatArray", "FloatArray"]],
                omega_s: float, modes: Sequence[str], title: str = "",
                accel_label: str = "1 ug", drift_label: str = "0.01 deg/h") -> "Figure":
    """Two by two panels: Bode magnitude and phase of ``dv / r`` (left), the
    velocity error after an accelerometer-bias step and the position error
    after a gyro-drift step (right); one line per mode, the legend below the
    panels.

    Parameters
    ----------
    bode : mode -> (frequency rad/s, magnitude (m/s)/(m/s), phase deg), the
        modes whose velocity responds to the reference (external only)
    velocity_steps : mode -> (time s, velocity error m/s)
    position_steps : mode -> (time s, position error m)
    omega_s : Schuler frequency, rad/s (a marker on the Bode axes)
    modes : the modes shown, in legend order
    title : figure title
    accel_label, drift_label : the step sizes, as printed in the titles
    """
    fig, axs = plt.subplots(2, 2, figsize=(11.0, 7.2))
    (a_mag, a_vel), (a_ph, a_pos) = axs
    for m in modes:
        st = MODE_STYLES.get(m, {})
        if m in bode:
            w, mag, ph = bode[m]
            a_mag.loglog(w, mag, lw=1.4, **st)
            a_ph.semilogx(w, ph, lw=1.4, **st)
        if m in velocity_steps:
            t, y = velocity_steps[m]
            a_vel.plot(np.asarray(t) / 3600.0, np.asarray(y), lw=1.4, **st)
        if m in position_steps:
            t, y = position_steps[m]
            a_pos.plot(np.asarray(t) / 3600.0, np.asarray(y) / 1000.0, lw=1.4, **st)
    silent = [m for m in modes if m not in bode]
    for a in (a_mag, a_ph):
        a.axvline(omega_s, color="0.5", lw=0.8, ls=":")
        a.grid(alpha=0.3, which="both")
    if not bode:
        for a in (a_mag, a_ph):
            a.set_xscale("log")
            a.set_xlim(omega_s / 100.0, omega_s * 100.0)
            a.set_yticks([])
    head = "velocity error per reference (log) error; dotted: Schuler frequency"
    if silent:
        head += f"\n{', '.join(silent)}: the log is not used (no response)"
    a_mag.set_title(head, fontsize=10)
    a_mag.set_ylabel("|dv / r| (m/s per m/s)")
    a_ph.set_ylabel("phase of dv / r (deg)")
    a_ph.set_xlabel("frequency (rad/s)")
    a_vel.set_title(f"velocity error after a {accel_label} accelerometer-bias step", fontsize=10)
    a_vel.set_ylabel("velocity error (m/s)")
    a_pos.set_title(f"position error after a {drift_label} gyro-drift step", fontsize=10)
    a_pos.set_ylabel("position error (km)")
    a_pos.set_xlabel("time (h)")
    for a in (a_vel, a_pos):
        a.grid(alpha=0.3)
        a.axhline(0.0, color="0.6", lw=0.6)
    from matplotlib.lines import Line2D
    handles = [Line2D([], [], lw=1.4, **MODE_STYLES.get(m, {})) for m in modes]
    fig.legend(handles, list(modes), loc="lower center", ncol=max(len(modes), 1), fontsize=9, frameon=False,
               title="horizontal mode", title_fontsize=9)
    if title:
        fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0.0, 0.07, 1.0, 0.97 if title else 1.0))
    return fig
