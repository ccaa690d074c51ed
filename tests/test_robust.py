"""The robust Algorithm S (mvfactor.robust): gaps, confidence and gross errors.

Expectations come from outside the code under test: the simulator's truth, the
simulated cameras' geometry, and hand-made configurations whose right answer is
known. The damage (gaps, occlusion blocks, outliers at lower confidence) is that of
the benchmark, ``benchmarks/bench_missing.py``, imported rather than copied.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from mvfactor import reconstruct, simulate
from mvfactor.metrics import point_error
from mvfactor.robust import ALONE, DOWN_WEIGHTED, NOT_SEEN, REJECTED, USED

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_missing import damage_tracks  # noqa: E402

MOTIONS = ("sit-stand", "walk")
CAMERAS = ("weak-perspective", "orthographic")


def invisible_direction(cameras, a, b):
    """Unit image direction, in view ``a``, of view ``b``'s viewing ray.

    A point moved along b's ray does not move in b, so an error of view a along this
    direction is explained exactly by the pair (a, b): the pair cannot see it.
    """
    u = cameras[a].scale * cameras[a].rotation[:2] @ cameras[b].rotation[2]
    return u / np.linalg.norm(u)


def visible_direction(cameras, a, others):
    """Unit image direction in view ``a`` farthest from every pair's invisible direction."""
    angles = np.linspace(0.0, np.pi, 1801)
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    normals = [invisible_direction(cameras, a, b) @ [[0, 1], [-1, 0]] for b in others]
    seen = np.min([np.abs(directions @ n) for n in normals], axis=0)
    return directions[np.argmax(seen)], float(seen.max())


def seen_by(tracks):
    return np.count_nonzero(tracks.observed, axis=0)


# ------------------------------------------------------------------ the damage itself


def test_damage_removes_and_corrupts_what_it_says():
    tracks = simulate("walk", n_views=4, noise_px=1.0, seed=2).tracks
    damage = damage_tracks(tracks, 0.3, 0.05, block="mixed", seed=7)
    n = tracks.xy[..., 0].size
    assert damage.removed.sum() == round(0.3 * n)
    np.testing.assert_array_equal(np.isnan(damage.tracks.xy[..., 0]), damage.removed)
    assert damage.outlier.sum() == round(0.05 * (n - damage.removed.sum()))
    assert not (damage.outlier & damage.removed).any()
    moved = np.linalg.norm(damage.tracks.xy - tracks.xy, axis=-1)
    assert (moved[damage.outlier] >= 40).all() and (moved[damage.outlier] <= 200).all()
    clean = ~damage.outlier & ~damage.removed
    assert (moved[clean] == 0).all()
    confidence = damage.tracks.confidence
    assert ((confidence[damage.outlier] >= 0.2) & (confidence[damage.outlier] <= 0.6)).all()
    assert ((confidence[clean] >= 0.7) & (confidence[clean] <= 1.0)).all()
    assert np.isnan(confidence[damage.removed]).all()
    again = damage_tracks(tracks, 0.3, 0.05, block="mixed", seed=7)
    np.testing.assert_array_equal(again.tracks.xy, damage.tracks.xy)


def test_damage_blocks_are_runs_of_15_frames():
    tracks = simulate("sit-stand", n_views=4, seed=0).tracks
    removed = damage_tracks(tracks, 0.3, block="blocks", seed=3).removed
    runs = []
    for track in removed.transpose(0, 2, 1).reshape(-1, removed.shape[1]):
        edges = np.diff(np.concatenate([[0], track.astype(int), [0]]))
        runs += list(np.flatnonzero(edges == -1) - np.flatnonzero(edges == 1))
    # overlapping blocks merge into longer runs; only the last block may be cut short
    assert sum(length < 15 for length in runs) <= 1
    assert removed.sum() == round(0.3 * removed.size)


# ------------------------------------------------------------------ exact data


