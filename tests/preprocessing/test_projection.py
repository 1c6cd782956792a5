"""Tests of PlanarProjector.

scikit-learn's common checks send univariate trials, which a projector of
x, y, z triples rejects (see EXPECTED_FAILED_CHECKS in tests/test_common.py);
the behaviours those checks cover are tested here on 3-D marker trials.
"""

import pickle

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose, assert_array_equal
from scipy.spatial.transform import Rotation
from sklearn.base import clone
from sklearn.pipeline import make_pipeline

from sksew.io import to_trials
from sksew.preprocessing import LowPassFilter, PlanarProjector


def _markers(rng, n_trials=3, n_markers=2, n_frames=(20, 35, 27)):
    return [
        rng.uniform(-1.0, 1.0, size=(n_frames[i % len(n_frames)], 3 * n_markers))
        for i in range(n_trials)
    ]


def _tilted_table(rng, rotation, n_frames=200, n_markers=2, offset=(0.3, 0.9, -0.2)):
    """Marker positions on a tilted plane: (u, v, 0) rotated, then shifted."""
    uv = rng.uniform(-0.5, 0.5, size=(n_frames * n_markers, 2))
    local = np.column_stack([uv, np.zeros(len(uv))])
    points = rotation.apply(local) + np.asarray(offset)
    return points.reshape(n_frames, 3 * n_markers), uv


@pytest.mark.parametrize(
    ("vertical_axis", "kept"), [("y", [0, 2, 3, 5]), ("z", [0, 1, 3, 4])]
)
def test_fixed_vertical_axis_keeps_horizontal_coordinates(vertical_axis, kept):
    trials = _markers(np.random.default_rng(0))
    out = PlanarProjector(vertical_axis=vertical_axis).fit_transform(trials)
    for trial, plane in zip(trials, out, strict=True):
        assert_array_equal(plane, trial[:, kept])


def test_fit_level_table_matches_fixed_axis():
    rng = np.random.default_rng(0)
    trials = _markers(rng)
    for trial in trials:
        trial[:, 1::3] = 0.75  # every marker at table height, y up
    fitted = PlanarProjector(vertical_axis="fit").fit(trials)
    assert_allclose(fitted.normal_, [0.0, 1.0, 0.0], atol=1e-12)
    assert_allclose(fitted.mean_[1], 0.75)
    expected = PlanarProjector(vertical_axis="y").fit_transform(trials)
    for plane, ref in zip(fitted.transform(trials), expected, strict=True):
        assert_allclose(plane, ref, atol=1e-12)


def test_fit_tilted_plane_recovers_plane_coordinates():
    rng = np.random.default_rng(1)
    rotation = Rotation.from_euler("xyz", [-70.0, 15.0, 5.0], degrees=True)
    positions, uv = _tilted_table(rng, rotation)
    proj = PlanarProjector(vertical_axis="fit").fit([positions])
    true_normal = rotation.apply([0.0, 0.0, 1.0])
    assert_allclose(abs(proj.normal_ @ true_normal), 1.0, atol=1e-10)
    assert_allclose(proj.components_ @ proj.components_.T, np.eye(2), atol=1e-12)
    assert_allclose(proj.components_ @ proj.normal_, [0.0, 0.0], atol=1e-12)
    out = proj.transform([positions])[0].reshape(-1, 2)
    # The projection is an isometry of the plane: it equals the known table
    # coordinates up to one rotation/reflection and shift, found by Procrustes.
    centred_out, centred_uv = out - out.mean(0), uv - uv.mean(0)
    u, _, vt = np.linalg.svd(centred_uv.T @ centred_out)
    assert_allclose(centred_uv @ (u @ vt), centred_out, atol=1e-10)
    # And the basis follows the documented rule: device x and z (y is most
    # vertical here) projected onto the plane, in that order.
    normal = np.sign(true_normal[1]) * true_normal
    ex = np.array([1.0, 0.0, 0.0]) - normal[0] * normal
    assert_allclose(proj.components_[0], ex / np.linalg.norm(ex), atol=1e-10)


def test_fit_orientation_deterministic_under_frame_order_and_sign():
    rng = np.random.default_rng(2)
    rotation = Rotation.from_euler("xyz", [10.0, -8.0, 30.0], degrees=True)
    positions, _ = _tilted_table(rng, rotation, offset=(0.0, 0.0, 1.0))
    first = PlanarProjector(vertical_axis="fit").fit([positions])
    shuffled = positions[rng.permutation(len(positions))]
    second = PlanarProjector(vertical_axis="fit").fit([shuffled[:90], shuffled[90:]])
    assert_allclose(second.components_, first.components_, atol=1e-12)
    assert_allclose(second.normal_, first.normal_, atol=1e-12)
    assert first.normal_[2] > 0  # z is the most vertical axis here, signed up


