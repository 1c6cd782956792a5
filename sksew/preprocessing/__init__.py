"""Conditioning of force and marker signals before segmentation and classification."""

from sksew._lazy import attach

__all__ = [
    "FingerWidthCalibrator",
    "GapFiller",
    "LowPassFilter",
    "PlanarProjector",
    "calibration_rmse",
    "combine_calibrators",
    "gap_table",
]

# Names are imported on first use (sksew/_lazy.py): importing the package is cheap.
__getattr__, __dir__ = attach(
    __name__,
    {
        "sksew.preprocessing._calibration": [
            "FingerWidthCalibrator",
            "calibration_rmse",
            "combine_calibrators",
        ],
        "sksew.preprocessing._filter": ["LowPassFilter"],
        "sksew.preprocessing._gaps": ["GapFiller", "gap_table"],
        "sksew.preprocessing._projection": ["PlanarProjector"],
    },
)
