"""The one exception type of ccdmp_ros, and the one-line form of any exception's message."""
from __future__ import annotations

__all__ = ["CCDMPError", "first_line"]


class CCDMPError(ValueError):
    """The one exception type of ccdmp_ros; its message is one line naming the problem."""


def first_line(exc: BaseException) -> str:
    """
    Return the first line of ``exc``'s message (its type's name when the message is empty).

    What a :class:`CCDMPError` wrapping an exception of another library quotes.
    """
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]
