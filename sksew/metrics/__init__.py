"""Distances between trials and scores of segmentations."""

from sksew._lazy import attach

# Names are imported on first use (sksew/_lazy.py): the segmentation scores do
# not import numba, and importing the package is cheap.
__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        # --- DTW (issue 5) ---
        "sksew.metrics._dtw": [
            "cdist_dtw",
            "dtw",
            "dtw_path",
            "lb_envelope",
            "lb_keogh",
        ],
        # --- segmentation scores (issue 4) ---
        "sksew.metrics._segmentation": [
            "adjusted_rand_score",
            "boundaries_from_labels",
            "boundary_precision_recall_f1",
            "covering_score",
            "frame_accuracy_score",
            "normalized_hamming_distance",
        ],
    },
)
