"""Files: quantities with units (:mod:`.units`), safe TOML reading and the
checks loaders share (:mod:`.tables`), model files (:mod:`.modelfiles`),
velocity-aid files (:mod:`.aidfiles`), scenario files
(:mod:`.scenariofiles`), the built-in models
(:mod:`.builtin`) and atomic output (:mod:`.atomic`).

The border between the outside world and the SI floats of the numerics:
everything here reads or writes files; nothing numeric depends on it.
"""
import os
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from .tables import ModelFileError, kind_of, kind_of_data, read_toml

if TYPE_CHECKING:
    from ..aids import VelocityLog
    from ..imu import ImuErrors
    from ..scenario import Scenario
    from ..schemes import JointSchedule, Scheme

__all__ = ["ModelFileError", "kind_name", "kind_of", "kind_of_data", "load", "read_toml"]


def kind_name(obj: object) -> str:
    """The file kind (top table) a loaded model corresponds to: ``"imu"``,
    ``"scheme"``, ``"schedule"``, ``"scenario"`` or ``"log"``.

    Parameters
    ----------
    obj : ImuErrors, Scheme, JointSchedule, Scenario or VelocityLog
        What :func:`load` returned.
    """
    from ..aids import VelocityLog
    from ..imu import ImuErrors
    from ..scenario import Scenario
    from ..schemes import JointSchedule, Scheme
    for cls, name in ((ImuErrors, "imu"), (Scheme, "scheme"), (JointSchedule, "schedule"), (Scenario, "scenario"),
                      (VelocityLog, "log")):
        if isinstance(obj, cls):
            return name
    raise TypeError(f"not a loaded model file: {type(obj).__name__}")


def load(path: str | os.PathLike[str]) -> "ImuErrors | Scheme | JointSchedule | Scenario | VelocityLog":
    """Load any model file (read once); returns the dataclass of its kind.

    Parameters
    ----------
    path : str or path-like
        An ``[imu]``, ``[scheme]``, ``[schedule]``, ``[scenario]`` or
        ``[log]`` file (see :func:`rinscov.io.tables.kind_of`).

    Returns
    -------
    ImuErrors, Scheme, JointSchedule, Scenario or VelocityLog
    """
    from .aidfiles import load_log
    from .modelfiles import load_imu, load_schedule, load_scheme
    from .scenariofiles import load_scenario
    data = read_toml(path)
    loaders: dict[str, Callable[[str | os.PathLike[str], dict[str, Any]],
                                ImuErrors | Scheme | JointSchedule | Scenario | VelocityLog]]
    loaders = {"imu": load_imu, "scheme": load_scheme, "schedule": load_schedule, "scenario": load_scenario,
               "log": load_log}
    loader = loaders[kind_of_data(data, path)]
    return loader(path, data)
