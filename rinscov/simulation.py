"""Truth simulations of scenarios: the bridge from a linear-analysis
:class:`~rinscov.scenario.Scenario` to a :class:`~rinscov.truth.config.TruthConfig`.

Both layers describe the same vehicle (rest, or a rhumb line with attitude
oscillation), the same mounts and fusion policy, the same lever arms
(``Scenario.lever_arms``: where the IMUs and the log sit, and what the
navigation compensates) and the same ``fixed`` (aided), ``free`` or
``damped`` (second- or third-order depth/baro loop, its time constant,
damping ratio and order) vertical channel.
"""
import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from .scenario import Scenario, ScenarioError
from .truth.config import TruthConfig

DEFAULT_RATE_HZ = 100.0


def config_from_scenario(sc: Scenario, sample_rate: float | None = None, noise: bool = True, seed: int = 0,
                         duration: float | None = None, output_interval: float | None = None,
                         algorithm: str = "two-sample") -> TruthConfig:
    """The :class:`TruthConfig` of a scenario.

    Parameters
    ----------
    sc : Scenario
    sample_rate : float, Hz (default 100)
    noise : bool, include the white noises and other stochastic terms
    seed : int, root seed
    duration : float, s, or None (the scenario's)
    output_interval : float, s, or None (the scenario's output step, 60 s)
    algorithm : {"two-sample", "three-sample"}, the navigator's coning and
        sculling algorithm (:class:`rinscov.truth.config.TruthConfig`)
    """
    rate = float(DEFAULT_RATE_HZ if sample_rate is None else sample_rate)
    dur = float(sc.duration if duration is None else duration)
    out = float(output_interval if output_interval is not None else (sc.output_step or 60.0))
    if not (rate > 0 and dur > 0 and out > 0):
        raise ScenarioError(f"scenario {sc.name!r}: sample rate, duration and output interval must be "
                            f"positive, got {rate} Hz, {dur} s, {out} s")
    # whole numbers of samples and of output intervals
    out = max(round(out * rate), 1) / rate
    dur = math.floor(dur / out + 1e-9) * out
    if dur < sc.duration:
        sc = replace(sc, navigation=sc.navigation.until(dur))     # the phases after the end are not reached
    cfg = TruthConfig.from_scenario(sc, duration=dur, sample_rate=rate, output_interval=out, seed=seed, noise=noise)
    return cfg if algorithm == cfg.algorithm else cfg.replace(algorithm=algorithm)


def truth_of_scenario(sc: Scenario, sample_rate: float = 10.0, noise: bool = False, seed: int = 0,
                      duration: float | None = None, output_interval: float | None = None,
                      progress: Callable[[int, int], object] | None = None,
                      algorithm: str = "two-sample") -> dict[str, Any]:
    """One truth run of a scenario as plain arrays.

    Parameters
    ----------
    sc, sample_rate, noise, seed, duration, output_interval, algorithm : as in
        :func:`config_from_scenario`.  ``sc`` Scenario; ``sample_rate`` Hz;
        ``noise`` bool; ``seed`` int; ``duration`` and ``output_interval`` s
        or None; ``algorithm`` str.
    progress : callable or None
        Passed to :func:`rinscov.truth.simulate.simulate`.

    Returns
    -------
    dict with ``t`` (n,) s and ``y`` (n, 9): position (m), velocity (m/s),
    attitude phi (rad) errors, ENU, in the order of
    :data:`rinscov.linear.errormodel.OUTPUTS`; ``meta`` the run's metadata.
    """
    from .truth.simulate import simulate
    cfg = config_from_scenario(sc, sample_rate=sample_rate, noise=noise, seed=seed, duration=duration,
                               output_interval=output_interval, algorithm=algorithm)
    r = simulate(cfg, progress=progress)
    return {"t": r.time, "y": r.states, "meta": r.metadata}
