"""Result objects of truth runs and their files (NetCDF, MATLAB .mat).

Files are written atomically: to a temporary file in the target's directory,
flushed to disk, then moved over the target with :func:`os.replace`, so a
failed write never leaves a truncated file and never destroys an existing
one.  The format follows the extension: ``.nc`` (NetCDF-4 through xarray and
h5netcdf when h5py is importable, otherwise NetCDF-3 through xarray's scipy
engine; xarray reads both) or ``.mat`` (:func:`scipy.io.savemat`).
Metadata (the configuration, seeds, versions) travel as a JSON string
attribute ``metadata_json``.
"""
import datetime
import json
import os
import platform
from collections.abc import Hashable, Iterable, Mapping
from dataclasses import dataclass, field
from importlib import metadata as _ilm
from typing import TYPE_CHECKING, Any, Literal, Self

import numpy as np
from numpy.typing import ArrayLike

from ..atomic import atomic_write
from ..checks import FloatArray
from ..errors import RinscovError
from .config import TruthConfig, to_jsonable

if TYPE_CHECKING:
    import xarray as xr

    from .consistency import NeesResult

AXES = ("E", "N", "U")
STATES = ("pos_E", "pos_N", "pos_U", "vel_E", "vel_N", "vel_U", "att_E", "att_N", "att_U")
"""Error states of Monte Carlo results: position (m), velocity (m/s), attitude phi (rad), ENU."""
FORMATS = (".nc", ".mat")


class ResultFileError(RinscovError):
    """A result file that cannot be written or read."""


def _version(pkg: str) -> str:
    try:
        return _ilm.version(pkg)
    except _ilm.PackageNotFoundError:
        return "not installed"


def versions() -> dict[str, str]:
    """Versions of rinscov and of the libraries that shape the numbers."""
    from .. import __version__
    out = {"rinscov": __version__, "python": platform.python_version()}
    for p in ("numpy", "scipy", "numba", "xarray", "h5netcdf"):
        out[p] = _version(p)
    return out


