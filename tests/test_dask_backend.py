"""The Dask backend (mvfactor.chunked) against the in-memory path, on 2 worker processes."""

import json
import os
import warnings

import numpy as np
import pytest

import mvfactor
from helpers import assert_user_error, run
from mvfactor import robust as robust_module
from mvfactor import simulate
from mvfactor.errors import InputError
from mvfactor.simulate_lab import simulate_lab

da = pytest.importorskip("dask.array")  # the dask extra is part of `test`, so CI has it
distributed = pytest.importorskip("distributed")
zarr = pytest.importorskip("zarr")

from mvfactor.chunked import as_chunked_tracks  # noqa: E402
from mvfactor.io.zarr_store import read_tracks_zarr, write_tracks_zarr  # noqa: E402

#: Measured: 0.1-0.9e-14 relative between the blocks and the in-memory path (2 workers).
TOLERANCE = 1e-13
#: Blocks that split the frames unevenly (and a block of 3 frames).
UNEVEN = (17, 3, 40, 25, 33, 2)


@pytest.fixture(scope="module")
def workers_folder(tmp_path_factory):
    """The working directory of the workers: their own, never the repository's."""
    return tmp_path_factory.mktemp("workers")


@pytest.fixture(scope="module")
def client(workers_folder):
    import logging

    # the worker processes inherit the working directory: anything a worker writes by a
    # relative path lands here, not in the folder pytest was started from (two zarr
    # stores written so were once committed to the repository)
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(workers_folder)
        cluster = distributed.LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.ERROR,
        )
    with distributed.Client(cluster) as connected:
        yield connected
    cluster.close()


def relative(a, b):
    a, b = np.asarray(a), np.asarray(b)
    assert np.array_equal(np.isnan(a), np.isnan(b))
    return float(np.nanmax(np.abs(a - b)) / np.nanmax(np.abs(b)))


def uneven(xy, chunks=UNEVEN):
    sizes = list(chunks)
    sizes.append(xy.shape[1] - sum(sizes))
    assert sizes[-1] > 0
    return da.from_array(xy, chunks=(-1, tuple(sizes), -1, -1))


def walk(n_views=4, noise_px=1.0, seed=0, dropout=0.0):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate("walk", n_views=n_views, noise_px=noise_px, seed=seed, dropout=dropout)


