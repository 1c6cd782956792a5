"""Classification of trials by their nearest templates."""

from sksew.neighbors._dtw_template import DTWNearestTemplate

__all__ = ["DTWNearestTemplate"]
