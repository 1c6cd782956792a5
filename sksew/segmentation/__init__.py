"""Unsupervised segmentation of motion trials into recurring classes."""

from sksew.segmentation._gphsmm import GPHSMMSegmenter

__all__ = ["GPHSMMSegmenter"]
