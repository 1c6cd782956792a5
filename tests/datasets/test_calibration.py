"""Tests of the simulated calibration sweeps."""

import numpy as np
import pandas as pd
import pytest
from numpy.testing import assert_allclose

from sksew.datasets import (
    NOMINAL_GAIN,
    calibration_parameters,
    make_calibration_sweep,
)


def test_sweep_columns_and_length():
    sweep = make_calibration_sweep(random_state=0)
    assert list(sweep.columns) == ["time", "raw", "force"]
    assert len(sweep) == 2000
    assert (sweep.dtypes == np.float64).all()
    assert_allclose(sweep["time"], np.arange(2000) / 100.0)


def test_sweep_attrs():
    sweep = make_calibration_sweep(operator=2, noise=0.5, random_state=0)
    params = calibration_parameters(2)
    attrs = sweep.attrs
    assert attrs["operator"] == 2
    assert (attrs["a"], attrs["b"], attrs["tau"]) == (
        params["a"],
        params["b"],
        params["tau"],
    )
    assert attrs["fs"] == 100.0 and attrs["noise"] == 0.5
    assert attrs["nominal_gain"] == NOMINAL_GAIN


def test_force_ramps_from_zero_to_max_force():
    sweep = make_calibration_sweep(max_force=12.0, random_state=0)
    force = sweep["force"].to_numpy()
    assert abs(force[0]) < 0.05
    assert_allclose(force.max(), 12.0, atol=0.05)
    assert force.min() > -0.05
    # a few press cycles: the force returns to zero between presses
    pressed = force > 6.0
    assert np.count_nonzero(np.diff(pressed.astype(int)) == 1) == 3


def test_noiseless_raw_is_lagged_inverse_curve():
    """Undoing the first-order lag puts the output on x = -b ln(1 - F/a)."""
    sweep = make_calibration_sweep(noise=0.0, random_state=0)
    a, b, tau, fs = (sweep.attrs[k] for k in ("a", "b", "tau", "fs"))
    force, raw = sweep["force"].to_numpy(), sweep["raw"].to_numpy()
    alpha = np.exp(-1.0 / (fs * tau))
    static = (raw[1:] - alpha * raw[:-1]) / (1 - alpha)
    predicted = a * (1 - np.exp(-static / b))
    # only the desk sensor's 0.01 N noise remains
    assert_allclose(predicted, force[1:], atol=0.06)


def test_lag_delays_raw_output():
    sweep = make_calibration_sweep(noise=0.0, random_state=0)
    a, b, tau = (sweep.attrs[k] for k in ("a", "b", "tau"))
    static = -b * np.log1p(-np.clip(sweep["force"].to_numpy(), 0, None) / a)
    raw = sweep["raw"].to_numpy()
    # best integer delay between static and lagged output is about tau
    lags = np.arange(0, 40)
    err = [np.mean((raw[lag:] - static[: len(static) - lag]) ** 2) for lag in lags]
    assert_allclose(lags[int(np.argmin(err))] / 100.0, tau, atol=0.03)


def test_noise_level_matches_parameter():
    kw = dict(operator=1, random_state=3)
    noisy = make_calibration_sweep(noise=2.0, **kw)["raw"]
    clean = make_calibration_sweep(noise=0.0, **kw)["raw"]
    assert_allclose(np.std(noisy - clean), 2.0, rtol=0.05)


def test_raw_range_a_few_hundred_units():
    for operator in range(4):
        raw = make_calibration_sweep(operator, random_state=0)["raw"]
        assert 150 < raw.max() < 400


def test_before_calibration_error_is_papers_size():
    """Nominal-gain reading of operator 0: paper's 1.33 N (0-10) and 2.70 N (0-15)."""
    sweep = make_calibration_sweep(operator=0, random_state=0)
    force, raw = sweep["force"].to_numpy(), sweep["raw"].to_numpy()
    for high, paper in ((10.0, 1.33), (15.0, 2.70)):
        sel = (force >= 0) & (force <= high)
        rmse = np.sqrt(np.mean((NOMINAL_GAIN * raw[sel] - force[sel]) ** 2))
        assert_allclose(rmse, paper, rtol=0.1)


def test_true_curve_beats_nominal_gain():
    for operator in range(4):
        sweep = make_calibration_sweep(operator, random_state=0)
        a, b = sweep.attrs["a"], sweep.attrs["b"]
        force, raw = sweep["force"].to_numpy(), sweep["raw"].to_numpy()
        after = np.sqrt(np.mean((a * (1 - np.exp(-raw / b)) - force) ** 2))
        before = np.sqrt(np.mean((NOMINAL_GAIN * raw - force) ** 2))
        assert after < 0.6 * before


def test_operators_differ():
    params = [calibration_parameters(op) for op in range(4)]
    assert len({(p["a"], p["b"]) for p in params}) == 4
    for p in params:
        assert 0.05 <= p["tau"] <= 0.2


def test_same_seed_gives_identical_sweep():
    pd.testing.assert_frame_equal(
        make_calibration_sweep(1, random_state=7),
        make_calibration_sweep(1, random_state=7),
    )


def test_calibration_parameters_returns_a_copy():
    calibration_parameters(0)["a"] = 1.0
    assert calibration_parameters(0)["a"] != 1.0


@pytest.mark.parametrize(
    "kwargs, error, match",
    [
        ({"operator": 4}, ValueError, r"'operator' .* in the range \[0, 3\]\. Got 4"),
        ({"operator": "0"}, TypeError, r"'operator' .* must be an int .* Got '0'"),
        ({"fs": 0.0}, ValueError, r"'fs' .* a float in the range \(0\.0, inf\)"),
        ({"duration": 0.5}, ValueError, r"'duration' .* in the range \[1\.0, inf\)"),
        ({"noise": -1.0}, ValueError, r"'noise' .* a float in the range \[0\.0, inf\)"),
        (
            {"max_force": 40.0},
            ValueError,
            r"max_force must be below operator 0's saturation force a=36 N",
        ),
        ({"max_force": 0.0}, ValueError, r"'max_force' .* in the range \(0\.0, inf\)"),
        (
            {"fs": 1.0, "duration": 5.0},
            ValueError,
            r"at least 10 samples; got duration=5.0 s at fs=1.0 Hz \(5 samples\)",
        ),
    ],
)
def test_invalid_arguments_raise(kwargs, error, match):
    with pytest.raises(error, match=match):
        make_calibration_sweep(**kwargs)


def test_calibration_parameters_rejects_unknown_operator():
    with pytest.raises(
        ValueError,
        match=r"The 'operator' parameter of calibration_parameters must be an int "
        r"in the range \[0, 3\]\. Got -1 instead\.",
    ):
        calibration_parameters(-1)
