"""The project's user-facing error type.

Anything raised as :class:`AmapsError` is a problem with the user's input (a
bad case, file, or option value): the CLI prints its one-line message and
exits with status 2, never a traceback.
"""


class AmapsError(ValueError):
    """Bad user input; the message is one line and says what to change."""