def run_metadata(config: TruthConfig, seed_sequence: np.random.SeedSequence, **extra: object) -> dict[str, Any]:
    """Metadata dict of a run: configuration, seed, versions, time stamp."""
    md: dict[str, Any] = {"config": to_jsonable(config),
          "seed_entropy": str(seed_sequence.entropy),
          "seed_spawn_key": list(int(k) for k in seed_sequence.spawn_key),
          "versions": versions(),
          "created_utc": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")}
    md.update({k: to_jsonable(v) for k, v in extra.items()})
    return md


def _format(path: str | os.PathLike[str]) -> str:
    ext = os.path.splitext(os.fspath(path))[1].lower()
    if ext not in FORMATS:
        raise ResultFileError(f"{path}: unknown result format {ext!r}; use one of {', '.join(FORMATS)}")
    return ext


def netcdf_engine() -> Literal["h5netcdf", "scipy"]:
    """``"h5netcdf"`` (NetCDF-4) when h5netcdf and its HDF5 backend h5py are
    installed (the optional ``rinscov[netcdf4]``), else ``"scipy"`` (NetCDF-3)."""
    return "h5netcdf" if _have_netcdf4() else "scipy"


def _have_netcdf4() -> bool:
    import importlib.util
    return all(importlib.util.find_spec(m) is not None for m in ("h5netcdf", "h5py"))


def _write_netcdf(ds: "xr.Dataset", tmp: str) -> None:
    ds.to_netcdf(tmp, engine=netcdf_engine())


def _write_mat(d: Mapping[str, Any], tmp: str) -> None:
    from scipy.io import savemat
    savemat(tmp, d, do_compression=True)


@dataclass
class TruthResult:
    """Errors of one truth run (computed minus true), at the output times.

    Attributes
    ----------
    time : (n,) s
    position_error : (n, 3) m, ENU (E and N along the ellipsoid at the true
        position, U height)
    velocity_error : (n, 3) m/s, ENU
    attitude_error : (n, 3) rad, ``phi`` with ``C_n'b = (I - [phi x]) C_nb``
    lat_error, lon_error : (n,) rad
    metadata : dict (configuration, seeds, versions, wall time)
    """
    time: FloatArray
    position_error: FloatArray
    velocity_error: FloatArray
    attitude_error: FloatArray
    lat_error: FloatArray
    lon_error: FloatArray
    metadata: dict[str, Any] = field(default_factory=dict)

    @property
    def states(self) -> FloatArray:
        """(n, 9) position, velocity, attitude errors in :data:`STATES` order."""
        return np.concatenate([self.position_error, self.velocity_error, self.attitude_error], axis=1)

    def horizontal_position_error(self) -> FloatArray:
        """Horizontal position error magnitude, m, (n,)."""
        return np.hypot(self.position_error[:, 0], self.position_error[:, 1])

    def to_xarray(self) -> "xr.Dataset":
        import xarray as xr
        ax = {"time": ("time", self.time, {"units": "s"}), "axis": ("axis", list(AXES))}
        ds = xr.Dataset(
            {"position_error": (("time", "axis"), self.position_error, {"units": "m"}),
             "velocity_error": (("time", "axis"), self.velocity_error, {"units": "m/s"}),
             "attitude_error": (("time", "axis"), self.attitude_error,
                                {"units": "rad", "definition": "C_n'b = (I - [phi x]) C_nb"}),
             "lat_error": ("time", self.lat_error, {"units": "rad"}),
             "lon_error": ("time", self.lon_error, {"units": "rad"})},
            coords=ax)
        ds.attrs.update({"title": "rinscov truth simulation", "metadata_json": json.dumps(self.metadata)})
        return ds

    def to_dict(self) -> dict[str, Any]:
        return {"time": self.time, "position_error": self.position_error,
                "velocity_error": self.velocity_error, "attitude_error": self.attitude_error,
                "lat_error": self.lat_error, "lon_error": self.lon_error,
                "metadata_json": json.dumps(self.metadata)}

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write to ``path`` (``.nc`` or ``.mat``), atomically."""
        if _format(path) == ".nc":
            ds = self.to_xarray()
            atomic_write(path, lambda tmp: _write_netcdf(ds, tmp))
        else:
            d = self.to_dict()
            atomic_write(path, lambda tmp: _write_mat(d, tmp))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Self:
        """Read a file written by :meth:`save`."""
        d = _read(path)
        return cls(**{k: d[k] for k in ("time", "position_error", "velocity_error", "attitude_error",
                                        "lat_error", "lon_error")}, metadata=d["metadata"])


def _read(path: str | os.PathLike[str]) -> dict[Hashable, Any]:
    ext = _format(path)
    if not os.path.exists(path):
        raise ResultFileError(f"{path}: no such file")
    if ext == ".nc":
        import xarray as xr
        with open(path, "rb") as fh:
            magic = fh.read(4)
        engine = "scipy" if magic[:3] == b"CDF" else "h5netcdf"
        if engine == "h5netcdf" and not _have_netcdf4():
            raise ResultFileError(f"{path}: a NetCDF-4 file; reading it needs h5netcdf and h5py, an optional "
                                  "part: pip install 'rinscov[netcdf4]'")
        with xr.open_dataset(path, engine=engine) as ds:
            ds.load()
            out = {k: ds[k].values for k in ds.data_vars}
            out.update({k: ds[k].values for k in ds.coords})
            out["metadata"] = json.loads(ds.attrs.get("metadata_json", "{}"))
        return out
    from scipy.io import loadmat
    raw = loadmat(path, squeeze_me=False)
    out = {k: v for k, v in raw.items() if not k.startswith("__")}
    for k, v in list(out.items()):
        if k == "metadata_json":
            continue
        if v.dtype.kind in "fiu" and v.ndim == 2 and 1 in v.shape and k in _VECTORS:
            out[k] = v.ravel()
    out["metadata"] = json.loads(str(np.asarray(out.pop("metadata_json")).ravel()[0]))
    return out


_VECTORS = ("time", "lat_error", "lon_error", "seeds")


@dataclass
class MonteCarloResult:
    """Errors of N truth runs with randomly drawn sensor errors.

    Attributes
    ----------
    time : (n_t,) s
    errors : (n_runs, n_t, 9) in :data:`STATES` order (m, m/s, rad)
    parameters : (n_runs, n_imu, 30) drawn constant error parameters
        (gyro then accel, :data:`rinscov.imu.PARAMETERS` order each)
    metadata : dict
    extra : tuple, what a Monte Carlo's runner kept per run (empty without
        one; not written to files)
    """
    time: FloatArray
    errors: FloatArray
    parameters: FloatArray
    metadata: dict[str, Any] = field(default_factory=dict)
    extra: tuple[Any, ...] = ()

    @property
    def n_runs(self) -> int:
        return self.errors.shape[0]

    @property
    def final(self) -> FloatArray:
        """(n_runs, 9) errors at the last output time."""
        return self.errors[:, -1]

    def covariance(self, index: int = -1, about_mean: bool = False) -> FloatArray:
        """Sample covariance of the errors at output ``index`` (9, 9).

        About zero by default (the drawn errors have zero mean, so this is
        the estimate a zero-mean linear covariance is compared with); with
        ``about_mean`` the usual unbiased estimate about the sample mean.
        """
        x = self.errors[:, index]
        if about_mean:
            return np.cov(x, rowvar=False)
        return x.T @ x / len(x)

    def covariance_series(self) -> FloatArray:
        """(n_t, 9, 9) sample covariance about zero at every output time."""
        return np.einsum("rti,rtj->tij", self.errors, self.errors) / self.n_runs

    def nees(self, reference: ArrayLike, index: int = -1, states: Iterable[str | int] | None = None,
             alpha: float = 0.05) -> "NeesResult":
        """NEES consistency of the final (or ``index``) errors against a
        reference covariance (see :func:`rinscov.truth.consistency.nees`)."""
        from .consistency import nees
        sel = list(range(9)) if states is None else [STATES.index(s) if isinstance(s, str) else s for s in states]
        return nees(self.errors[:, index][:, sel], reference, alpha=alpha)

    def to_xarray(self) -> "xr.Dataset":
        import xarray as xr
        ds = xr.Dataset(
            {"errors": (("run", "time", "state"), self.errors),
             "parameters": (("run", "imu", "parameter"), self.parameters)},
            coords={"time": ("time", self.time, {"units": "s"}), "state": ("state", list(STATES)),
                    "run": np.arange(self.n_runs)})
        ds.attrs.update({"title": "rinscov truth Monte Carlo", "metadata_json": json.dumps(self.metadata),
                         "units": "pos m, vel m/s, att rad"})
        return ds

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write to ``path`` (``.nc`` or ``.mat``), atomically."""
        if _format(path) == ".nc":
            ds = self.to_xarray()
            atomic_write(path, lambda tmp: _write_netcdf(ds, tmp))
        else:
            d = {"time": self.time, "errors": self.errors, "parameters": self.parameters,
                 "states": np.array(STATES, dtype=object), "metadata_json": json.dumps(self.metadata)}
            atomic_write(path, lambda tmp: _write_mat(d, tmp))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Self:
        d = _read(path)
        return cls(time=d["time"], errors=d["errors"], parameters=d["parameters"], metadata=d["metadata"])