def long_walk(n_frames=160, seed=0):
    """The walk repeated (with fresh noise) to n_frames: a recording of several blocks."""
    sim = walk(noise_px=0.0, seed=seed)
    reps = -(-n_frames // sim.tracks.n_frames)
    xy = np.concatenate([sim.tracks.xy] * reps, axis=1)[:, :n_frames]
    rng = np.random.default_rng(seed)
    return xy + rng.normal(scale=0.5, size=xy.shape), sim


def test_complete_tracks_equal_numpy_on_two_workers(client):
    xy, _ = long_walk()
    expected = mvfactor.reconstruct(xy)
    result = mvfactor.reconstruct(uneven(xy))
    assert isinstance(result.points3d, da.Array)
    assert result.points3d.chunks[0] == uneven(xy).chunks[1]  # the same frame blocks
    points = result.points3d.compute()
    assert relative(points, expected.points3d) < TOLERANCE
    # the same world frame: the reprojections (free of any gauge) and the cameras agree
    assert relative(result.reproject(), expected.reproject()) < TOLERANCE
    for ours, theirs in zip(result.cameras, expected.cameras, strict=True):
        assert relative(ours.projection, theirs.projection) < TOLERANCE
    assert relative(result.singular_values[:3], expected.singular_values[:3]) < TOLERANCE
    assert relative(result.reprojection_rms, expected.reprojection_rms) < 1e-6
    assert result.n_complete_columns == expected.n_complete_columns
    assert result.n_observations == expected.n_observations


def test_gaps_with_the_plain_algorithm_equal_numpy(client):
    xy, _ = long_walk()
    rng = np.random.default_rng(1)
    xy[rng.random(xy.shape[:3]) < 0.15] = np.nan
    xy[0, 5:9, 2, 0] = np.nan  # x missing only: the point counts as not seen
    expected = mvfactor.reconstruct(xy, robust=False)
    result = mvfactor.reconstruct(uneven(xy), robust=False)
    assert relative(result.points3d.compute(), expected.points3d) < TOLERANCE
    assert relative(result.reprojection_rms, expected.reprojection_rms) < 1e-9
    np.testing.assert_array_equal(result.n_reprojected, expected.n_reprojected)


@pytest.mark.parametrize("calibration_columns", [None, 600])
def test_robust_gaps_and_outliers_equal_numpy(client, monkeypatch, calibration_columns):
    # 600 columns: the cameras calibrate on a subset of frames, as a long recording's do
    # (the model is fitted in this process, so the workers need no patch)
    if calibration_columns is not None:
        monkeypatch.setattr(robust_module, "MAX_REFINE_COLUMNS", calibration_columns)
    xy, sim = long_walk(130)
    rng = np.random.default_rng(2)
    xy[rng.random(xy.shape[:3]) < 0.1] = np.nan
    bad = rng.random(xy.shape[:3]) < 0.01
    xy[bad] += rng.normal(scale=40.0, size=(int(bad.sum()), 2))
    confidence = np.where(np.isnan(xy[..., 0]), np.nan, rng.uniform(0.5, 1.0, xy.shape[:3]))
    expected = mvfactor.reconstruct(xy, confidence=confidence)
    conf = da.from_array(confidence, chunks=(-1, uneven(xy).chunks[1], -1))
    result = mvfactor.reconstruct(uneven(xy), confidence=conf)
    assert expected.observation_status is not None
    assert relative(result.points3d.compute(), expected.points3d) < TOLERANCE
    np.testing.assert_array_equal(result.observation_status.compute(), expected.observation_status)
    np.testing.assert_array_equal(result.withheld.compute(), expected.withheld)
    assert relative(result.reprojection_rms, expected.reprojection_rms) < 1e-9
    assert result.robust_sigma == pytest.approx(expected.robust_sigma, rel=1e-12)
    # and both are near the truth (the walk, repeated): the outliers did not get in
    error = mvfactor.point_error(
        result.points3d.compute()[: sim.tracks.n_frames], sim.points3d, allow_reflection=True
    )
    assert error.mean < 0.02  # metres, on a 1.7 m body with 0.5 px noise


def test_calibrated_cameras_triangulate_every_block_as_numpy(client):
    lab = simulate_lab(n_views=4, n_points=15, n_frames=90, noise_px=0.5, seed=3)
    tracks = lab.tracks
    expected = mvfactor.reconstruct(tracks, calibration=lab.cameras)
    blocks = (20, 7, 50, 13)
    chunked = as_chunked_tracks(
        da.from_array(tracks.xy, chunks=(-1, blocks, -1, -1)),
        da.from_array(tracks.confidence, chunks=(-1, blocks, -1)),
        views=tracks.views,
        points=tracks.points,
    )
    result = mvfactor.reconstruct(chunked, calibration=lab.cameras)
    assert result.points3d.chunks[0] == blocks
    assert relative(result.points3d.compute(), expected.points3d) < TOLERANCE
    assert relative(result.reprojection_rms, expected.reprojection_rms) < 1e-9
    # the truth, in the calibration's metres
    finite = np.isfinite(expected.points3d[..., 0])
    assert np.median(np.linalg.norm(expected.points3d - lab.points3d, axis=-1)[finite]) < 0.01


def test_algorithm_r_and_bad_arrays_are_refused():
    xy, _ = long_walk(60)
    with pytest.raises(InputError, match="Algorithm R is in memory only"):
        mvfactor.reconstruct(uneven(xy, (20,)), algorithm="R")
    with pytest.raises(InputError, match="shape"):
        mvfactor.reconstruct(da.zeros((3, 10, 4), chunks=5))
    bad = xy.copy()
    bad[1, 3, 2, 0] = np.inf
    with pytest.raises(InputError, match="infinite"):
        mvfactor.reconstruct(uneven(bad, (20,)))


def test_zarr_cli_round_trip_equals_numpy(tmp_path):
    xy, _ = long_walk(130)
    store = write_tracks_zarr(
        tmp_path / "tracks.zarr",
        xy.shape[:3],
        [(0, xy[:, :50]), (50, xy[:, 50:])],  # written block by block
        chunk_frames=30,
        points=[f"p{i}" for i in range(xy.shape[2])],
        fps=10.0,
    )
    assert read_tracks_zarr(store).frame_chunks == (30, 30, 30, 30, 10)
    process = run(
        tmp_path, "reconstruct", store, "--backend", "dask", "--chunk-frames", 40, "-o", "out"
    )
    assert process.returncode == 0, process.stderr
    # the folder written, not the hidden temporary one it was staged in
    assert process.stdout.splitlines()[-1].endswith(" to out/."), process.stdout
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "cameras.json",
        "points3d.zarr",
        "summary.json",
    ]
    group = zarr.open_group(str(tmp_path / "out" / "points3d.zarr"), mode="r")
    points = group["points3d"][:]
    assert group["points3d"].chunks == (40, xy.shape[2], 3)
    np.testing.assert_array_equal(group["frames"][:], np.arange(130))
    assert group.attrs["points"][0] == "p0" and group.attrs["fps"] == 10.0
    expected = mvfactor.reconstruct(xy)
    assert relative(points, expected.points3d) < TOLERANCE
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["counts"]["points_reconstructed"] == xy.shape[1] * xy.shape[2]
    assert summary["backend"]["frame_blocks"] == 4
    assert summary["singular_values"] == pytest.approx(expected.singular_values.tolist())


