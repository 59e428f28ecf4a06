"""The one error type that the command lines turn into a one-line message."""


class InputError(ValueError):
    """Bad input or a nonsense parameter.

    The message is one line that names the file or parameter and the problem, for example
    ``"pile.csv: missing column 'angle_deg'"``. Command lines print it and exit non-zero.
    """
