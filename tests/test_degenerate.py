"""Degenerate geometry is recognised and explained, not computed through."""

import numpy as np
import pytest

from mvfactor import FactorizationError, reconstruct, simulate


@pytest.fixture(scope="module")
def sit():
    return simulate("sit-stand", n_views=3, seed=1)


def images(points, cameras):
    return np.stack([camera.project(points) for camera in cameras])


def test_points_in_a_plane(sit):
    planar = sit.points3d.copy()
    planar[..., 0] = 0.3  # every point in the plane x = 0.3
    with pytest.raises(FactorizationError, match="rank 2, not 3: the points span a plane"):
        reconstruct(images(planar, sit.cameras), robust=False)


def test_points_on_a_line(sit):
    rng = np.random.default_rng(0)
    line = np.zeros(sit.points3d.shape)
    line[..., 2] = rng.uniform(0.0, 2.0, line.shape[:2])
    line[..., 0] = 0.1 * line[..., 2]
    with pytest.raises(FactorizationError, match="rank 1, not 3: the points lie on a line"):
        reconstruct(images(line, sit.cameras), robust=False)


def test_all_points_at_one_place(sit):
    still = np.broadcast_to([0.2, 0.1, 1.0], sit.points3d.shape)
    with pytest.raises(FactorizationError, match="rank 0, not 3"):
        reconstruct(images(still, sit.cameras), robust=False)


def test_two_cameras_looking_along_one_axis(sit):
    cameras = (sit.cameras[0], sit.cameras[0], sit.cameras[1])
    with pytest.raises(FactorizationError, match="views 1 and 2 .* look along the same axis"):
        reconstruct(images(sit.points3d, cameras), robust=False)


def test_a_static_body_is_still_a_3d_shape(sit):
    # not degenerate for several cameras: one rigid pose seen from three directions
    static = np.repeat(sit.points3d[:1], sit.points3d.shape[0], axis=0)
    result = reconstruct(images(static, sit.cameras))
    spread = np.ptp(result.points3d, axis=0).max()  # over frames: nothing moves
    assert spread < 1e-6 * np.ptp(result.points3d)


def test_work_beyond_the_memory_available_points_to_dask(sit, monkeypatch):
    from mvfactor import InputError, limits

    monkeypatch.setattr(limits, "available_memory", lambda: 1000)  # bytes
    with pytest.raises(InputError, match="needs about .* GiB .* --backend dask"):
        reconstruct(sit.tracks)
    monkeypatch.setattr(limits, "available_memory", lambda: None)  # unknown: no limit
    assert reconstruct(sit.tracks).points3d.shape == sit.points3d.shape


def test_the_memory_available_is_measured():
    from mvfactor.limits import available_memory

    available = available_memory()
    assert available is None or 2**20 < available < 2**50


def test_a_text_file_too_large_to_parse_is_refused(tmp_path, monkeypatch):
    from mvfactor import InputError, limits
    from mvfactor.io import read_tracks

    path = tmp_path / "big.csv"
    path.write_text("view,frame,point,x,y\n" + "cam1,0,a,1.0,2.0\n" * 1000)
    monkeypatch.setattr(limits, "available_memory", lambda: 10_000)
    with pytest.raises(InputError, match="big.csv: parsing .* --backend dask"):
        read_tracks(path)


@pytest.mark.parametrize("gaps", [False, True])
def test_coordinates_no_image_has_are_refused(sit, gaps):
    from mvfactor import InputError

    xy = sit.tracks.xy * 1e190  # the fuzz test's find: squares overflow the Gram matrix
    if gaps:
        xy[0, 0, 0] = np.nan
    with pytest.raises(InputError, match="not image coordinates"):
        reconstruct(xy)


def test_coordinates_whose_sum_overflows_are_refused_without_a_numpy_error():
    from mvfactor import InputError

    # the fuzz test's find: 18 coordinates of 2e307 overflow the rough centre's sum before
    # the Gram matrix is formed
    xy = np.full((2, 3, 3, 2), 1.99743682e307)
    with np.errstate(over="raise", invalid="raise"), pytest.raises(InputError, match="not image"):
        reconstruct(xy)
