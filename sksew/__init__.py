"""Motion measurement, segmentation and force classification for sewing (sksew).

Public estimators and functions live in the subpackages (``sksew.io``,
``sksew.preprocessing``, ``sksew.segmentation``, ``sksew.neighbors``,
``sksew.metrics``, ``sksew.datasets``); importing ``sksew`` itself stays cheap.
"""

__version__ = "0.1.0.dev0"

__all__ = ["__version__"]
