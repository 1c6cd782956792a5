"""Distances between trials and scores of segmentations."""

# --- DTW (issue 5): imports from sksew.metrics._dtw ---
from sksew.metrics._dtw import cdist_dtw, dtw, dtw_path, lb_envelope, lb_keogh

# --- segmentation scores (issue 4): imports from sksew.metrics._segmentation ---
from sksew.metrics._segmentation import (
    adjusted_rand_score,
    boundaries_from_labels,
    boundary_precision_recall_f1,
    covering_score,
    frame_accuracy_score,
    normalized_hamming_distance,
)

__all__ = [
    # DTW (issue 5)
    "cdist_dtw",
    "dtw",
    "dtw_path",
    "lb_envelope",
    "lb_keogh",
    # segmentation scores (issue 4)
    "adjusted_rand_score",
    "boundaries_from_labels",
    "boundary_precision_recall_f1",
    "covering_score",
    "frame_accuracy_score",
    "normalized_hamming_distance",
]
