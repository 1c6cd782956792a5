"""Exceptions and warnings raised by sksew."""

__all__ = ["FormatError"]


class FormatError(ValueError):
    """A device file does not follow the format its reader expects.

    The message names the file, the line and what was expected there.

    Examples
    --------
    >>> from sksew.exceptions import FormatError
    >>> issubclass(FormatError, ValueError)
    True
    """