@pytest.mark.parametrize("camera", CAMERAS)
@pytest.mark.parametrize("motion", MOTIONS)
def test_noise_free_gaps_are_reconstructed_exactly(motion, camera):
    sim = simulate(motion, n_views=4, camera=camera, noise_px=0.0, seed=1)
    tracks = damage_tracks(sim.tracks, 0.3, block="random", seed=1).tracks
    result = reconstruct(tracks, camera=camera)  # gaps: the robust path by default
    assert result.observation_status is not None and result.withheld is not None
    # The start (plain Algorithm S on the complete columns) is exact up to rounding,
    # ~1e-14 here; were the bundle adjustment to iterate, it stops at xtol = ftol =
    # 1e-10 (relative step), so 1e-9 bounds what it may leave with a 10x margin, while
    # a real model error (affine drift, centring bias from the gaps) is >= 1e-3.
    error = point_error(result.points3d, sim.points3d, allow_reflection=True)
    assert error.relative < 1e-9
    status = result.observation_status
    assert not np.isin(status, (REJECTED, DOWN_WEIGHTED)).any()
    assert not result.withheld.any()
    reconstructed = ~np.isnan(result.points3d[..., 0])
    np.testing.assert_array_equal(reconstructed, seen_by(tracks) >= 2)


# ------------------------------------------------------------------ the line


@pytest.fixture(scope="module")
def must_show_cases():
    """30% missing (half random, half in 15-frame blocks) + 5% outliers, sit-stand, seeds
    0-4 (the benchmark's first five): the per-seed measurements."""
    cases = []
    for seed in range(5):
        sim = simulate("sit-stand", n_views=4, noise_px=1.0, seed=seed)
        reference = reconstruct(sim.tracks, robust=True)
        damage = damage_tracks(sim.tracks, 0.3, 0.05, block="mixed", seed=seed)
        result = reconstruct(damage.tracks)
        wanted = seen_by(damage.tracks) >= 2
        clean = damage.tracks.observed & ~damage.outlier
        status = result.observation_status
        cases.append(
            {
                "reference_mm": 1e3
                * point_error(reference.points3d, sim.points3d, allow_reflection=True).mean,
                "error_mm": 1e3
                * point_error(result.points3d, sim.points3d, allow_reflection=True).mean,
                "coverage": np.mean(~np.isnan(result.points3d[wanted][:, 0])),
                "outliers_rejected": np.mean(status[damage.outlier] == REJECTED),
                "clean_rejected": np.mean(status[clean] == REJECTED),
                # both views of a withheld point are marked rejected, by design
                "clean_rejected_kept_points": np.mean(
                    status[clean & ~result.withheld[None]] == REJECTED
                ),
            }
        )
    return cases


def test_must_show_error_coverage_and_rejection_on_sit_stand(must_show_cases):
    mean = {key: np.mean([case[key] for case in must_show_cases]) for key in must_show_cases[0]}
    assert mean["error_mm"] < 10.0  # the target for a 1.7 m body
    assert min(case["coverage"] for case in must_show_cases) >= 0.95
    assert mean["outliers_rejected"] >= 0.90
    assert mean["clean_rejected"] < 0.02
    assert mean["clean_rejected_kept_points"] < 0.01


def test_must_show_error_ratio_on_sit_stand(must_show_cases):
    ratios = [case["error_mm"] / case["reference_mm"] for case in must_show_cases]
    assert np.mean(ratios) <= 1.5


# ------------------------------------------------------------------ hand-made conflicts


@pytest.mark.parametrize("motion", MOTIONS)
def test_two_views_that_disagree_are_withheld_not_returned_wrong(motion):
    sim = simulate(motion, n_views=4, noise_px=1.0, seed=0)
    xy = sim.tracks.xy.copy()
    t, p, a, b = 12, 4, 1, 3
    xy[[0, 2], t, p] = np.nan  # seen by views a and b only
    # 100 px across the epipolar direction: the pair sees the disagreement (an error
    # along it could not be seen at all from two views)
    normal = invisible_direction(sim.cameras, a, b) @ [[0, 1], [-1, 0]]
    xy[a, t, p] += 100.0 * normal
    result = reconstruct(xy)
    assert result.withheld is not None and result.observation_status is not None
    assert result.withheld[t, p]
    assert np.isnan(result.points3d[t, p]).all()
    np.testing.assert_array_equal(
        result.observation_status[:, t, p], [NOT_SEEN, REJECTED, NOT_SEEN, REJECTED]
    )
    assert result.summary()["robust"]["points_withheld"] == int(result.withheld.sum()) >= 1
    # the same point with views that agree is returned
    xy[a, t, p] -= 100.0 * normal
    assert not np.isnan(reconstruct(xy).points3d[t, p]).any()


