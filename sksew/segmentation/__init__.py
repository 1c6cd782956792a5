"""Unsupervised segmentation of motion trials into recurring classes and regimes."""

from sksew.segmentation._gphsmm import GPHSMMSegmenter
from sksew.segmentation._regime import RegimeSegmenter

__all__ = ["GPHSMMSegmenter", "RegimeSegmenter"]
