"""Conditioning of force and marker signals before segmentation and classification."""

from sksew._lazy import attach

# Names are imported on first use (sksew/_lazy.py): importing the package is cheap.
__getattr__, __dir__, __all__ = attach(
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