@pytest.mark.parametrize("noise_px", [0.0, 1.0])
@pytest.mark.parametrize("motion", MOTIONS)
def test_three_views_with_one_wrong_use_the_two_good_ones(motion, noise_px):
    sim = simulate(motion, n_views=4, noise_px=noise_px, seed=0)
    xy = sim.tracks.xy.copy()
    cases = [(9, 1, 1, (0, 2)), (27, 4, 0, (1, 2)), (33, 13, 3, (0, 1))]  # t, p, wrong, good
    for t, p, wrong, good in cases:
        xy[({0, 1, 2, 3} - {wrong, *good}).pop(), t, p] = np.nan
        direction, visible = visible_direction(sim.cameras, wrong, good)
        assert visible > 0.3  # both pairs with the wrong view see > 30 px of the 100
        xy[wrong, t, p] += 100.0 * direction
    result = reconstruct(xy)
    status = result.observation_status
    assert status is not None and result.withheld is not None
    # what the good views alone give: the same tracks without the wrong observations
    without = xy.copy()
    for t, p, wrong, _ in cases:
        without[wrong, t, p] = np.nan
    expected = reconstruct(without).points3d
    spread = np.sqrt(np.nanmean(np.sum((expected - np.nanmean(expected, axis=(0, 1))) ** 2, -1)))
    error = point_error(result.points3d, sim.points3d, allow_reflection=True)
    for t, p, wrong, good in cases:
        assert not result.withheld[t, p]
        assert status[wrong, t, p] == REJECTED
        assert np.isin(status[list(good), t, p], (USED, DOWN_WEIGHTED)).all()
        if noise_px == 0:
            # the two good views place the point on the truth but for the outliers' Huber
            # pull on the cameras, which the bundle adjustment balances against the clean
            # observations (1.6e-8 m and 1.2e-7 m measured; a real error is >= 1e-3 m)
            assert (status[list(good), t, p] == USED).all()
            assert error.per_point[t, p] < 1e-6
        # as if the wrong observation had never been there; the outlier's Huber pull on
        # the cameras moves it by ~3e-4 of the body's spread (sub-millimetre)
        assert np.linalg.norm(result.points3d[t, p] - expected[t, p]) < 1e-3 * spread
    if noise_px == 0:
        assert np.count_nonzero(status == REJECTED) == len(cases)  # and nothing else


