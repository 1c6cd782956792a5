"""Unsupervised segmentation of motion trials into recurring classes and regimes."""

from sksew._lazy import attach

# Names are imported on first use (sksew/_lazy.py): importing the package is cheap.
__getattr__, __dir__, __all__ = attach(
    __name__,
    {
        "sksew.segmentation._gphsmm": ["GPHSMMSegmenter"],
        "sksew.segmentation._regime": ["RegimeSegmenter"],
    },
)
