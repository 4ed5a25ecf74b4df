"""User-facing error types.

Anything derived from :class:`InputError` is bad input (a malformed file, a
corrupt log, a wrong command-line value): the command line prints its message
as one line and exits with code 2.  Its message names what is wrong and where
(file, key, column, row or flag).
"""


class InputError(ValueError):
    """Bad input; ``str(exc)`` is one line naming what and where."""
