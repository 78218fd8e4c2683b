"""The built-in model files shipped inside the package (``rinscov/models``).

The IMU error sets, schemes, schedules and scenarios of the paper, and
the velocity logs (``aids/``: an EM log and a DVL), live in the package,
so that an installed rinscov (wheel or sdist) has them; the repository's
top-level ``models/`` is a link to the same folder, the one copy users
see.  ``rinscov models list`` shows them, ``rinscov models copy
DIR`` copies them out as a starting point for a user's own files (scenario
files name their IMU and scheme files relative to themselves, so the copy
works as it is).
"""
import importlib.resources
import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

from ..errors import RinscovError
from .tables import kind_of_data, read_toml

if TYPE_CHECKING:
    from ..scenario import Scenario

PAPER_SCENARIOS = {
    "4pos_2.2": ("2.2", "4-position, IMU of sec. 2.2", "paper_section_2_2_4pos.toml"),
    "6pos_2.2": ("2.2", "6-position, IMU of sec. 2.2", "paper_section_2_2_6pos.toml"),
    "4pos_imu1": ("4.1", "4-position, IMU 1", "paper_4pos_imu1.toml"),
    "6pos_imu1": ("4.1", "6-position, IMU 1", "paper_6pos_imu1.toml"),
    "6pos_imu2": ("4.1", "6-position, IMU 2", "paper_6pos_imu2.toml"),
    "joint_paper": ("4.1", "joint, policy paper", "paper_joint.toml"),
    "joint_hold": ("4.1", "joint, policy hold", "paper_joint_hold.toml"),
}
"""The paper's scenarios, one table for every user: ``key: (section, label,
file in scenarios/)`` (sections 2.2 and 4.1 of the paper)."""

FOLDERS = ("imu", "aids", "schemes", "scenarios")


def models_dir() -> Path:
    """The folder of the built-in models (a real directory on disk).

    Raises
    ------
    RinscovError
        When the package is imported from an archive that has no folder on
        disk (the built-in models must be files the loaders can open).
    """
    root = importlib.resources.files("rinscov") / "models"
    if not isinstance(root, Path) or not root.is_dir():
        raise RinscovError(f"the built-in models are not a folder on disk ({root}); install rinscov unpacked")
    return root


def path(*parts: str) -> str:
    """Absolute path of a built-in model file, e.g. ``path("schemes", "six_position.toml")``.

    Parameters
    ----------
    *parts : str
        Folder (``imu``, ``aids``, ``schemes``, ``scenarios``) and file name.
    """
    p = models_dir().joinpath(*parts)
    if not p.is_file():
        raise RinscovError(f"no built-in model {'/'.join(parts)!r}; 'rinscov models list' shows them")
    return str(p)


def listing() -> list[tuple[str, str, str]]:
    """Every built-in model as ``(relative path, kind, name)``, sorted.

    ``kind`` is the file's top table (``imu``, ``scheme``, ``schedule``,
    ``scenario``, ``log``) and ``name`` its ``name`` key.
    """
    root = models_dir()
    out = []
    for folder in FOLDERS:
        for p in sorted((root / folder).glob("*.toml")):
            data = read_toml(p)
            kind = kind_of_data(data, p)
            name = data[kind].get("name", "") if isinstance(data[kind], dict) else ""
            out.append((f"{folder}/{p.name}", kind, str(name)))
    # data files: Allan deviation curves for 'rinscov imu from-allan'
    for p in sorted((root / "allan").glob("*.csv")):
        out.append((f"allan/{p.name}", "allan data", p.stem))
    return out


def copy_to(dest: str | os.PathLike[str], overwrite: bool = False) -> list[str]:
    """Copy the built-in models into ``dest`` (created), keeping the folders.

    Parameters
    ----------
    dest : str or path-like
        Target folder; it receives ``imu/``, ``schemes/``, ``scenarios/``,
        ``aids/`` and ``allan/``.
    overwrite : bool
        Replace files that exist already; by default an existing file is an
        error and nothing is copied.

    Returns
    -------
    list of str, the files written.
    """
    dest = Path(dest)
    if dest.exists() and not dest.is_dir():
        raise RinscovError(f"{dest}: exists and is not a folder")
    files = [rel for rel, _, _ in listing()]
    clash = [rel for rel in files if (dest / rel).exists()]
    if clash and not overwrite:
        raise RinscovError(f"{dest}: {len(clash)} file(s) exist already (first: {clash[0]}); "
                           "use --overwrite to replace them")
    root = models_dir()
    written = []
    try:
        for rel in files:
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(root / rel, dest / rel)
            written.append(str(dest / rel))
    except OSError as exc:
        raise RinscovError(f"{dest}: cannot copy the models ({exc.strerror or exc})") from None
    return written


def paper_scenarios(directory: str | os.PathLike[str] | None = None, section: str = "4.1") -> dict[str, "Scenario"]:
    """The paper's scenarios of one section as ``{label: Scenario}`` (for
    :func:`rinscov.linear.budget.reproduction_table` the section 4.1 ones).

    Parameters
    ----------
    directory : str or path-like, optional
        Folder holding the scenario files; default the built-in
        ``scenarios`` folder.
    section : str
        ``"4.1"`` (two IMUs, the paper's comparison) or ``"2.2"``.
    """
    from .scenariofiles import load_scenario
    d = Path(directory) if directory is not None else models_dir() / "scenarios"
    return {label: load_scenario(d / f) for sec, label, f in PAPER_SCENARIOS.values() if sec == section}
