"""The one exception type of the master."""


class CosimError(Exception):
    """A user's mistake or an FMU failure, with a one-line message.

    The message names the file, element or variable and what is wrong; the
    command line prints it without a traceback.
    """
