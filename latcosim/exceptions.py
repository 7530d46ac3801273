"""Exceptions that carry a one-line message for the user.

The command line catches :class:`LatcosimError`, prints its message on one line and exits
with status 2, so each message names the problem and the fix.
"""


class LatcosimError(Exception):
    """Base class of every error caused by user input (config, network, route, options)."""


class ConfigError(LatcosimError):
    """A configuration file or override is missing, malformed, or out of range."""


class NetworkError(LatcosimError):
    """A SUMO network is missing or cannot be read, or a route does not fit it."""