def test_bad_zarr_inputs_exit_2_with_one_line_and_no_output(tmp_path):
    not_zarr = tmp_path / "plain.zarr"
    not_zarr.mkdir()
    (not_zarr / "junk.txt").write_text("not a store")
    group = zarr.open_group(str(tmp_path / "empty.zarr"), mode="w")
    group.create_array("other", shape=(3,), dtype="float64")
    wrong = zarr.open_group(str(tmp_path / "wrong.zarr"), mode="w")
    wrong.create_array("tracks", shape=(3, 10, 4), dtype="float64")
    cases = {
        "plain.zarr": "not a readable zarr store",
        "empty.zarr": "without an array `tracks`",
        "wrong.zarr": "expected tracks of shape (n_views, n_frames, n_points, 2)",
    }
    for name, phrase in cases.items():
        process = run(tmp_path, "reconstruct", name, "-o", "out")
        assert_user_error(process, name, phrase)
        assert not (tmp_path / "out").exists()
    process = run(
        tmp_path, "reconstruct", "wrong.zarr", "--backend", "dask", "--fill-gaps", 3, "-o", "out"
    )
    assert_user_error(process, "--fill-gaps", "not with --backend dask")


def test_cli_on_a_running_scheduler(client, tmp_path, workers_folder):
    """--scheduler ADDRESS: the blocks go to that cluster (here the tests' two workers)."""
    xy, _ = long_walk(90)
    store = write_tracks_zarr(tmp_path / "tracks.zarr", xy.shape[:3], xy, chunk_frames=30)
    address = client.scheduler.address
    assert set(client.run(os.getcwd).values()) == {str(workers_folder)}
    process = run(tmp_path, "reconstruct", store, "--scheduler", address, "-o", "out")
    assert process.returncode == 0, process.stderr
    # the workers have another working directory than the command: a store opened by a
    # relative path would have been written there (`.out.partial-<pid>/...zarr...tmp`)
    assert list(workers_folder.iterdir()) == []
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["backend"]["scheduler"] == address
    points = zarr.open_group(str(tmp_path / "out" / "points3d.zarr"), mode="r")["points3d"][:]
    assert relative(points, mvfactor.reconstruct(xy).points3d) < TOLERANCE
