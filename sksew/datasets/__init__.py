"""Simulated sewing recordings with ground truth."""

from sksew.datasets._calibration import (
    NOMINAL_GAIN,
    calibration_parameters,
    make_calibration_sweep,
)
from sksew.datasets._pickup import PICKUP_FINGERS, make_pickup_trials
from sksew.datasets._sewing import SEWING_MARKERS, make_sewing_session

__all__ = [
    "NOMINAL_GAIN",
    "PICKUP_FINGERS",
    "SEWING_MARKERS",
    "calibration_parameters",
    "make_calibration_sweep",
    "make_pickup_trials",
    "make_sewing_session",
]
