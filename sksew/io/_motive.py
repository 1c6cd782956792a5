"""OptiTrack Motive CSV exports: reader and writer."""

from sksew.io._motive_read import read_motive
from sksew.io._motive_write import write_motive

__all__ = ["read_motive", "write_motive"]
