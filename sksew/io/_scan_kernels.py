"""Numba kernel of the CSV readers: one pass over a block of data rows.

Conventions: the block is a 1-D uint8 array (a view of the file's bytes),
cells end at ``,``, ``\\n`` or ``\\r``. The kernel counts what the readers
check (line ends, commas, carriage returns) and measures what decides whether
pandas' default float parser is exact on the block: the most digits in one
cell and whether any cell has an exponent.
"""

import numpy as np
from numba import njit

__all__ = ["scan_block"]


@njit(cache=True, nogil=True)
def scan_block(data, start, end):
    """Count line ends, commas and CRs of ``data[start:end]``; measure its cells.

    Parameters
    ----------
    data : ndarray of shape (n_bytes,), uint8
        The bytes.
    start, end : int
        The block is ``data[start:end]``.

    Returns
    -------
    counts : ndarray of shape (5,), int64
        Number of LF bytes, of commas, of CR bytes, the most decimal digits
        in one cell, and the number of ``e`` or ``E`` bytes.
    """
    n_lf = 0
    n_comma = 0
    n_cr = 0
    n_exp = 0
    most = 0
    digits = 0
    for i in range(start, end):
        c = data[i]
        if c >= 48 and c <= 57:
            digits += 1
            continue
        if c == 44 or c == 10 or c == 13:
            if digits > most:
                most = digits
            digits = 0
            if c == 44:
                n_comma += 1
            elif c == 10:
                n_lf += 1
            else:
                n_cr += 1
        elif c == 101 or c == 69:
            n_exp += 1
    if digits > most:
        most = digits
    out = np.empty(5, dtype=np.int64)
    out[0] = n_lf
    out[1] = n_comma
    out[2] = n_cr
    out[3] = most
    out[4] = n_exp
    return out