@pytest.mark.parametrize(
    ("motion", "t", "p", "unseen", "wrong", "agreeing", "confidence", "expected"),
    [
        # the same confidence: the two hypotheses cannot be told apart: withhold
        ("walk", 15, 2, 1, 2, 3, 1.0, "withheld"),
        ("sit-stand", 30, 1, 1, 0, 3, 1.0, "withheld"),
        # somewhat less confident (0.3, as a detector's threshold): still withheld
        ("sit-stand", 30, 1, 1, 0, 3, 0.3, "withheld"),
        # the wrong view far less confident: the good pair places the point
        ("walk", 15, 2, 1, 2, 3, 0.1, "placed by the good pair"),
        ("sit-stand", 30, 1, 1, 0, 3, 0.1, "placed by the good pair"),
        # no conflict (nothing moved): an ordinary point
        ("walk", 15, 2, 1, 2, 3, None, "placed by the good pair"),
    ],
)
def test_ambiguous_three_view_conflict_is_never_returned_wrong(
    motion, t, p, unseen, wrong, agreeing, confidence, expected
):
    # The wrong view is moved 100 px along the image of the agreeing view's viewing ray:
    # the pair (wrong, agreeing) fits a point moved along that ray exactly, and so does
    # the good pair the true point. Both "one view wrong" hypotheses fit; the geometry
    # cannot tell them apart, only the confidence can. Expected: the point is withheld,
    # or placed by the good pair when the wrong view is clearly the less confident --
    # never the wrong pair's point.
    sim = simulate(motion, n_views=4, noise_px=0.0, seed=0)
    xy = sim.tracks.xy.copy()
    xy[unseen, t, p] = np.nan
    weights = np.ones(xy.shape[:3])
    if confidence is not None:
        xy[wrong, t, p] += 100.0 * invisible_direction(sim.cameras, wrong, agreeing)
        weights[wrong, t, p] = confidence
    result = reconstruct(xy, confidence=weights, robust=True)
    assert result.withheld is not None
    assert bool(result.withheld[t, p]) == (expected == "withheld")
    if expected == "withheld":
        assert np.isnan(result.points3d[t, p]).all()
    else:
        error = point_error(result.points3d, sim.points3d, allow_reflection=True)
        assert error.per_point[t, p] < 1e-3  # metres; the wrong pair's point is ~1 m off


# ------------------------------------------------------------------ status and counts


def test_status_codes_and_summary_counts():
    sim = simulate("sit-stand", n_views=4, noise_px=1.0, seed=4)
    damage = damage_tracks(sim.tracks, 0.3, 0.05, block="mixed", seed=4)
    xy = damage.tracks.xy.copy()
    confidence = damage.tracks.confidence.copy()
    xy[0, 20, 5], confidence[0, 20, 5] = sim.tracks.xy[0, 20, 5], 0.9
    xy[1:, 20, 5] = np.nan  # seen by view 0 only
    xy[:, 21, 6] = np.nan  # seen by no view
    confidence[np.isnan(xy[..., 0])] = np.nan
    result = reconstruct(xy, confidence=confidence)
    status = result.observation_status
    assert status is not None and result.withheld is not None
    observed = ~np.isnan(xy[..., 0])
    np.testing.assert_array_equal(status == NOT_SEEN, ~observed)
    np.testing.assert_array_equal(status == ALONE, observed & (observed.sum(axis=0) == 1))
    assert status[0, 20, 5] == ALONE and np.isnan(result.points3d[20, 5]).all()
    assert (status[:, 21, 6] == NOT_SEEN).all() and np.isnan(result.points3d[21, 6]).all()
    assert not result.withheld[20, 5] and not result.withheld[21, 6]  # not 2+ views
    # every point seen by 2+ views is either returned or withheld, never both
    reconstructed = ~np.isnan(result.points3d[..., 0])
    np.testing.assert_array_equal(reconstructed | result.withheld, observed.sum(axis=0) >= 2)
    assert not (reconstructed & result.withheld).any()
    robust = result.summary()["robust"]
    for code, key in [
        (USED, "observations_used"),
        (DOWN_WEIGHTED, "observations_down_weighted"),
        (REJECTED, "observations_rejected"),
        (ALONE, "observations_alone"),
    ]:
        assert robust[key] == np.count_nonzero(status == code)
    assert robust["points_withheld"] == np.count_nonzero(result.withheld) > 0
    assert robust["observations_rejected"] > 0 and robust["observations_down_weighted"] > 0
    counted = ("used", "down_weighted", "rejected", "alone")
    assert sum(robust[f"observations_{k}"] for k in counted) == np.count_nonzero(observed)


# ------------------------------------------------------------------ metric cameras


def _affine_alignment_error(estimate, truth):
    """Mean distance after the best affine (12-parameter) map of estimate onto truth."""
    keep = ~np.isnan(estimate[..., 0])
    x = np.column_stack([estimate[keep], np.ones(np.count_nonzero(keep))])
    a, *_ = np.linalg.lstsq(x, truth[keep], rcond=None)
    return float(np.linalg.norm(x @ a - truth[keep], axis=1).mean())


