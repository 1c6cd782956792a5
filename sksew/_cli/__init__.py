"""The sub-commands of ``sksew`` (see :mod:`sksew.cli`), one module each.

Each module has ``run(args, progress)``, which validates its arguments before
any work, writes results to standard output and progress to standard error,
and raises :class:`sksew._cli._common.CommandError` (or a ``ValueError``,
``OSError`` or ``ImportError``) for the one-line messages of a bad argument or
file.
"""
