"""Result files of the truth simulator: round trips, metadata, atomic writes."""
import json
import os

import numpy as np
import pytest

from rinscov.atomic import OutputError
from rinscov.earth import DEG
from rinscov.imu import ImuErrors, SensorErrors
from rinscov.truth import MonteCarloResult, ResultFileError, TruthConfig, TruthResult, simulate
from rinscov.truth import results as R


@pytest.fixture(scope="module")
def result():
    imu = ImuErrors("r", gyro=SensorErrors(bias=1e-8, white=1e-7), accel=SensorErrors(bias=1e-4))
    return simulate(TruthConfig(imus=(imu,), latitude=30 * DEG, duration=120.0, sample_rate=10.0,
                                output_interval=10.0, seed=123))


@pytest.mark.parametrize("ext", [".nc", ".mat"])
def test_round_trip_with_metadata(tmp_path, result, ext):
    p = tmp_path / ("run" + ext)
    result.save(p)
    back = TruthResult.load(p)
    for k in ("time", "position_error", "velocity_error", "attitude_error", "lat_error", "lon_error"):
        assert np.array_equal(getattr(back, k), getattr(result, k)), k
    md = back.metadata
    assert md["config"]["type"] == "TruthConfig" and md["config"]["sample_rate"] == 10.0
    assert md["seed_entropy"] == "123"
    assert {"rinscov", "numpy", "numba"} <= set(md["versions"])
    assert [f for f in os.listdir(tmp_path) if f.startswith(".")] == []      # no temporary left


def test_metadata_records_fresh_entropy(result):
    r = simulate(TruthConfig(imus=(ImuErrors("z"),), duration=1.0, sample_rate=10.0, output_interval=1.0))
    ent = int(r.metadata["seed_entropy"])
    assert ent > 0 and ent != 123
    json.dumps(r.metadata)          # plain JSON


@pytest.mark.parametrize("ext", [".nc", ".mat"])
def test_failed_write_keeps_the_old_file(tmp_path, result, monkeypatch, ext):
    p = tmp_path / ("run" + ext)
    result.save(p)
    before = p.read_bytes()

    def broken(obj, tmp):
        with open(tmp, "wb") as fh:
            fh.write(b"half a file")
        raise OSError("disk full")
    monkeypatch.setattr(R, "_write_netcdf" if ext == ".nc" else "_write_mat", broken)
    with pytest.raises(OutputError, match="disk full") as err:
        result.save(p)
    assert err.value.file == str(p)          # the target is named, not the temporary file
    assert p.read_bytes() == before
    assert sorted(os.listdir(tmp_path)) == [p.name]


def test_bad_paths(tmp_path, result):
    with pytest.raises(ResultFileError, match="unknown result format"):
        result.save(tmp_path / "run.csv")
    with pytest.raises(OutputError, match="does not exist"):
        result.save(tmp_path / "nowhere" / "run.nc")
    with pytest.raises(ResultFileError, match="no such file"):
        TruthResult.load(tmp_path / "missing.nc")


def test_netcdf3_fallback(tmp_path, result, monkeypatch):
    monkeypatch.setattr(R, "netcdf_engine", lambda: "scipy")
    p = tmp_path / "run3.nc"
    result.save(p)
    assert p.read_bytes()[:3] == b"CDF"
    back = TruthResult.load(p)
    assert np.array_equal(back.position_error, result.position_error)
    assert back.metadata == result.metadata


@pytest.mark.parametrize("ext", [".nc", ".mat"])
def test_monte_carlo_result_round_trip(tmp_path, ext):
    rng = np.random.default_rng(0)
    mc = MonteCarloResult(time=np.arange(5.0), errors=rng.normal(size=(4, 5, 9)),
                          parameters=rng.normal(size=(4, 2, 30)), metadata={"n_runs": 4})
    p = tmp_path / ("mc" + ext)
    mc.save(p)
    back = MonteCarloResult.load(p)
    assert np.array_equal(back.errors, mc.errors) and np.array_equal(back.parameters, mc.parameters)
    assert np.array_equal(back.time, mc.time) and back.metadata == {"n_runs": 4}
    assert np.allclose(mc.covariance(), mc.errors[:, -1].T @ mc.errors[:, -1] / 4)
    assert mc.covariance_series().shape == (5, 9, 9)


def test_netcdf4_without_its_optional_part(tmp_path, result, monkeypatch):
    """Without h5netcdf/h5py (the rinscov[netcdf4] extra) results are written
    as NetCDF-3 and read back; a NetCDF-4 file is a clear error naming the extra."""
    nc4 = tmp_path / "run4.nc"
    result.save(nc4)                                   # h5netcdf is installed in the test environment
    assert nc4.read_bytes()[:4] == b"\x89HDF"
    monkeypatch.setattr(R, "_have_netcdf4", lambda: False)
    nc3 = tmp_path / "run3.nc"
    result.save(nc3)
    assert nc3.read_bytes()[:3] == b"CDF"
    assert np.array_equal(TruthResult.load(nc3).position_error, result.position_error)
    with pytest.raises(ResultFileError, match=r"rinscov\[netcdf4\]"):
        TruthResult.load(nc4)
