"""Simulated sewing recordings with ground truth."""

from sksew._lazy import attach

# Names are imported on first use (sksew/_lazy.py): importing the package is cheap.
__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "sksew.datasets._calibration": [
            "NOMINAL_GAIN",
            "calibration_parameters",
            "make_calibration_sweep",
        ],
        "sksew.datasets._pickup": ["PICKUP_FINGERS", "make_pickup_trials"],
        "sksew.datasets._sewing": ["SEWING_MARKERS", "make_sewing_session"],
    },
)
