"""The one exception type of ccdmp_ros."""


class CCDMPError(ValueError):
    """The one exception type of ccdmp_ros; its message is one line naming the problem."""
