"""Distances between trials and scores of segmentations."""

# --- DTW (issue 5): imports from sksew.metrics._dtw go here ---

# --- segmentation scores (issue 4): imports from sksew.metrics._segmentation go here ---

__all__ = []
