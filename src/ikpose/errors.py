"""The one base class for errors caused by bad input, so the CLI and GUI can report them."""


class IkposeError(ValueError):
    """Bad input from a user: a malformed file, an unknown bone, an impossible setting.

    The message is meant for the user and names what was wrong and where.
    """
