"""Distances between trials and scores of segmentations."""

# --- DTW (issue 5): imports from sksew.metrics._dtw ---

# --- segmentation scores (issue 4): imports from sksew.metrics._segmentation ---

__all__ = []