@pytest.mark.parametrize("camera", CAMERAS)
@pytest.mark.parametrize("motion", MOTIONS)
def test_cameras_stay_metric_with_40_percent_gaps(motion, camera):
    sim = simulate(motion, n_views=4, camera=camera, noise_px=1.0, seed=1)
    tracks = damage_tracks(sim.tracks, 0.4, block="mixed", seed=1).tracks
    result = reconstruct(tracks, camera=camera)
    assert result.observation_status is not None  # the robust path
    i = np.stack([c.i for c in result.cameras])
    j = np.stack([c.j for c in result.cameras])
    i_norm, j_norm = np.linalg.norm(i, axis=1), np.linalg.norm(j, axis=1)
    # kept metric by construction (rotation x scale): orthogonal, equal length, to rounding
    np.testing.assert_allclose(np.sum(i * j, axis=1) / (i_norm * j_norm), 0.0, atol=1e-9)
    np.testing.assert_allclose(j_norm / i_norm, 1.0, atol=1e-9)
    for c in result.cameras:
        assert abs(c.skew_degrees) < 1e-7 and c.aspect == pytest.approx(1.0, abs=1e-9)
    if camera == "orthographic":
        np.testing.assert_allclose(i_norm, 1.0, atol=1e-9)
    else:
        # the scales' ratios are the cameras' distance ratios: 1 px of noise on ~400 px
        # images leaves them within 1%
        truth = np.array([c.scale for c in sim.cameras])
        np.testing.assert_allclose(i_norm / i_norm[0], truth / truth[0], rtol=0.01)
    # no affine drift: a sheared 3-D would be fitted much better by an affine map than by
    # a similarity; here the two agree (12 against 7 parameters: within a few percent)
    similarity = point_error(result.points3d, sim.points3d, allow_reflection=True).mean
    affine = _affine_alignment_error(result.points3d, sim.points3d)
    assert similarity < 1.05 * affine
    # ...and the check has teeth: a 5% shear of the same points fails it
    sheared = result.points3d.copy()
    sheared[..., 0] += 0.05 * sheared[..., 2]
    assert point_error(sheared, sim.points3d, allow_reflection=True).mean > 1.05 * (
        _affine_alignment_error(sheared, sim.points3d)
    )


# ------------------------------------------------------------------ determinism


def test_two_runs_give_identical_results():
    sim = simulate("walk", n_views=4, noise_px=1.0, seed=3)
    tracks = damage_tracks(sim.tracks, 0.3, 0.05, block="mixed", seed=3).tracks
    first, second = reconstruct(tracks), reconstruct(tracks)
    np.testing.assert_array_equal(first.points3d, second.points3d)
    np.testing.assert_array_equal(first.observation_status, second.observation_status)
    np.testing.assert_array_equal(first.withheld, second.withheld)
    assert first.robust_sigma == second.robust_sigma
    for a, b in zip(first.cameras, second.cameras, strict=True):
        np.testing.assert_array_equal(a.projection, b.projection)
        np.testing.assert_array_equal(a.offset, b.offset)


@pytest.mark.parametrize("motion", MOTIONS)
def test_two_view_error_the_pair_cannot_see_is_caught_by_the_trajectory(motion):
    # An error along the epipolar direction passes both views' check; the point then
    # jumps off its smooth trajectory (neighbours seen by every view), and is withheld.
    sim = simulate(motion, n_views=4, noise_px=1.0, seed=0)
    xy = sim.tracks.xy.copy()
    t, p, a, b = 20, 6, 0, 2
    xy[[1, 3], t, p] = np.nan
    xy[a, t, p] += 100.0 * invisible_direction(sim.cameras, a, b)
    result = reconstruct(xy)
    assert result.withheld is not None and result.withheld[t, p]
    assert np.isnan(result.points3d[t, p]).all()
    # the same point without the error is kept
    clean = sim.tracks.xy.copy()
    clean[[1, 3], t, p] = np.nan
    kept = reconstruct(clean)
    assert kept.withheld is not None and not kept.withheld[t, p]


