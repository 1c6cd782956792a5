"""Classification of trials by their nearest templates."""

from sksew._lazy import attach

# Names are imported on first use (sksew/_lazy.py): importing the package is cheap.
__getattr__, __dir__, __all__ = attach(
    __name__, {"sksew.neighbors._dtw_template": ["DTWNearestTemplate"]}
)
