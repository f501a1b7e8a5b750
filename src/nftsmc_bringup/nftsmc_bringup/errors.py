"""The one user-error type of the ``nftsmc`` command (own module, so ``python -m`` keeps one copy)."""


class CliError(Exception):
    """A user error: reported in one line, exit status 2."""