@pytest.mark.parametrize("side", ["after a gap", "between gaps"])
@pytest.mark.parametrize("motion", MOTIONS)
def test_two_view_error_the_pair_cannot_see_is_caught_across_gaps(motion, side):
    # Issue 15's 1.13 m point: a two-view point whose error lies along the pair's
    # epipolar direction, with its neighbours in time missing in occlusion blocks, so that
    # the cubic through t-2 .. t+2 could not be drawn and the point was returned as good.
    # The trajectory is then the line or quadratic through the neighbours that are there.
    sim = simulate(motion, n_views=4, noise_px=1.0, seed=0)
    xy = sim.tracks.xy.copy()
    t, p, a, b = 20, 6, 0, 2
    xy[[1, 3], t, p] = np.nan
    gap = [t - 4, t - 3, t - 2, t - 1] if side == "after a gap" else [t - 2, t - 1, t + 1]
    xy[:, gap, p] = np.nan
    xy[a, t, p] += 150.0 * invisible_direction(sim.cameras, a, b)
    result = reconstruct(xy)
    assert result.withheld is not None and result.withheld[t, p]
    assert np.isnan(result.points3d[t, p]).all()
    clean = sim.tracks.xy.copy()
    clean[[1, 3], t, p] = np.nan
    clean[:, gap, p] = np.nan
    kept = reconstruct(clean)
    assert kept.withheld is not None and not kept.withheld[t, p]
    truth = point_error(kept.points3d, sim.points3d, allow_reflection=True).transform
    assert np.linalg.norm(truth(kept.points3d)[t, p] - sim.points3d[t, p]) < 0.03


def test_the_closed_form_eigenvalue_range_is_lapacks():
    from mvfactor.factorization import symmetric_eigenvalue_range

    rng = np.random.default_rng(0)
    square = rng.standard_normal((2000, 3, 3))
    wide = rng.standard_normal((200, 2, 3))  # two views' normal matrices: nearly rank 2
    matrices = np.concatenate(
        [
            square @ square.transpose(0, 2, 1),
            np.einsum("nki,nkj->nij", wide, wide) + 1e-9 * np.eye(3),
            np.zeros((1, 3, 3)),
            2.0 * np.eye(3)[None],
        ]
    )
    smallest, largest = symmetric_eigenvalue_range(matrices)
    expected = np.linalg.eigvalsh(matrices)
    scale = np.maximum(expected[:, -1], 1e-300)
    # ~1e-13 of the largest measured; the condition test compares at 1e-8
    np.testing.assert_array_less(np.abs(smallest - expected[:, 0]) / scale, 1e-11)
    np.testing.assert_array_less(np.abs(largest - expected[:, -1]) / scale, 1e-11)


def test_no_point_beyond_ten_of_its_own_sigmas_on_a_recorded_motion(shared_data):
    # Pose2Sim's 3-D of its demo played back through simulated cameras, damaged as the
    # issue says, confidence uninformative (all 1): seed 1 returned a point 233 mm off
    # (43 of its own sigmas), its good view rejected and the wrong pair kept
    from bench_missing import GROSS_SIGMAS, REPLAYED, own_sigma_mm, recording

    sim = recording(REPLAYED, 1)
    damage = damage_tracks(
        sim.tracks, 0.3, 0.05, block="mixed", seed=1, confidence="uninformative"
    )
    result = reconstruct(damage.tracks, robust=True)
    wanted = seen_by(damage.tracks) >= 2
    points = np.where(wanted[..., None], result.points3d, np.nan)
    error = 1e3 * point_error(points, sim.points3d, allow_reflection=True).per_point
    used = np.isin(result.observation_status, (USED, DOWN_WEIGHTED))
    own = own_sigma_mm(sim.cameras, used)
    assert not np.any(error > GROSS_SIGMAS * own)
    # and not by withholding what is good: 94.4% returned on this seed (the benchmark's
    # target, 95%, is the mean over ten)
    assert np.mean(np.isfinite(points[wanted][:, 0])) >= 0.93
