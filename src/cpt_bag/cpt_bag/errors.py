"""The one error type of the bag package: bad or unreadable input, reported as one line."""


class BagError(ValueError):
    """A bag that cannot be written or read as asked; the message is one line meant for the user."""
