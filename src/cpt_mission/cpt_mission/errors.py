"""Errors the command line reports as one clear line instead of a traceback."""


class CptError(Exception):
    """A user-facing failure: bad input, bad parameters, a missing file.

    ``code`` is the process exit status; 2 means the input was invalid (argparse's convention).
    """

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code