def test_fit_ignores_occluded_positions():
    rng = np.random.default_rng(3)
    rotation = Rotation.from_euler("x", 12.0, degrees=True)
    positions, _ = _tilted_table(rng, rotation)
    occluded = positions.copy()
    occluded[10:30, 0:3] = np.nan
    occluded[50, 3:6] = np.nan
    full = PlanarProjector(vertical_axis="fit").fit([positions])
    part = PlanarProjector(vertical_axis="fit").fit([occluded])
    assert_allclose(part.normal_, full.normal_, atol=1e-10)


@pytest.mark.parametrize("vertical_axis", ["y", "z", "fit"])
def test_nan_passes_through_per_marker(vertical_axis):
    rng = np.random.default_rng(4)
    trial = rng.uniform(size=(10, 6))
    trial[3, 0:3] = np.nan  # marker 0 occluded in frame 3
    trial[7, 4] = np.nan  # one coordinate of marker 1 lost in frame 7
    out = PlanarProjector(vertical_axis=vertical_axis).fit_transform([trial])[0]
    expected_nan = np.zeros((10, 4), dtype=bool)
    expected_nan[3, 0:2] = True
    expected_nan[7, 2:4] = True
    assert_array_equal(np.isnan(out), expected_nan)


def test_padded_3d_round_trip_keeps_padding():
    trials = _markers(np.random.default_rng(5), n_trials=2, n_frames=(12, 8))
    padded = np.full((2, 12, 6), np.nan)
    padded[0], padded[1, :8] = trials
    out = PlanarProjector().fit_transform(padded)
    assert out.shape == (2, 12, 4)
    assert np.isnan(out[1, 8:]).all()
    assert_array_equal(out[1, :8], PlanarProjector().fit_transform(trials)[1])


def test_layout_of_to_trials():
    df = pd.DataFrame(
        {
            "trial": [0] * 4,
            "frame": [0, 0, 1, 1],
            "marker": ["wrist", "index", "wrist", "index"],
            "x": [1.0, 2.0, 3.0, 4.0],
            "y": [9.0, 9.0, 9.0, 9.0],
            "z": [5.0, 6.0, 7.0, 8.0],
        }
    )
    out = PlanarProjector(vertical_axis="y").fit_transform(to_trials(df))[0]
    assert_array_equal(out, [[1.0, 5.0, 2.0, 6.0], [3.0, 7.0, 4.0, 8.0]])


@pytest.mark.parametrize("n_channels", [1, 4, 8])
def test_channels_not_multiple_of_three_raises(n_channels):
    message = rf"x, y, z triples.* multiple of 3 channels\); got {n_channels} chan"
    with pytest.raises(ValueError, match=message):
        PlanarProjector().fit([np.zeros((5, n_channels))])


def test_univariate_2d_input_raises():
    with pytest.raises(ValueError, match=r"got 1 channel\(s\)"):
        PlanarProjector().fit(np.zeros((3, 10)))


def test_fit_collinear_points_raises():
    t = np.linspace(0, 1, 30)[:, None]
    line = np.hstack([t, 2 * t, -t])
    with pytest.raises(ValueError, match="span a plane; the 30 finite positions"):
        PlanarProjector(vertical_axis="fit").fit([line])


def test_fit_too_few_finite_points_raises():
    trial = np.full((4, 3), np.nan)
    trial[0] = [0.0, 1.0, 2.0]
    with pytest.raises(ValueError, match="positions to fit a plane; got 1"):
        PlanarProjector(vertical_axis="fit").fit([trial])


def test_inf_raises():
    trial = np.zeros((4, 3))
    trial[2, 1] = np.inf
    with pytest.raises(ValueError, match="Trial 0 contains inf at frame 2"):
        PlanarProjector().fit([trial])


def test_channel_mismatch_raises():
    proj = PlanarProjector().fit([np.zeros((4, 6))])
    with pytest.raises(ValueError, match=r"X has 3 channel\(s\), but PlanarProjector"):
        proj.transform([np.zeros((4, 3))])


def test_transform_unfitted_raises():
    from sklearn.exceptions import NotFittedError

    with pytest.raises(NotFittedError):
        PlanarProjector().transform([np.zeros((4, 3))])


@pytest.mark.parametrize(
    ("vertical_axis", "expected"),
    [
        ("y", ["RWrist.x", "RWrist.z", "RIndex.x", "RIndex.z"]),
        ("z", ["RWrist.x", "RWrist.y", "RIndex.x", "RIndex.y"]),
        ("fit", ["RWrist_u", "RWrist_v", "RIndex_u", "RIndex_v"]),
    ],
)
def test_get_feature_names_out(vertical_axis, expected):
    proj = PlanarProjector(vertical_axis=vertical_axis).fit(
        _markers(np.random.default_rng(6))
    )
    names = [f"{m}.{a}" for m in ("RWrist", "RIndex") for a in "xyz"]
    assert proj.get_feature_names_out(names).tolist() == expected


