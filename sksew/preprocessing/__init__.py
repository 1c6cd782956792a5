"""Conditioning of force and marker signals before segmentation and classification."""

from sksew.preprocessing._calibration import (
    FingerWidthCalibrator,
    calibration_rmse,
    combine_calibrators,
)
from sksew.preprocessing._filter import LowPassFilter
from sksew.preprocessing._gaps import GapFiller, gap_table
from sksew.preprocessing._projection import PlanarProjector

__all__ = [
    "FingerWidthCalibrator",
    "GapFiller",
    "LowPassFilter",
    "PlanarProjector",
    "calibration_rmse",
    "combine_calibrators",
    "gap_table",
]
