"""Device readers and writers, and the bridge to trial collections."""

from sksew.exceptions import FormatError
from sksew.io._tidy import from_trials, to_trials

__all__ = ["FormatError", "from_trials", "to_trials"]