def test_get_feature_names_out_default():
    proj = PlanarProjector().fit(_markers(np.random.default_rng(7)))
    expected = ["marker0_x", "marker0_z", "marker1_x", "marker1_z"]
    assert proj.get_feature_names_out().tolist() == expected
    with pytest.raises(ValueError, match="input_features must have 6 names"):
        proj.get_feature_names_out(["a", "b"])


@pytest.mark.parametrize("vertical_axis", ["y", "fit"])
def test_pickle_round_trip_identical_transform(vertical_axis):
    trials = _markers(np.random.default_rng(8))
    proj = PlanarProjector(vertical_axis=vertical_axis).fit(trials)
    loaded = pickle.loads(pickle.dumps(proj))
    for a, b in zip(loaded.transform(trials), proj.transform(trials), strict=True):
        assert_array_equal(a, b)


def test_fit_idempotent_and_deterministic():
    trials = _markers(np.random.default_rng(9))
    proj = PlanarProjector(vertical_axis="fit")
    first = proj.fit(trials).transform(trials)
    second = proj.fit(trials).transform(trials)
    third = clone(proj).fit(trials).transform(trials)
    for a, b, c in zip(first, second, third, strict=True):
        assert_array_equal(a, b)
        assert_array_equal(a, c)


def test_fit_does_not_change_params_or_input():
    trials = _markers(np.random.default_rng(10))
    copies = [t.copy() for t in trials]
    proj = PlanarProjector(vertical_axis="fit")
    proj.fit(trials)
    assert proj.get_params() == {"vertical_axis": "fit"}
    for trial, copy in zip(trials, copies, strict=True):
        assert_array_equal(trial, copy)


def test_transform_trial_order_and_subset_invariance():
    trials = _markers(np.random.default_rng(11), n_trials=5)
    proj = PlanarProjector(vertical_axis="fit").fit(trials)
    full = proj.transform(trials)
    reversed_out = proj.transform(trials[::-1])
    for a, b in zip(full, reversed_out[::-1], strict=True):
        assert_array_equal(a, b)
    assert_array_equal(proj.transform(trials[2:3])[0], full[2])


@pytest.mark.parametrize("dtype", [np.float32, np.int64])
def test_accepts_other_dtypes_returns_float64(dtype):
    trials = [(10 * t).astype(dtype) for t in _markers(np.random.default_rng(12))]
    out = PlanarProjector().fit_transform(trials)
    assert all(o.dtype == np.float64 for o in out)
    assert_array_equal(out[0], trials[0][:, [0, 2, 3, 5]].astype(np.float64))


def test_readonly_input():
    trial = _markers(np.random.default_rng(13))[0]
    trial.setflags(write=False)
    out = PlanarProjector(vertical_axis="fit").fit_transform([trial])[0]
    assert out.shape == (trial.shape[0], 4)


def test_pipeline_with_filter():
    rng = np.random.default_rng(14)
    t = np.arange(240) / 120.0
    trial = np.column_stack([np.sin(2 * np.pi * t), np.full(240, 0.8), np.cos(t)])
    noisy = trial + 0.001 * rng.standard_normal(trial.shape)
    pipe = make_pipeline(PlanarProjector(), LowPassFilter(cutoff=4.0, fs=120.0))
    out = pipe.fit_transform([noisy])[0]
    assert out.shape == (240, 2)
    assert_allclose(out[30:-30], trial[30:-30][:, [0, 2]], atol=0.01)


def test_on_simulated_session_occlusion_and_plane():
    from sksew.datasets import make_sewing_session

    markers, _ = make_sewing_session(n_tasks=2, random_state=0)
    trials = to_trials(markers)
    out = PlanarProjector(vertical_axis="y").fit_transform(trials)
    for trial, plane in zip(trials, out, strict=True):
        kept = trial.reshape(len(trial), -1, 3)[:, :, [0, 2]]
        assert_array_equal(plane, kept.reshape(len(trial), -1))
    # Occlusion hides whole markers: 2 of every 3 NaN coordinates remain.
    n_nan_in = sum(int(np.isnan(t).sum()) for t in trials)
    assert n_nan_in > 0
    assert sum(int(np.isnan(p).sum()) for p in out) == 2 * n_nan_in // 3
    # The hands move mostly parallel to the table (Y up): the least-variance
    # plane of the motion is within 15 degrees of level.
    fitted = PlanarProjector(vertical_axis="fit").fit(trials)
    assert np.degrees(np.arccos(fitted.normal_[1])) < 15.0
